"""Batched inserts from Python against the Rust in-process path and the sidecar client, on
the same events, side by side in one run (rounds in rotating order, medians):

- `rust`: the core's `add_node` and `add_edge` called from Rust in this process
  (`_rust_inserts`), each node followed by its edges, as a planner connects the node it
  just added;
- `python_batch_1`: `Monitor.add_node` and `Monitor.add_edge`, one Python call per event;
- `python_batch_1000`: `Monitor.add_nodes(ids, qs, edges=pairs)` with numpy arrays of
  1,000 nodes and their edges per call (each node goes in with its edges);
- `python_batch_1000_split` beside `rust_nodes_then_edges`: `add_nodes(ids, qs)` then
  `add_edges(pairs)` per 1,000 nodes, and the core's `add_nodes` then `add_edge` in that
  order from Rust: every edge then arrives after its newer end stopped being the newest
  node (the core's slower path for late edges);
- `python_threaded_batch_1` / `python_threaded_batch_1000`: the same two Python paths with
  `Monitor(..., threaded=True)`, the monitor's work on its own thread: `planner` is the
  time in the calls (what the planner's thread pays), `end_to_end` until the monitor has
  applied every event; `threaded_over_inline_*` is the planner's time over the inline
  path's, within each round, and `threaded_over_inline_cpu_*` the same for the planner
  thread's CPU time (`*_cpu_ns_per_event`: on a busy machine the wall time also counts
  the time that other processes, and the monitor's thread, took the planner's core);
- `sidecar_batch_1` / `sidecar_batch_1000`: the sidecar client
  (clients/python/roadmap_monitor_client.py) to a `roadmap-monitor sidecar` process,
  flushed after every event or every 1,000 events: `planner` is the time in the client's
  calls, `end_to_end` until the sidecar's report counts every event.

ns per event = time / (nodes + edges); no checkpoint is timed (inserts ask nothing). Each
Python path runs right beside its Rust path; the ratios are taken within each round, then
the median.

    python clients/python/benches/bench_inserts.py --json [--quick] [--rounds N] [--no-sidecar]

Prints one JSON object.
"""

import argparse
import json
import os
import statistics
import subprocess
import sys
import time

import numpy as np

import roadmap_monitor as rm
from roadmap_monitor import roadmap_monitor as native

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.abspath(os.path.join(HERE, "..", "..", ".."))
BATCH = 1000


def workload(nodes, degree, seed):
    """`nodes` valid 4-D configurations of boxes-4d, each joined to `degree` earlier nodes
    drawn at random (the monitor trusts the planner's edges: inserts never ask)."""
    scene = rm.Scene("boxes-4d")
    qs = scene.sample_witnesses(nodes, seed=seed)
    rng = np.random.default_rng(seed)
    pairs = []
    for j in range(1, nodes):
        for i in sorted(set(rng.integers(0, j, size=min(degree, j)).tolist())):
            pairs.append((i, j))
    return scene, np.arange(nodes, dtype=np.uint64), qs, np.array(pairs, dtype=np.uint64)


def python_batch_1(scene, witnesses, ids, qs, pairs, threaded=False):
    monitor = rm.Monitor(rm.MonitorConfig(4, witnesses), scene, threaded=threaded)
    ends = np.searchsorted(pairs[:, 1], ids, side="right").tolist()
    pair_list = pairs.tolist()
    rows = list(qs)
    start, cpu, k = time.perf_counter_ns(), time.thread_time_ns(), 0
    for i, q in zip(ids.tolist(), rows):
        monitor.add_node(i, q)
        while k < ends[i]:
            monitor.add_edge(pair_list[k][0], i)
            k += 1
    return finish(monitor, start, cpu, len(ids), len(pairs), threaded)


def finish(monitor, start, cpu, nodes, edges, threaded):
    """The time in the calls; threaded, also until the monitor applied them all, and the
    planner thread's CPU time in the calls (on a busy machine the wall time also counts
    the time other processes took the core)."""
    elapsed, cpu = time.perf_counter_ns() - start, time.thread_time_ns() - cpu
    assert monitor.nodes == nodes and monitor.edges == edges  # waits for the thread
    end_to_end = time.perf_counter_ns() - start
    monitor.close()
    return (elapsed, end_to_end, cpu) if threaded else (elapsed, cpu)


