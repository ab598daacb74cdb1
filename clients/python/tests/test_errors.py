"""Every bad input raises the right exception with the library's message, and changes
nothing: the monitor's snapshot (its whole state) is the same bytes after the refusal."""

import math

import numpy as np
import pytest

import roadmap_monitor as rm


@pytest.fixture
def monitor():
    m = rm.Monitor(rm.MonitorConfig(2, [[0.1, 0.1], [0.9, 0.9], [0.5, 0.1]]), "boxes-2d")
    m.add_nodes([0, 1, 2], [[0.1, 0.1], [0.2, 0.1], [0.9, 0.9]])
    m.add_edges([(0, 1)])
    m.checkpoint()
    m.add_node(3, [0.95, 0.95])  # pending: asked about at the next read
    return m


def refused(monitor, exception, match, call):
    before = monitor.snapshot()
    with pytest.raises(exception, match=match):
        call()
    assert monitor.snapshot() == before, "a refused call changed the monitor"
    assert not monitor.poisoned


NAN, INF = float("nan"), float("inf")


@pytest.mark.parametrize("q, match", [
    ([NAN, 0.5], "node 9: configuration value 0 is not finite"),
    ([0.5, INF], "node 9: configuration value 1 is not finite"),
    ([0.5, -INF], "value 1 is not finite"),
    (np.array([0.5, NAN]), "value 1 is not finite"),
    ([0.5, 0.5, 0.5], "node 9: configuration has 3 values, expected 2"),
    ([0.5], "has 1 values, expected 2"),
    ([1.5, 0.5], "lies outside the bounds"),
])
def test_bad_configurations_are_value_errors(monitor, q, match):
    refused(monitor, ValueError, match, lambda: monitor.add_node(9, q))


@pytest.mark.parametrize("q, exception, match", [
    (np.array([1, 0]), TypeError, "dtype int64, expected float64"),
    (np.array([0.5, 0.5], dtype=np.float32), TypeError, "dtype float32, expected float64"),
    (np.array([[0.5, 0.5]]), ValueError, r"shape \[1, 2\], expected a 1-D array"),
    (np.float64(0.5), TypeError, "expected a numpy array or a sequence"),
    ("ab", TypeError, "expected a sequence, got str"),
    ([0.5, "x"], TypeError, r"q\[1\]: expected a float, got str"),
    (None, TypeError, "got NoneType"),
])
def test_bad_types_and_shapes(monitor, q, exception, match):
    refused(monitor, exception, match, lambda: monitor.add_node(9, q))


@pytest.mark.parametrize("node_id, exception, match", [
    (-1, ValueError, "id: -1 is not a node id"),
    (2 ** 64, ValueError, "is not a node id"),
    (1.0, TypeError, "id: expected an int, got float"),
    ("7", TypeError, "expected an int, got str"),
])
def test_bad_ids(monitor, node_id, exception, match):
    refused(monitor, exception, match, lambda: monitor.add_node(node_id, [0.5, 0.5]))


def test_duplicate_and_unknown_ids_are_state_errors(monitor):
    refused(monitor, rm.DuplicateIdError, "node 1 already exists", lambda: monitor.add_node(1, [0.5, 0.5]))
    refused(monitor, rm.UnknownNodeError, "edge endpoint 42 is not a node", lambda: monitor.add_edge(0, 42))
    refused(monitor, rm.UnknownNodeError, "edge endpoint 42 is not a node", lambda: monitor.remove_edge(42, 0))
    refused(monitor, rm.NoSuchEdgeError, "there is no edge 0-2", lambda: monitor.remove_edge(0, 2))
    refused(monitor, rm.UnknownNodeError, "node 42 does not exist", lambda: monitor.remove_node(42))
    refused(monitor, ValueError, "edge from node 1 to itself", lambda: monitor.add_edge(1, 1))
    assert issubclass(rm.DuplicateIdError, rm.MonitorError) and issubclass(rm.PoisonedError, rm.MonitorError)
    monitor.remove_node(2)
    refused(monitor, rm.DuplicateIdError, "node 2", lambda: monitor.add_node(2, [0.5, 0.5]))


