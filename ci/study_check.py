"""Checks a study's tables against `eval` and `compare` of the maps it wrote.

Usage: study_check.py BINARY DIR SCENE  (DIR from `study --maps --out DIR`)
"""

import csv
import json
import subprocess
import sys
from statistics import mean

binary, out, scene = sys.argv[1], sys.argv[2], sys.argv[3]
study = json.load(open(f"{out}/study.json"))
witnesses = f"{out}/witnesses-section5.json"
failures = []


def run(*args):
    return json.loads(subprocess.run([binary, *args, "--json"], check=True,
                                     capture_output=True, text=True).stdout)


def check(what, ours, theirs):
    if ours != theirs and not (isinstance(ours, float) and abs(ours - theirs) <= 1e-12):
        failures.append(f"{what}: study says {ours}, eval/compare say {theirs}")


checked = 0
for table in ("table2", "table3"):
    means = {}
    for entry in study[table]["maps"]:
        method = entry["method"]
        for run_ in entry["runs"]:
            row, seed = run_, run_["seed"]
            path = f"{out}/maps/{method}-{seed}-{table}.json"
            figures = run("eval", "--scene", scene, "--roadmap", path, "--witnesses", witnesses)
            for key in ("nodes", "components", "usable_components", "witness_connectable",
                        "witness_queries", "coverage", "connectivity"):
                check(f"{table} {method} seed {seed} {key}", row[key], figures[key])
            means.setdefault(method, []).append(figures)
            checked += 1
    # The CSV's means are the means of those figures.
    w = study[table]["witnesses"]
    pairs = study[table]["witness_pairs"]
    with open(f"{out}/{table}.csv") as f:
        for line in csv.DictReader(f):
            if line["kind"] != "map":
                continue
            figures = means[line["a"]]
            expected = {
                "components": mean(x["components"] for x in figures),
                "usable_components": mean(x["usable_components"] for x in figures),
                "witness_connectable_percent":
                    mean(100.0 * x["witness_connectable"] / w for x in figures),
                "witness_queries_percent":
                    mean(100.0 * x["witness_queries"] / pairs for x in figures),
            }.get(line["figure"])
            if expected is not None and abs(float(line["mean"]) - expected) > 1e-9:
                failures.append(f"{table}.csv {line['a']} {line['figure']}: "
                                f"{line['mean']} against {expected}")
    for entry in study[table]["pairs"]:
        a, b = entry["a"], entry["b"]
        for run_ in entry["runs"]:
            seed, ours = run_["seed"], run_
            theirs = run("compare", "--scene", scene,
                         "--a", f"{out}/maps/{a}-{seed}-{table}.json",
                         "--b", f"{out}/maps/{b}-{seed}-{table}.json")
            for key in ("spanning_a_to_b", "spanning_b_to_a", "revealing_a_to_b",
                        "trapped_a_to_b", "revealing_b_to_a", "trapped_b_to_a"):
                check(f"{table} {a}/{b} seed {seed} {key}", ours[key], theirs[key])
            checked += 1

if failures:
    print("study-e2e: " + "; ".join(failures[:10]), file=sys.stderr)
    sys.exit(1)
print(f"study-e2e: {checked} maps and pairs equal eval/compare")
