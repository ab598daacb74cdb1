#!/usr/bin/env bash
# The Python module (clients/python): a fresh virtual environment, `pip install` of the
# module from this checkout, its pytest suite (parity with `roadmap-monitor eval` and
# `replay`, every bad input, a callable local planner, snapshots, the GIL); then OMPL 2.0.1's
# PRM with the monitor in process against the same planner streaming to a real sidecar on
# the same seeds: every checkpoint's report equal, figure for figure; then a quick run of
# the insert benchmark.
set -euo pipefail
ROOT="$(cd "$(dirname "$0")/.." && pwd)"
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$ROOT/target}"
# The module builds in a target directory of its own: as a dependency the main crate is
# built with other features, and its cdylib has no hash in its name (deps/libroadmap_monitor.so
# would be overwritten under the C ABI's build).
MODULE_TARGET="$CARGO_TARGET_DIR/python-module"
WORK="$(mktemp -d)"
VENV="$WORK/venv"
SIDECAR_PID=""
cleanup() {
    if [ -n "$SIDECAR_PID" ] && kill -0 "$SIDECAR_PID" 2>/dev/null; then kill "$SIDECAR_PID" 2>/dev/null || true; fi
    rm -rf "$WORK"
}
trap cleanup EXIT
fail() { echo "python-e2e: $*" >&2; exit 1; }

if ! python3 -m venv "$VENV" 2>/dev/null; then
    rm -rf "$VENV"
    apt-get update -qq && apt-get install -y -qq python3-venv >/dev/null
    python3 -m venv "$VENV"
fi
PY="$VENV/bin/python"
"$PY" -m pip install --quiet --disable-pip-version-check --upgrade pip
CARGO_TARGET_DIR="$MODULE_TARGET" "$PY" -m pip install --quiet --disable-pip-version-check \
    "$ROOT/clients/python[test]" ompl==2.0.1 iceoryx2==0.10.0
"$PY" -c "import roadmap_monitor as rm; print('python-e2e: roadmap_monitor', rm.__version__, 'from', rm.__file__)"

(cd "$ROOT" && cargo build --release --quiet --bin roadmap-monitor)
BIN="$CARGO_TARGET_DIR/release/roadmap-monitor"

# The suite runs from its folder, on the installed module (not the source tree).
(cd "$ROOT/clients/python" && ROADMAP_MONITOR_BIN="$BIN" "$PY" -m pytest -q -p no:cacheprovider tests)

# OMPL's PRM, in process and over the sidecar, same scene, witnesses, criterion and seeds.
cat > "$WORK/scene.json" <<'JSON'
{"type": "boxes", "lower": [0, 0], "upper": [1, 1], "obstacles": [
  {"lower": [0.45, 0.0], "upper": [0.55, 0.45]},
  {"lower": [0.45, 0.52], "upper": [0.55, 1.0]},
  {"lower": [0.1, 0.7], "upper": [0.35, 0.75]},
  {"lower": [0.7, 0.2], "upper": [0.75, 0.6]}
]}
JSON
EXAMPLE="$ROOT/examples/python/ompl_prm_inprocess.py"
timeout 300 "$PY" "$EXAMPLE" --scene "$WORK/scene.json" --witness-count 200 --witness-seed 1 --seed 7 --slice 10 \
    --reports "$WORK/inprocess.jsonl" > "$WORK/inprocess.json" 2> "$WORK/inprocess.err" \
    || { tail -n 5 "$WORK/inprocess.err"; fail "the in-process example did not stop on the monitor's word"; }
timeout 300 "$PY" "$EXAMPLE" --scene "$WORK/scene.json" --witness-count 200 --witness-seed 1 --seed 7 --slice 10 \
    --threaded --reports "$WORK/threaded.jsonl" > "$WORK/threaded.json" 2> "$WORK/threaded.err" \
    || { tail -n 5 "$WORK/threaded.err"; fail "the threaded example did not stop on the monitor's word"; }
SERVICE="ci-python-e2e-$$"
"$BIN" sidecar --scene "$WORK/scene.json" --witness-count 200 --seed 1 --service "$SERVICE" --once \
    > /dev/null 2> "$WORK/sidecar.err" &