def test_batches_are_all_or_none(monitor):
    good = [[0.3, 0.05], [0.4, 0.05]]
    refused(monitor, rm.DuplicateIdError, "node 1 of the batch: node 1 already exists",
            lambda: monitor.add_nodes([10, 1], good))
    refused(monitor, rm.DuplicateIdError, "node 1 of the batch: node 10 already exists",
            lambda: monitor.add_nodes([10, 10], good))
    refused(monitor, ValueError, "node 1 of the batch: node 11: configuration value 0 is not finite",
            lambda: monitor.add_nodes([10, 11], [[0.3, 0.05], [NAN, 0.05]]))
    refused(monitor, ValueError, "has 3 values, expected 2",
            lambda: monitor.add_nodes([10, 11], np.zeros((2, 3))))
    refused(monitor, ValueError, "ids has 3 entries but qs has 2 rows",
            lambda: monitor.add_nodes([10, 11, 12], good))
    refused(monitor, ValueError, r"qs\[1\]: 3 values, but qs\[0\] has 2",
            lambda: monitor.add_nodes([10, 11], [[0.3, 0.05], [0.4, 0.05, 0.1]]))
    refused(monitor, TypeError, "qs: dtype int64, expected float64",
            lambda: monitor.add_nodes([10, 11], np.ones((2, 2), dtype=np.int64)))
    refused(monitor, ValueError, r"qs: shape \[2, 2, 1\], expected \(n, dimension\)",
            lambda: monitor.add_nodes([10, 11], np.ones((2, 2, 1))))
    refused(monitor, TypeError, "ids: dtype float64, expected an integer dtype",
            lambda: monitor.add_nodes(np.array([10.0, 11.0]), good))
    refused(monitor, ValueError, "ids: -3 is not a node id",
            lambda: monitor.add_nodes(np.array([10, -3]), good))
    refused(monitor, ValueError, r"ids: shape \[1, 2\], expected a 1-D array",
            lambda: monitor.add_nodes(np.array([[10, 11]]), good))
    refused(monitor, rm.UnknownNodeError, r"pairs\[1\]: edge endpoint 99 is not a node",
            lambda: monitor.add_edges([(0, 2), (2, 99)]))
    refused(monitor, ValueError, r"pairs\[0\]: edge from node 2 to itself",
            lambda: monitor.add_edges(np.array([[2, 2], [0, 2]])))
    refused(monitor, ValueError, r"pairs: shape \[2, 3\], expected \(n, 2\)",
            lambda: monitor.add_edges(np.zeros((2, 3), dtype=np.uint64)))
    refused(monitor, ValueError, r"pairs\[0\]: 3 ids, expected 2",
            lambda: monitor.add_edges([(0, 1, 2)]))
    # Nothing to add is not an error, and the good batch goes in whole.
    monitor.add_nodes(np.zeros(0, dtype=np.uint64), np.zeros((0, 2)))
    assert monitor.add_edges(np.zeros((0, 2), dtype=np.uint64)) == 0
    monitor.add_nodes(np.array([10, 11], dtype=np.int32), np.asfortranarray(good))
    assert monitor.add_edges(np.array([[10, 11], [0, 10], [0, 1]], dtype=np.int64)) == 2
    assert list(monitor.configuration(11)) == good[1]


