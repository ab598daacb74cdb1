"""A Python callable as the local planner: the same reports as the built-in scene when it
answers as the scene does; the GIL is free while the monitor asks a built-in scene."""

import threading
import time

import numpy as np

import roadmap_monitor as rm
from conftest import grow

BOXES_2D = rm.Scene("boxes-2d")


def python_boxes(scene_json):
    """The docs/metrics.md §4 reference space in Python: the closed segment meets no closed
    obstacle box (the slab test, operation for operation as the crate's)."""
    import json

    scene = json.loads(scene_json)
    boxes = [(o["lower"], o["upper"]) for o in scene["obstacles"]]

    def meets(lo, hi, p, q):
        enter, leave = 0.0, 1.0
        for i in range(len(p)):
            delta = q[i] - p[i]
            if delta == 0.0:
                if p[i] < lo[i] or p[i] > hi[i]:
                    return False
                continue
            t0, t1 = (lo[i] - p[i]) / delta, (hi[i] - p[i]) / delta
            if t0 > t1:
                t0, t1 = t1, t0
            enter, leave = max(enter, t0), min(leave, t1)
            if enter > leave:
                return False
        return True

    def visible(p, q):
        p, q = p.tolist(), q.tolist()
        return not any(meets(lo, hi, p, q) for lo, hi in boxes)

    return visible


BOXES_2D_JSON = """{"type": "boxes", "lower": [0, 0], "upper": [1, 1], "obstacles": [
  {"lower": [0.30, 0.0], "upper": [0.36, 0.60]}, {"lower": [0.30, 0.63], "upper": [0.36, 1.0]},
  {"lower": [0.64, 0.0], "upper": [0.70, 0.20]}, {"lower": [0.64, 0.225], "upper": [0.70, 1.0]},
  {"lower": [0.08, 0.15], "upper": [0.22, 0.25]}, {"lower": [0.10, 0.55], "upper": [0.18, 0.90]},
  {"lower": [0.45, 0.35], "upper": [0.55, 0.45]}, {"lower": [0.78, 0.55], "upper": [0.92, 0.62]},
  {"lower": [0.80, 0.75], "upper": [0.86, 1.0]}]}"""


def run(monitor, ids, qs, edges, batches=5):
    reports = []
    step = len(ids) // batches
    for start in range(0, len(ids), step):
        monitor.add_nodes(ids[start:start + step], qs[start:start + step])
        monitor.add_edges(edges[(edges[:, 1] >= start) & (edges[:, 1] < start + step)])
        reports.append(monitor.checkpoint().to_dict())
    return reports


def test_the_python_mirror_answers_as_the_scene():
    assert rm.Scene.from_json(BOXES_2D_JSON).fingerprint == BOXES_2D.fingerprint
    visible = python_boxes(BOXES_2D_JSON)
    rng = np.random.default_rng(1)
    pairs = rng.random((3000, 2, 2))
    answers = [(visible(p, q), BOXES_2D.visible(p, q)) for p, q in pairs]
    assert all(a == b for a, b in answers)
    assert 0 < sum(a for a, _ in answers) < len(answers)


def test_a_callable_equal_to_the_scene_gives_the_same_reports():
    ids, qs, edges = grow(BOXES_2D, 300, seed=31, radius=0.15)
    config = rm.MonitorConfig(2, witness_count=80, seed=32)
    built_in = rm.Monitor(config, BOXES_2D)
    mirrored = rm.Monitor(config, visible=python_boxes(BOXES_2D_JSON), lower=[0, 0], upper=[1, 1])
    through_scene = rm.Monitor(config, visible=BOXES_2D.visible, lower=[0, 0], upper=[1, 1])
    # The callable draws the same witnesses within its bounds (valid where visible(q, q)).
    assert np.array_equal(built_in.witnesses, mirrored.witnesses)
    expected = run(built_in, ids, qs, edges)
    assert expected[-1]["oracle_calls"] > 1000
    assert run(mirrored, ids, qs, edges) == expected
    assert run(through_scene, ids, qs, edges) == expected


def test_the_gil_is_free_while_a_built_in_scene_is_asked():
    scene = rm.Scene("boxes-4d")
    monitor = rm.Monitor(rm.MonitorConfig(4, witness_count=400, seed=1), scene)
    qs = scene.sample_witnesses(20000, seed=2)
    monitor.add_nodes(np.arange(20000), qs)
    counter = {"n": 0, "stop": False, "refused": None}

    def spin():
        while not counter["stop"]:
            counter["n"] += 1
            if counter["refused"] is None and counter["n"] % 64 == 0:
                try:
                    monitor.nodes  # a second thread while the checkpoint runs: refused, no race
                except RuntimeError as e:
                    counter["refused"] = str(e)

    thread = threading.Thread(target=spin)
    thread.start()
    try:
        time.sleep(0.05)
        start_count, start = counter["n"], time.perf_counter()
        report = monitor.checkpoint()
        during, seconds = counter["n"] - start_count, time.perf_counter() - start
    finally:
        counter["stop"] = True
        thread.join()
    assert report.oracle_calls > 1_000_000 and seconds > 0.05
    # With the GIL held for the whole call the other thread could not count at all.
    assert during > 1000, (during, seconds)
    assert "borrow" in counter["refused"], counter["refused"]
    assert monitor.nodes == 20000
