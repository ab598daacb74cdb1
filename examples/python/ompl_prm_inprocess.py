"""OMPL's PRM in a `boxes` scene with the roadmap monitor in the same process: PRM grows
under a PlannerTerminationCondition that is true once the monitor says stop.

    pip install ./clients/python ompl==2.0.1
    python examples/python/ompl_prm_inprocess.py --scene scene.json --witness-count 200 --seed 1

PRM.growRoadmapPtc grows `--slice` milestones at a time (a count, not a time, so that a
seed gives one run); after each slice the new milestones and PRM's new edges go to the
monitor in one call (`Monitor.add_nodes(ids, qs, edges=...)`), then a checkpoint. The
milestones are taken where PRM makes them, from its valid-state sampler (OMPL 2.0.1's
PlannerData leaves out milestones without edges, which are the revealing nodes); the OMPL
scaffolding is that of `ompl_prm.py`, which streams the same roadmap to a sidecar.

With `--sidecar SERVICE` the same planner streams to a `roadmap-monitor sidecar --scene
scene.json --witness-count N --seed S --service SERVICE` process through the sidecar client
instead: on the same seeds both routes give the same reports, figure for figure
(ci/python-e2e.sh checks it). With `--threaded` the monitor works on a thread of its own
(`Monitor(..., threaded=True)`): after each slice the planner queues the slice and asks for a
checkpoint without waiting (`request_checkpoint()`), and goes on sampling while the thread
takes it. One checkpoint is in flight at most: before queuing the next slice the planner
takes the previous one's report (`wait_reports()`, which waits only if the thread is still
at it), so it stops one slice later than inline, on the same reports, checkpoint for
checkpoint. `--reports FILE` writes every checkpoint's report as JSON lines.
Prints one JSON object at the end.
"""

import argparse
import json
import os
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)

import numpy as np  # noqa: E402
from ompl import base as ob  # noqa: E402
from ompl import geometric as og  # noqa: E402
from ompl import util as ou  # noqa: E402
from ompl_prm import RecordingSampler, free_state, load_boxes, make_validity  # noqa: E402


class InProcess:
    """The monitor in this process, asking the scene in Rust (threaded: on its own thread)."""

    def __init__(self, args, dimension):
        import roadmap_monitor as rm

        config = rm.MonitorConfig(dimension, witness_count=args.witness_count,
                                  seed=args.witness_seed, criterion=args.criterion)
        self.threaded = args.threaded
        self.where = "thread" if self.threaded else "process"
        self.monitor = rm.Monitor(config, args.scene, threaded=self.threaded)

    def send(self, ids, qs, edges):
        """The reports that have arrived, and whether one says stop."""
        if not self.threaded:
            self.monitor.add_nodes(ids, qs, edges=edges)  # each node with its edges: one call
            report = self.monitor.checkpoint()
            return [report.to_dict()], self.monitor.should_stop()
        # The previous slice's report, taken while the planner grew this slice.
        arrived = [r.to_dict() for r in self.monitor.wait_reports()]
        self.monitor.add_nodes(ids, qs, edges=edges)  # queued
        self.monitor.request_checkpoint()  # queued: the planner goes on
        return arrived, any(r["stopped_by"] is not None for r in arrived)

    def close(self):
        """The reports still to come (every requested checkpoint's), the thread joined."""
        rest = [r.to_dict() for r in self.monitor.wait_reports()] if self.threaded else []
        self.monitor.close()
        return rest