def test_bad_configs_name_the_setting():
    with pytest.raises(ValueError, match="the dimension must be at least 1"):
        rm.MonitorConfig(0)
    with pytest.raises(ValueError, match="usable"):
        rm.MonitorConfig(2, usable_fraction=1.5)
    with pytest.raises(ValueError, match="usable_basis: unknown usable basis"):
        rm.MonitorConfig(2, usable_basis="most")
    with pytest.raises(ValueError, match="criterion"):
        rm.MonitorConfig(2, criterion="fastest")
    with pytest.raises(ValueError, match="criterion"):
        rm.MonitorConfig(2, criterion="confident:delta=2")
    with pytest.raises(ValueError, match="confidence"):
        rm.MonitorConfig(2, confidence=1.0)
    with pytest.raises(ValueError, match="witness 1: has 3 values, expected 2|witnesses"):
        rm.MonitorConfig(2, [[0.1, 0.1], [0.1, 0.1, 0.1]])
    with pytest.raises(ValueError, match="witness 0: value 1 is not finite"):
        rm.MonitorConfig(2, [[0.1, NAN]])
    with pytest.raises(ValueError, match="not both"):
        rm.MonitorConfig(2, [[0.1, 0.1]], witness_count=3)
    with pytest.raises(TypeError, match="dtype int64"):
        rm.MonitorConfig(2, np.ones((2, 2), dtype=np.int64))


def test_bad_scenes_and_local_planners():
    config = rm.MonitorConfig(2)
    with pytest.raises(ValueError, match="no-such-scene: no such file, and not a built-in scene"):
        rm.Monitor(config, "no-such-scene")
    with pytest.raises(ValueError, match="inline: .*upper"):
        rm.Scene.from_json('{"type": "boxes", "lower": [0], "upper": []}')
    with pytest.raises(ValueError, match="the visibility is 2-D, the config is 3-D"):
        rm.Monitor(rm.MonitorConfig(3), "boxes-2d")
    with pytest.raises(ValueError, match="give scene or visible, not both"):
        rm.Monitor(config, "boxes-2d", visible=lambda p, q: True)
    with pytest.raises(ValueError, match="give scene"):
        rm.Monitor(config)
    with pytest.raises(TypeError, match="visible: expected a callable"):
        rm.Monitor(config, visible=3)
    with pytest.raises(ValueError, match="both lower and upper"):
        rm.Monitor(config, visible=lambda p, q: True, lower=[0, 0])
    with pytest.raises(ValueError, match=r"bounds\[1\]"):
        rm.Monitor(config, visible=lambda p, q: True, lower=[0, 1], upper=[1, 0])
    with pytest.raises(ValueError, match="witness 0: lies outside the bounds"):
        rm.Monitor(rm.MonitorConfig(2, [[2.0, 0.5]]), "boxes-2d")
    with pytest.raises(ValueError, match="witness_count: sampling witnesses for a callable needs lower and upper"):
        rm.Monitor(rm.MonitorConfig(2, witness_count=5), visible=lambda p, q: True)


@pytest.mark.parametrize("threaded", [False, True])
def test_a_callable_that_raises_reaches_the_caller_and_rolls_back(threaded):
    calls = {"n": 0, "fail_at": None}

    def visible(p, q):
        calls["n"] += 1
        if calls["fail_at"] is not None and calls["n"] >= calls["fail_at"]:
            raise KeyError("planner crashed")
        return bool(abs(p[0] - q[0]) < 0.5)

    monitor = rm.Monitor(rm.MonitorConfig(2, [[0.1, 0.1], [0.9, 0.9], [0.3, 0.3]]), visible=visible,
                         lower=[0, 0], upper=[1, 1], threaded=threaded)  # threaded: asked on its thread
    monitor.add_nodes([0, 1], [[0.1, 0.1], [0.2, 0.2]])
    first = monitor.checkpoint()
    monitor.add_nodes([2, 3], [[0.8, 0.8], [0.9, 0.95]])
    monitor.add_edge(2, 3)
    before = monitor.snapshot()
    calls["n"], calls["fail_at"] = 0, 2
    with pytest.raises(KeyError, match="planner crashed"):
        monitor.checkpoint()
    assert monitor.snapshot() == before and not monitor.poisoned
    with pytest.raises(KeyError):
        monitor.figures()
    assert monitor.snapshot() == before
    # The same call succeeds once the planner does, as if the failure had not happened.
    calls["fail_at"] = None
    second = monitor.checkpoint()
    assert second.checkpoint == first.checkpoint + 1 and second.nodes == 4


