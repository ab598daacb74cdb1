"""snapshot() and restore(): the restored monitor goes on exactly as the original."""

import numpy as np
import pytest

import roadmap_monitor as rm
from conftest import grow


@pytest.mark.parametrize("visible", [False, True])
def test_round_trip_goes_on_as_the_original(visible):
    scene = rm.Scene("boxes-2d")
    ids, qs, edges = grow(scene, 300, seed=41, radius=0.15)
    planner = dict(visible=scene.visible, lower=[0, 0], upper=[1, 1]) if visible else dict(scene=scene)
    original = rm.Monitor(rm.MonitorConfig(2, witness_count=60, seed=42), **planner)
    original.add_nodes(ids[:150], qs[:150])
    original.add_edges(edges[edges[:, 1] < 150])
    original.checkpoint()
    original.remove_edge(*edges[0])
    original.add_node(1000, qs[200])
    data = original.snapshot()
    assert isinstance(data, bytes) and len(data) > 100
    copy = rm.Monitor.restore(data, **planner)
    assert copy.snapshot() == data
    assert np.array_equal(copy.witnesses, original.witnesses)
    assert (copy.nodes, copy.edges, copy.last_report) == (original.nodes, original.edges, original.last_report)
    for m in (original, copy):
        m.add_nodes(ids[150:], qs[150:])
        m.add_edges(edges[edges[:, 1] >= 150])
    a, b = original.checkpoint(), copy.checkpoint()
    assert a == b and a.to_dict() == b.to_dict() and a.checkpoint == 2
    assert copy.config.criterion == original.config.criterion


def test_restore_checks_the_local_planner():
    monitor = rm.Monitor(rm.MonitorConfig(2, [[0.5, 0.5]]), "boxes-2d")
    monitor.add_node(0, [0.9, 0.9])
    data = monitor.snapshot()
    with pytest.raises(ValueError, match="dimension"):
        rm.Monitor.restore(data, visible=lambda p, q: True, lower=[0, 0, 0], upper=[1, 1, 1])
    with pytest.raises(ValueError, match="witness"):
        rm.Monitor.restore(data, visible=lambda p, q: True, lower=[0.6, 0.6], upper=[1, 1])
    assert rm.Monitor.restore(data, visible=lambda p, q: True).checkpoint().coverage == 1.0