class Sidecar:
    """The same calls over the sidecar client (clients/python/roadmap_monitor_client.py)."""

    where = "sidecar"

    def __init__(self, args, dimension, fingerprint):
        sys.path.insert(0, os.path.join(HERE, "..", "..", "clients", "python"))
        import roadmap_monitor_client as rmc

        self.client = rmc.SidecarClient(args.sidecar, dimension, scene_fingerprint=fingerprint)

    def send(self, ids, qs, edges):
        for i, q in zip(ids.tolist(), qs.tolist()):
            self.client.add_node(i, q)
        for a, b in edges.tolist():
            self.client.add_edge(a, b)
        report = self.client.wait_for_report(self.client.checkpoint(), timeout=30.0)
        return [report], report["stopped_by"] is not None

    def close(self):
        self.client.close()
        return []


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--scene", required=True, help="boxes scene JSON file (docs/metrics.md §5)")
    parser.add_argument("--witness-count", type=int, default=200)
    parser.add_argument("--witness-seed", type=int, default=1, help="the seed of the witness draws")
    parser.add_argument("--criterion", default="confident")
    parser.add_argument("--seed", type=int, default=1, help="OMPL's RNG seed")
    parser.add_argument("--slice", type=int, default=50, help="milestones per checkpoint")
    parser.add_argument("--max-seconds", type=float, default=60.0)
    parser.add_argument("--sidecar", metavar="SERVICE", help="stream to this sidecar instead")
    parser.add_argument("--threaded", action="store_true",
                        help="the monitor in process on a thread of its own, checkpoints not waited for")
    parser.add_argument("--reports", help="write every checkpoint's report here, as JSON lines")
    args = parser.parse_args()
    ou.RNG.setSeed(args.seed)
    ou.setLogLevel(ou.LOG_WARN)

    scene, fingerprint = load_boxes(args.scene)
    d = len(scene["lower"])
    space = ob.RealVectorStateSpace(d)
    bounds = ob.RealVectorBounds(d)
    for i in range(d):
        bounds.setLow(i, float(scene["lower"][i]))
        bounds.setHigh(i, float(scene["upper"][i]))
    space.setBounds(bounds)
    si = ob.SpaceInformation(space)
    valid = make_validity(scene)
    si.setStateValidityChecker(valid)
    milestones, samplers = [], []

    def allocate(info):
        sampler = RecordingSampler(info, milestones)
        samplers.append(sampler)  # alive as long as PRM may call it
        return sampler

    si.setValidStateSamplerAllocator(allocate)
    si.setup()
    pdef = ob.ProblemDefinition(si)
    pdef.setStartAndGoalStates(free_state(space, valid, d, scene["lower"], scene["upper"], 1),
                               free_state(space, valid, d, scene["lower"], scene["upper"], 2))
    prm = og.PRM(si)
    prm.setProblemDefinition(pdef)
    prm.setup()

    monitor = Sidecar(args, d, fingerprint) if args.sidecar else InProcess(args, d)
    reports, stop, monitor_seconds = [], False, 0.0
    sent_nodes, sent_edges = 0, set()
    start = time.monotonic()
    deadline = start + args.max_seconds
    # The planner's termination condition asks the monitor (and the time budget).
    done = ob.PlannerTerminationCondition(lambda: stop or time.monotonic() >= deadline)
    try:
        while not done():
            target = prm.milestoneCount() + args.slice
            prm.growRoadmapPtc(ob.PlannerTerminationCondition(
                lambda: done() or prm.milestoneCount() >= target))
            data = ob.PlannerData(si)
            prm.getPlannerData(data)
            id_of = {q: i for i, q in enumerate(milestones)}
            ids = [id_of[tuple(data.getVertex(v).getState()[i] for i in range(d))]
                   for v in range(data.numVertices())]
            new_edges = sorted({(min(ids[v], ids[w]), max(ids[v], ids[w]))
                                for v in range(len(ids)) for w in data.getEdges(v)} - sent_edges)
            sent_edges.update(new_edges)
            tic = time.perf_counter()
            arrived, stop = monitor.send(np.arange(sent_nodes, len(milestones), dtype=np.uint64),
                                        np.array(milestones[sent_nodes:], dtype=np.float64).reshape(-1, d),
                                        np.array(new_edges, dtype=np.uint64).reshape(-1, 2))
            monitor_seconds += time.perf_counter() - tic
            sent_nodes = len(milestones)
            for report in arrived:
                reports.append(report)
                print("checkpoint %d: %d nodes, %d edges, coverage %.3f, connectivity %.3f%s"
                      % (report["checkpoint"], report["nodes"], report["edges"], report["coverage"],
                         report["connectivity"],
                         ", stop: %s" % report["stopped_by"] if report["stopped_by"] else ""),
                      file=sys.stderr)
    finally:
        tic = time.perf_counter()
        reports.extend(monitor.close())
        monitor_seconds += time.perf_counter() - tic
    if args.reports:
        with open(args.reports, "w") as f:
            for r in reports:
                f.write(json.dumps(r) + "\n")
    last = reports[-1] if reports else {}
    print(json.dumps({
        "monitor_in": monitor.where,
        "milestones": prm.milestoneCount(),
        "ompl_edges": prm.edgeCount(),
        "nodes": last.get("nodes"),
        "edges": last.get("edges"),
        "checkpoints": len(reports),
        # The checkpoint whose report first said stop (threaded: the planner read it later).
        "first_stop_checkpoint": next((r["checkpoint"] for r in reports if r["stopped_by"]), None),
        "converged": bool(last.get("converged")),
        "stopped_by": last.get("stopped_by"),
        "seconds": round(time.monotonic() - start, 3),
        "monitor_seconds": round(monitor_seconds, 3),
    }))
    return 0 if stop else 1


if __name__ == "__main__":
    sys.exit(main())