@pytest.mark.parametrize("threaded", [False, True])
def test_a_callable_that_raises_without_rollback_poisons(threaded):
    monitor = rm.Monitor(rm.MonitorConfig(1, [[0.5]]), visible=lambda p, q: 1 / 0, rollback=False,
                         threaded=threaded)
    monitor.add_node(0, [0.25])
    with pytest.raises(ZeroDivisionError):
        monitor.checkpoint()
    assert monitor.poisoned
    with pytest.raises(rm.PoisonedError, match="unusable after an earlier failure"):
        monitor.add_node(1, [0.5])
    with pytest.raises(rm.PoisonedError):
        monitor.checkpoint()


def test_a_callable_must_answer_a_bool():
    monitor = rm.Monitor(rm.MonitorConfig(1, [[0.5]]), visible=lambda p, q: "yes")
    monitor.add_node(0, [0.25])
    with pytest.raises(TypeError, match="visible\\(p, q\\) returned 'yes', not a bool"):
        monitor.checkpoint()
    ok = rm.Monitor(rm.MonitorConfig(1, [[0.5]]), visible=lambda p, q: np.all(p < 2))
    ok.add_node(0, [0.25])
    assert ok.checkpoint().coverage == 1.0


def test_a_callable_that_raises_while_drawing_witnesses():
    def visible(p, q):
        raise RuntimeError("no validity checker yet")

    with pytest.raises(RuntimeError, match="no validity checker yet"):
        rm.Monitor(rm.MonitorConfig(2, witness_count=3), visible=visible, lower=[0, 0], upper=[1, 1])


def test_bad_snapshots_are_value_errors(monitor):
    data = monitor.snapshot()
    with pytest.raises(ValueError, match="snapshot"):
        rm.Monitor.restore(b"not a snapshot", "boxes-2d")
    with pytest.raises(ValueError, match="snapshot"):
        rm.Monitor.restore(data[: len(data) // 2], "boxes-2d")
    flipped = bytearray(data)
    flipped[len(flipped) // 2] ^= 0xFF
    with pytest.raises(ValueError, match="snapshot"):
        rm.Monitor.restore(bytes(flipped), "boxes-2d")
    with pytest.raises(ValueError, match="snapshot"):
        rm.Monitor.restore(data, "boxes-4d")
    assert math.isfinite(rm.Monitor.restore(data, "boxes-2d").checkpoint().coverage)


def test_nodes_with_their_edges_are_all_or_none(monitor):
    good = [[0.3, 0.05], [0.4, 0.05]]
    refused(monitor, rm.UnknownNodeError, r"edges\[1\]: edge endpoint 99 is not a node",
            lambda: monitor.add_nodes([10, 11], good, edges=[(10, 11), (11, 99)]))
    refused(monitor, ValueError, r"edges\[0\]: edge from node 10 to itself",
            lambda: monitor.add_nodes([10, 11], good, edges=np.array([[10, 10]])))
    refused(monitor, rm.DuplicateIdError, "node 0 of the batch: node 1 already exists",
            lambda: monitor.add_nodes([1, 11], good, edges=[(1, 11)]))
    refused(monitor, ValueError, r"edges: shape \[1, 3\], expected \(n, 2\)",
            lambda: monitor.add_nodes([10, 11], good, edges=np.zeros((1, 3), dtype=np.int64)))
    assert monitor.add_nodes([10, 11], good, edges=[(11, 10), (0, 11), (0, 1), (10, 11)]) == 2
    assert (monitor.nodes, monitor.edges) == (6, 3)


def test_edges_alone_through_add_nodes(monitor):
    refused(monitor, rm.UnknownNodeError, r"edges\[0\]: edge endpoint 7 is not a node",
            lambda: monitor.add_nodes([], [], edges=[(0, 7)]))
    assert monitor.add_nodes([], np.zeros((0, 2)), edges=[(0, 2), (1, 2)]) == 2
    assert monitor.add_nodes([20, 30], [[0.3, 0.05], [0.4, 0.05]], edges=[(30, 20), (20, 0)]) == 2
    assert not monitor.poisoned and monitor.edges == 5