def python_batch_1000(scene, witnesses, ids, qs, pairs, split=False, threaded=False):
    monitor = rm.Monitor(rm.MonitorConfig(4, witnesses), scene, threaded=threaded)
    cuts = np.searchsorted(pairs[:, 1], np.arange(0, len(ids) + BATCH, BATCH), side="left")
    blocks = [(ids[s:s + BATCH], qs[s:s + BATCH], pairs[cuts[b]:cuts[b + 1]])
              for b, s in enumerate(range(0, len(ids), BATCH))]
    start, cpu = time.perf_counter_ns(), time.thread_time_ns()
    for block_ids, block_qs, block_pairs in blocks:
        if split:
            monitor.add_nodes(block_ids, block_qs)
            monitor.add_edges(block_pairs)
        else:
            monitor.add_nodes(block_ids, block_qs, edges=block_pairs)
    return finish(monitor, start, cpu, len(ids), len(pairs), threaded)


def rust(scene, witnesses, ids, qs, pairs, block):
    return native._rust_inserts(scene, witnesses, ids, qs, pairs, block)


def sidecar(binary, scene, witnesses, ids, qs, pairs, flush_every, round_index):
    sys.path.insert(0, os.path.join(ROOT, "clients", "python"))
    import roadmap_monitor_client as rmc

    service = "bench-inserts-%d-%d-%d" % (os.getpid(), flush_every, round_index)
    process = subprocess.Popen([binary, "sidecar", "--scene", "boxes-4d", "--witness-count",
                                str(len(witnesses)), "--service", service, "--once"],
                               stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        client = None
        for _ in range(200):
            try:
                client = rmc.SidecarClient(service, 4, scene_fingerprint=scene.fingerprint)
                break
            except (rmc.Refused, rmc.Disconnected, Exception):
                time.sleep(0.05)
        if client is None:
            raise RuntimeError("the sidecar did not answer: %s" % process.stderr.read())
        ends = np.searchsorted(pairs[:, 1], ids, side="right").tolist()
        pair_list, rows = pairs.tolist(), qs.tolist()
        start, k, pending = time.perf_counter_ns(), 0, 0
        for i in ids.tolist():
            client.add_node(i, rows[i])
            pending += 1
            if pending >= flush_every:
                client.flush()
                pending = 0
            while k < ends[i]:
                client.add_edge(pair_list[k][0], i)
                k += 1
                pending += 1
                if pending >= flush_every:
                    client.flush()
                    pending = 0
        planner = time.perf_counter_ns() - start
        report = client.wait_for_report(client.checkpoint(), timeout=120.0)
        end_to_end = time.perf_counter_ns() - start
        if (report["nodes"], report["edges"]) != (len(ids), len(pairs)):
            raise RuntimeError("the sidecar counted %s nodes, %s edges" % (report["nodes"], report["edges"]))
        client.close()
        return planner, end_to_end
    finally:
        try:
            process.wait(timeout=10)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--json", action="store_true", help="print one JSON object (the default output)")
    parser.add_argument("--quick", action="store_true", help="a short smoke run (smaller sizes)")
    parser.add_argument("--nodes", type=int, default=None)
    parser.add_argument("--degree", type=int, default=5)
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--no-sidecar", action="store_true")
    parser.add_argument("--binary", default=None, help="the roadmap-monitor binary (default: the release build)")
    args = parser.parse_args()
    nodes = args.nodes or (5000 if args.quick else 50000)
    rounds = 2 if args.quick else args.rounds
    scene, ids, qs, pairs = workload(nodes, args.degree, seed=7)
    witnesses = scene.sample_witnesses(100, seed=1)
    events = len(ids) + len(pairs)
    binary = args.binary or os.path.join(os.environ.get("CARGO_TARGET_DIR", os.path.join(ROOT, "target")),
                                         "release", "roadmap-monitor")
    paths = {
        "rust": lambda r: rust(scene, witnesses, ids, qs, pairs, 1),
        "rust_nodes_then_edges": lambda r: rust(scene, witnesses, ids, qs, pairs, BATCH),
        "python_batch_1": lambda r: python_batch_1(scene, witnesses, ids, qs, pairs),
        "python_batch_1000": lambda r: python_batch_1000(scene, witnesses, ids, qs, pairs),
        "python_batch_1000_split": lambda r: python_batch_1000(scene, witnesses, ids, qs, pairs, split=True),
        "python_threaded_batch_1": lambda r: python_batch_1(scene, witnesses, ids, qs, pairs, threaded=True),
        "python_threaded_batch_1000": lambda r: python_batch_1000(scene, witnesses, ids, qs, pairs, threaded=True),
    }
    if not args.no_sidecar:
        paths["sidecar_batch_1"] = lambda r: sidecar(binary, scene, witnesses, ids, qs, pairs, 1, r)
        paths["sidecar_batch_1000"] = lambda r: sidecar(binary, scene, witnesses, ids, qs, pairs, BATCH, r)
    # Each Python path runs right beside its Rust path (alternating which goes first); the
    # groups rotate from round to round.
    groups = [["rust", "python_batch_1", "python_batch_1000", "python_threaded_batch_1", "python_threaded_batch_1000"],
              ["rust_nodes_then_edges", "python_batch_1000_split"]]
    groups += [[name] for name in paths if name.startswith("sidecar")]
    times = {name: [] for name in paths}
    for r in range(rounds):
        for group in groups[r % len(groups):] + groups[:r % len(groups)]:
            for name in (group if r % 2 == 0 else group[::-1]):
                times[name].append(paths[name](r))
    # Wall times, and the CPU time of the planner thread (last) of the Python paths.
    cpu = {name: [t[-1] for t in times[name]] for name in times if name.startswith("python_") and "split" not in name}
    for name in ("python_batch_1", "python_batch_1000", "python_batch_1000_split"):
        times[name] = [t[0] for t in times[name]]
    out = {"nodes": len(ids), "edges": len(pairs), "events": events, "dimension": 4,
           "witnesses": len(witnesses), "rounds": rounds, "batch": BATCH}
    per_event = lambda values: round(statistics.median(values) / events, 1)
    for name in ("rust", "python_batch_1", "python_batch_1000", "rust_nodes_then_edges",
                 "python_batch_1000_split"):
        out[name + "_ns_per_event"] = per_event(times[name])
    for name in ("python_threaded_batch_1", "python_threaded_batch_1000", "sidecar_batch_1", "sidecar_batch_1000"):
        if name in times:
            out[name + "_planner_ns_per_event"] = per_event([t[0] for t in times[name]])
            out[name + "_end_to_end_ns_per_event"] = per_event([t[1] for t in times[name]])
    # The ratio within each round, then the median: both sides of a round ran back to back.
    for name, python, rust_path in (("batch_1", "python_batch_1", "rust"),
                                    ("batch_1000", "python_batch_1000", "rust"),
                                    ("batch_1000_split", "python_batch_1000_split", "rust_nodes_then_edges")):
        ratios = [p / r for p, r in zip(times[python], times[rust_path])]
        out["python_over_rust_" + name] = round(statistics.median(ratios), 2)
    for name in ("batch_1", "batch_1000"):
        threaded, inline = "python_threaded_" + name, "python_" + name
        ratios = [t[0] / p for t, p in zip(times[threaded], times[inline])]
        out["threaded_over_inline_" + name] = round(statistics.median(ratios), 2)
        ratios = [t / p for t, p in zip(cpu[threaded], cpu[inline])]
        out["threaded_over_inline_cpu_" + name] = round(statistics.median(ratios), 2)
        out[threaded + "_planner_cpu_ns_per_event"] = per_event(cpu[threaded])
        out[inline + "_cpu_ns_per_event"] = per_event(cpu[inline])
    out["target_python_over_rust_batch_1000"] = 2.0
    out["meets_target"] = out["python_over_rust_batch_1000"] <= 2.0
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