SIDECAR_PID=$!
timeout 300 "$PY" "$EXAMPLE" --scene "$WORK/scene.json" --witness-count 200 --witness-seed 1 --seed 7 --slice 10 \
    --sidecar "$SERVICE" --reports "$WORK/sidecar.jsonl" > "$WORK/sidecar.json" 2> "$WORK/sidecar-planner.err" \
    || { tail -n 5 "$WORK/sidecar-planner.err"; cat "$WORK/sidecar.err"; fail "the sidecar route did not stop on the monitor's word"; }
for _ in $(seq 1 100); do kill -0 "$SIDECAR_PID" 2>/dev/null || break; sleep 0.1; done
"$PY" - "$WORK" <<'PY'
import json, os, sys
work = sys.argv[1]
runs = {k: json.load(open(os.path.join(work, k + ".json"))) for k in ("inprocess", "sidecar")}
reports = {k: [json.loads(l) for l in open(os.path.join(work, k + ".jsonl"))] for k in runs}
a, b = reports["inprocess"], reports["sidecar"]
failures = []
if len(a) != len(b):
    failures.append("%d checkpoints in process, %d over the sidecar" % (len(a), len(b)))
common = sorted(set(a[0]) & set(b[0])) if a and b else []
for i, (x, y) in enumerate(zip(a, b)):
    bad = [k for k in common if x[k] != y[k]]
    if bad:
        failures.append("checkpoint %d differs on %s: %s vs %s" % (i + 1, bad, [x[k] for k in bad], [y[k] for k in bad]))
        break
for key in ("milestones", "ompl_edges", "nodes", "edges", "checkpoints", "converged", "stopped_by"):
    if runs["inprocess"][key] != runs["sidecar"][key]:
        failures.append("%s: %s in process, %s over the sidecar" % (key, runs["inprocess"][key], runs["sidecar"][key]))
r = runs["inprocess"]
if not r["converged"] or r["stopped_by"] != "confident":
    failures.append("the run did not end on convergence: %s" % r)
if r["nodes"] != r["milestones"] or r["edges"] != r["ompl_edges"]:
    failures.append("the monitor has %s nodes and %s edges, OMPL %s milestones and %s edges"
                    % (r["nodes"], r["edges"], r["milestones"], r["ompl_edges"]))
if len(common) < 20:
    failures.append("only %d fields in common: %s" % (len(common), common))
# Threaded, one checkpoint in flight: the same reports, the stop read one slice later.
t = json.load(open(os.path.join(work, "threaded.json")))
threaded = [json.loads(l) for l in open(os.path.join(work, "threaded.jsonl"))]
if threaded[:len(a)] != a:
    failures.append("the threaded run's first %d reports differ from the inline run's" % len(a))
if t["first_stop_checkpoint"] != r["first_stop_checkpoint"] or t["checkpoints"] != r["checkpoints"] + 1:
    failures.append("threaded: first stop at checkpoint %s of %s, inline at %s of %s"
                    % (t["first_stop_checkpoint"], t["checkpoints"], r["first_stop_checkpoint"], r["checkpoints"]))
if t["nodes"] != t["milestones"] or t["edges"] != t["ompl_edges"] or t["checkpoints"] != len(threaded):
    failures.append("threaded: the last report does not hold every milestone and edge: %s" % t)
if failures:
    print("python-e2e: OMPL in process against the sidecar: FAILED: " + "; ".join(failures))
    print("0 passed, 1 failed")
    sys.exit(1)
print("python-e2e: OMPL PRM in process and over the sidecar: %d checkpoints, %d fields each, equal; "
      "stopped by %s at %d milestones, %d edges (monitor %.3f s of %.3f s in process); threaded: "
      "the same reports, stopped %d checkpoint(s) later" % (len(a), len(common), r["stopped_by"], r["milestones"],
      r["ompl_edges"], r["monitor_seconds"], r["seconds"], t["checkpoints"] - r["checkpoints"]))
print("1 passed, 0 failed")
PY

# The insert benchmark, quick (the figures of a full run are in docs/python.md).
"$PY" "$ROOT/clients/python/benches/bench_inserts.py" --json --quick --binary "$BIN"
