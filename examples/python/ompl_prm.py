"""OMPL's PRM in a `boxes` scene, streaming its roadmap to a roadmap-monitor sidecar and
stopping when the sidecar says the roadmap has converged.

    roadmap-monitor sidecar --scene scene.json --witness-count 200 --service demo &
    python examples/python/ompl_prm.py --scene scene.json --service demo

The roadmap grows in time slices (PRM.growRoadmap); after each slice the new milestones
and the new edges (PlannerData stores each edge in both directions: sent once) go to the
sidecar, then a checkpoint. OMPL 2.0.1's PRM.getPlannerData leaves out milestones without
edges, and those are exactly the revealing nodes: so the milestones are taken where PRM
makes them, from its valid-state sampler (each sample it accepts becomes a milestone, in
order; the milestone's id is its position), and PlannerData only gives the edges, its
vertices matched to milestones by their states. Prints one JSON object at the end: OMPL's
milestoneCount/edgeCount beside the sidecar's node and edge counts, how many milestones
PlannerData left out, and whether the run ended on convergence.
"""

import argparse
import json
import os
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "clients", "python"))

import roadmap_monitor_client as rmc  # noqa: E402
from ompl import base as ob  # noqa: E402
from ompl import geometric as og  # noqa: E402
from ompl import util as ou  # noqa: E402


def load_boxes(path):
    with open(path) as f:
        text = f.read()
    scene = json.loads(text)
    if scene.get("type") != "boxes":
        raise SystemExit("%s: type: only boxes scenes are supported here" % path)
    return scene, rmc.scene_fingerprint(text)


def make_validity(scene):
    obstacles = [(o["lower"], o["upper"]) for o in scene.get("obstacles", [])]
    lower, upper = scene["lower"], scene["upper"]
    d = len(lower)

    def valid(state):
        q = [state[i] for i in range(d)]
        if any(q[i] < lower[i] or q[i] > upper[i] for i in range(d)):
            return False
        # Closed obstacle boxes, as the monitor's reference space.
        for lo, hi in obstacles:
            if all(lo[i] <= q[i] <= hi[i] for i in range(d)):
                return False
        return True

    return valid


class RecordingSampler(ob.ValidStateSampler):
    """PRM's valid-state sampler: uniform samples, retried until valid, each accepted
    state kept in `states` (PRM.growRoadmap makes every accepted sample a milestone)."""

    def __init__(self, si, states, attempts=100):
        super().__init__(si)
        self.si = si
        self.uniform = si.allocStateSampler()
        self.states = states
        self.d = si.getStateDimension()
        self.attempts = attempts

    def sample(self, state):
        for _ in range(self.attempts):
            self.uniform.sampleUniform(state)
            if self.si.isValid(state):
                self.states.append(tuple(state[i] for i in range(self.d)))
                return True
        return False

    def sampleNear(self, state, near, distance):
        return False


def free_state(space, valid, d, lower, upper, seed_value):
    state = space.allocState()
    k = 0
    while True:
        k += 1
        for i in range(d):
            frac = ((seed_value * 7919 + k * 104729 * (i + 1)) % 1000) / 1000.0
            state[i] = lower[i] + frac * (upper[i] - lower[i])
        if valid(state):
            return state


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--scene", required=True, help="boxes scene JSON file (docs/metrics.md §5)")
    parser.add_argument("--service", required=True)
    parser.add_argument("--slice", type=float, default=0.05, help="seconds of growRoadmap per checkpoint")
    parser.add_argument("--max-seconds", type=float, default=60.0)
    parser.add_argument("--seed", type=int, default=0, help="OMPL's RNG seed (0: OMPL's own)")
    args = parser.parse_args()
    if args.seed:
        ou.RNG.setSeed(args.seed)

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
    milestones = []
    samplers = []  # the samplers stay alive as long as PRM may call them

    def allocate(info):
        sampler = RecordingSampler(info, milestones)
        samplers.append(sampler)
        return sampler

    si.setValidStateSamplerAllocator(allocate)
    si.setup()
    pdef = ob.ProblemDefinition(si)
    pdef.setStartAndGoalStates(
        free_state(space, valid, d, scene["lower"], scene["upper"], 1),
        free_state(space, valid, d, scene["lower"], scene["upper"], 2),
    )
    prm = og.PRM(si)
    prm.setProblemDefinition(pdef)
    prm.setup()

    client = rmc.SidecarClient(args.service, d, scene_fingerprint=fingerprint)
    result = {}
    try:
        sent_vertices = 0
        left_out = 0
        sent_edges = set()
        converged = False
        report = None
        checkpoints = 0
        start = time.monotonic()
        while time.monotonic() - start < args.max_seconds:
            prm.growRoadmap(args.slice)
            data = ob.PlannerData(si)
            prm.getPlannerData(data)
            if len(milestones) != prm.milestoneCount():
                raise SystemExit("sampled %d states but PRM has %d milestones"
                                 % (len(milestones), prm.milestoneCount()))
            for v in range(sent_vertices, len(milestones)):
                client.add_node(v, list(milestones[v]))
            sent_vertices = len(milestones)
            id_of = {q: i for i, q in enumerate(milestones)}
            n = data.numVertices()
            left_out = len(milestones) - n
            ids = []
            for v in range(n):
                state = data.getVertex(v).getState()
                ids.append(id_of[tuple(state[i] for i in range(d))])
            for v in range(n):
                for w in data.getEdges(v):
                    a, b = ids[v], ids[w]
                    edge = (a, b) if a < b else (b, a)
                    if edge not in sent_edges:
                        sent_edges.add(edge)
                        client.add_edge(edge[0], edge[1])
            checkpoints = client.checkpoint()
            report = client.wait_for_report(checkpoints, timeout=30.0)
            print(
                "checkpoint %d: %d nodes, %d edges, coverage %.3f, connectivity %.3f, revealing %d%s"
                % (report["checkpoint"], report["nodes"], report["edges"], report["coverage"],
                   report["connectivity"], report["revealing"],
                   ", converged" if report["converged"] else ""),
                file=sys.stderr,
            )
            if report["converged"]:
                converged = True
                break
        result = {
            "milestones": prm.milestoneCount(),
            "ompl_edges": prm.edgeCount(),
            "planner_data_edges": data.numEdges(),
            "planner_data_vertices": data.numVertices(),
            "left_out_by_planner_data": left_out,
            "sent_nodes": sent_vertices,
            "sent_edges": len(sent_edges),
            "sidecar_nodes": report["nodes"] if report else 0,
            "sidecar_edges": report["edges"] if report else 0,
            "rejected": sum(report["rejected_" + k] for k in ("nodes", "edges", "removals", "messages")) if report else 0,
            "checkpoints": checkpoints,
            "converged": converged,
            "stopped_by": report["stopped_by"] if report else None,
            "seconds": round(time.monotonic() - start, 3),
        }
    finally:
        client.close()
    print(json.dumps(result))
    return 0 if result.get("converged") else 1


if __name__ == "__main__":
    sys.exit(main())
