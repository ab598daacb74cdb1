"""The module against `roadmap-monitor eval` and `replay` on the same roadmaps and events:
every figure equal, bit for bit (both sides print shortest round-trip decimals)."""

import json

import numpy as np
import pytest

import roadmap_monitor as rm
from conftest import grow, run_cli


def write_roadmap(path, ids, qs, edges):
    nodes = [{"id": int(i), "q": [float(x) for x in q]} for i, q in zip(ids, qs)]
    with open(path, "w") as f:
        json.dump({"nodes": nodes, "edges": [[int(a), int(b)] for a, b in edges]}, f)


def write_witnesses(path, witnesses):
    with open(path, "w") as f:
        json.dump({"witnesses": [[float(x) for x in w] for w in witnesses]}, f)


@pytest.mark.parametrize("scene_name, n, radius, basis", [
    ("boxes-2d", 400, 0.12, "largest"),
    ("boxes-4d", 300, 0.35, "total"),
    ("hook-2d", 150, 0.3, "largest"),
])
def test_figures_equal_eval(workdir, scene_name, n, radius, basis):
    scene = rm.Scene(scene_name)
    ids, qs, edges = grow(scene, n, seed=11, radius=radius)
    witnesses = scene.sample_witnesses(60, seed=12)
    write_roadmap(workdir / "roadmap.json", ids, qs, edges)
    write_witnesses(workdir / "witnesses.json", witnesses)
    (expected,) = run_cli("eval", "--scene", scene_name, "--roadmap", str(workdir / "roadmap.json"),
                          "--witnesses", str(workdir / "witnesses.json"), "--usable-basis", basis,
                          "--usable-fraction", "0.05", "--json")
    monitor = rm.Monitor(rm.MonitorConfig(scene.dimension, witnesses, usable_basis=basis, usable_fraction=0.05), scene)
    monitor.add_nodes(ids, qs)
    monitor.add_edges(edges)
    got = monitor.figures().to_dict()
    assert got["components"] > 1 or scene_name == "boxes-4d"
    assert {k: expected[k] for k in got} == got


def events_of(ids, qs, edges, rng):
    """A stream in six blocks, each closed by a checkpoint, with removed edges, a removed
    node that comes back (with its configuration) at the start of the next block, and a node after the last
    checkpoint. Ids are 0..n-1 and each edge's second end is its later node."""
    events, added, removed = [], [], None
    step = len(ids) // 6
    for block, start in enumerate(range(0, len(ids), step)):
        if block == 2:
            events.append({"op": "node", "id": removed, "q": qs[removed].tolist()})
        for i in range(start, min(start + step, len(ids))):
            events.append({"op": "node", "id": int(ids[i]), "q": qs[i].tolist()})
        for a, b in edges[(edges[:, 1] >= start) & (edges[:, 1] < start + step)]:
            events.append({"op": "edge", "a": int(a), "b": int(b)})
            added.append((int(a), int(b)))
        for k in rng.choice(len(added), size=min(2, len(added)), replace=False):
            a, b = added.pop(k if k < len(added) else -1)
            events.append({"op": "remove_edge", "a": b, "b": a})
        if block == 1:
            removed = int(ids[start - 1])
            events.append({"op": "remove_node", "id": removed})
            added = [e for e in added if removed not in e]
        events.append({"op": "checkpoint"})
    events.append({"op": "node", "id": len(ids), "q": qs[0].tolist()})
    return events


def apply(monitor, event):
    op = event["op"]
    if op == "node":
        monitor.add_node(event["id"], event["q"])
    elif op == "edge":
        monitor.add_edge(event["a"], event["b"])
    elif op == "remove_edge":
        monitor.remove_edge(event["a"], event["b"])
    elif op == "remove_node":
        monitor.remove_node(event["id"])
    elif op == "checkpoint":
        return monitor.checkpoint()
    return None


@pytest.mark.parametrize("scene_name, criterion", [("boxes-2d", "confident"), ("maze-2d", "spec3b:window=2")])
def test_reports_equal_replay(workdir, scene_name, criterion):
    scene = rm.Scene(scene_name)
    ids, qs, edges = grow(scene, 240, seed=21, radius=0.2)
    witnesses = scene.sample_witnesses(50, seed=22)
    events = events_of(ids, qs, edges, np.random.default_rng(23))
    assert {e["op"] for e in events} == {"node", "edge", "remove_edge", "remove_node", "checkpoint"}
    with open(workdir / "events.jsonl", "w") as f:
        for e in events:
            f.write(json.dumps(e) + "\n")
    write_witnesses(workdir / "witnesses.json", witnesses)
    expected = run_cli("replay", "--scene", scene_name, "--events", str(workdir / "events.jsonl"),
                       "--witnesses", str(workdir / "witnesses.json"), "--criterion", criterion, "--json")
    monitor = rm.Monitor(rm.MonitorConfig(scene.dimension, witnesses, criterion=criterion), scene)
    got = [r.to_dict() for r in (apply(monitor, e) for e in events) if r is not None]
    got.append(monitor.checkpoint().to_dict())  # replay reports the events after the last checkpoint
    assert len(got) == len(expected) > 5
    for g, e in zip(got, expected):
        assert {k: e[k] for k in g} == g
