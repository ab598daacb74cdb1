"""`Monitor(..., threaded=True)`: the monitor's work on a thread of its own. The same random
event streams (refused calls and requested checkpoints among them) into a threaded and an
inline monitor give equal reports at every checkpoint, equal snapshots and equal
exceptions, a refusal raised by a later call; a requested checkpoint does not wait; close
and del join the thread; a `visible` callable runs on that thread."""

import faulthandler
import gc
import os
import threading
import time

import numpy as np
import pytest

import roadmap_monitor as rm
from conftest import grow

SCENE = rm.Scene("boxes-2d")
THREAD_NAME = "roadmap-monitor"  # the worker's name, set as it starts


@pytest.fixture(autouse=True)
def no_hang():
    """A deadlock fails the run with every thread's stack instead of hanging CI."""
    faulthandler.dump_traceback_later(120, exit=True)
    yield
    faulthandler.cancel_dump_traceback_later()


def worker_threads():
    names = []
    for task in os.listdir("/proc/self/task"):
        try:
            with open("/proc/self/task/%s/comm" % task) as f:
                names.append(f.read().strip())
        except FileNotFoundError:
            pass  # a thread that ended meanwhile
    return names.count(THREAD_NAME)


def settled_worker_threads(expected, seconds=2.0):
    """The worker threads once the count is ``expected`` or ``seconds`` have passed: a
    joined thread's /proc entry may outlive the join by a moment (the kernel wakes the
    joiner before it removes the task)."""
    deadline = time.monotonic() + seconds
    count = worker_threads()
    while count != expected and time.monotonic() < deadline:
        time.sleep(0.01)
        count = worker_threads()
    return count


def random_stream(seed, length=900):
    """Calls as a planner's glue would make them, about one in eight refused (duplicate ids,
    unknown nodes, NaN, wrong dimension, out of bounds, self-loops, missing edges, bad
    batches), some refused while reading the arguments, with checkpoints and figures."""
    rng = np.random.default_rng(seed)
    qs = SCENE.sample_witnesses(length, seed=seed)
    calls, nodes, edges, next_id = [], [], [], 0

    def q_of(i):
        return qs[i % len(qs)].tolist()

    for step in range(length):
        r = rng.random()
        if r < 0.30 or len(nodes) < 3:
            if rng.random() < 0.1 and nodes:
                calls.append(("add_node", int(rng.choice(nodes)), q_of(next_id)))  # duplicate
            elif rng.random() < 0.05:
                calls.append(("add_node", next_id, [0.5, float("nan")]))
            elif rng.random() < 0.03:
                calls.append(("add_node", next_id, [0.5, 0.5, 0.5]))  # wrong dimension
            elif rng.random() < 0.03:
                calls.append(("add_node", next_id, [1.5, 0.5]))  # outside the bounds
            else:
                calls.append(("add_node", next_id, q_of(next_id)))
                nodes.append(next_id)
                next_id += 1
        elif r < 0.55:
            a, b = (int(x) for x in rng.choice(nodes, size=2))
            if rng.random() < 0.08:
                b = next_id + 1000  # unknown
            calls.append(("add_edge", a, b))  # a == b now and then: a self-loop
            if a != b and b in nodes:
                edges.append((a, b))
        elif r < 0.65:
            n = int(rng.integers(1, 6))
            ids = list(range(next_id, next_id + n))
            batch_qs = [q_of(i) for i in ids]
            pairs = [(int(rng.choice(nodes + ids[:k])), ids[k]) for k in range(n)]
            if rng.random() < 0.15:
                pairs.append((ids[0], next_id + 5000))  # unknown: the batch is refused
            elif rng.random() < 0.1:
                ids[-1] = int(rng.choice(nodes))  # a duplicate within the batch
            calls.append(("add_nodes", np.array(ids, dtype=np.uint64), np.array(batch_qs), np.array(pairs, dtype=np.uint64)))
            if len(pairs) == n and ids[-1] == next_id + n - 1:
                nodes.extend(ids)
                edges.extend(pairs)
                next_id += n
        elif r < 0.72:
            pairs = [tuple(int(x) for x in rng.choice(nodes, size=2)) for _ in range(int(rng.integers(1, 4)))]
            if rng.random() < 0.2:
                pairs.append((nodes[0], next_id + 7000))
            calls.append(("add_edges", pairs))
        elif r < 0.80 and edges:
            k = int(rng.integers(len(edges)))
            a, b = edges[k]
            if rng.random() < 0.8:
                edges.pop(k)
            calls.append(("remove_edge", b, a))  # the second time: no such edge
        elif r < 0.84 and nodes:
            k = int(rng.integers(len(nodes)))
            victim = nodes[k] if rng.random() < 0.85 else next_id + 9000
            calls.append(("remove_node", victim))
            if victim in nodes:
                nodes.remove(victim)
                edges = [e for e in edges if victim not in e]
        elif r < 0.86:
            calls.append(("add_node", "seven", [0.5, 0.5]))  # a TypeError while reading
        elif r < 0.87:
            calls.append(("add_edges", np.zeros((2, 3), dtype=np.uint64)))  # a bad shape
        elif r < 0.92:
            calls.append(("checkpoint",))
        elif r < 0.95:
            calls.append(("request_checkpoint",))
        elif r < 0.97:
            calls.append(("next_report",))
        else:
            calls.append(("figures",))
    calls.append(("checkpoint",))
    return calls


def drive(monitor, calls):
    """Makes the calls; returns the reports (those of requested checkpoints after the
    others), the exceptions as (refused call's number, class, message), the final snapshot
    and how many exceptions a later call raised. A numbered exception is about that
    earlier call; the call that raised it was made."""
    numbered = ("add_node", "add_nodes", "add_edge", "add_edges", "remove_edge", "remove_node",
                "request_checkpoint")
    reports, requested, refusals, order, number = [], [], [], [], 0
    for call in calls:
        name, args = call[0], call[1:]
        this = number if name in numbered else None
        number += name in numbered
        try:
            result = getattr(monitor, name)(*args)
            if name in ("checkpoint", "figures"):
                reports.append((name, result.to_dict()))
            elif name == "next_report" and result is not None:
                requested.append(result.to_dict())
        except Exception as e:
            about = getattr(e, "call", None)
            if about is None:
                assert this is not None or name in ("checkpoint", "figures"), e
                about = this
            else:
                assert this is None or about < this, (about, this)
                order.append(about)
                if name == "checkpoint":  # it took its checkpoint all the same
                    reports.append((name, monitor.last_report.to_dict()))
                elif name == "figures":  # the figures are lost: ask again (they are the same)
                    while True:
                        try:
                            reports.append((name, monitor.figures().to_dict()))
                            break
                        except Exception as again:
                            order.append(again.call)
                            refusals.append((again.call, type(again).__name__, str(again)))
            refusals.append((about, type(e).__name__, str(e)))
    while True:  # the requested reports not taken yet; a refusal raised instead waits its turn
        try:
            requested.extend(r.to_dict() for r in monitor.wait_reports())
            break
        except Exception as e:
            order.append(e.call)
            refusals.append((e.call, type(e).__name__, str(e)))
    assert monitor.next_report() is None and monitor.wait_reports() == []
    numbers = sorted([r["checkpoint"] for name, r in reports if name == "checkpoint"] + [r["checkpoint"] for r in requested])
    assert numbers == list(range(1, len(numbers) + 1)), "every checkpoint reported once"
    assert [r["checkpoint"] for r in requested] == sorted(r["checkpoint"] for r in requested)
    reports = reports + [("requested", r) for r in requested]
    while True:  # close() raises what is left, one per call
        try:
            monitor.close()
            break
        except Exception as e:
            order.append(e.call)
            refusals.append((e.call, type(e).__name__, str(e)))
    assert order == sorted(order), "refusals are raised oldest first"
    return reports, sorted(refusals), monitor.snapshot(), len(order)


@pytest.mark.parametrize("seed, queue", [(1, 1), (2, 64), (3, 2)])
def test_a_random_stream_gives_what_inline_gives(seed, queue):
    config = rm.MonitorConfig(2, witness_count=60, seed=seed)
    calls = random_stream(seed)
    inline = drive(rm.Monitor(config, SCENE), calls)
    threaded_monitor = rm.Monitor(config, SCENE, threaded=True, queue=queue)
    assert threaded_monitor.threaded
    threaded = drive(threaded_monitor, calls)
    assert threaded[3] > 50  # refusals of the monitor, raised by later calls
    assert not threaded_monitor.threaded  # closed: inline now
    reports, refusals, snapshot, raised_later = inline
    assert raised_later == 0
    assert len(reports) > 40 and [r for name, r in reports if name == "checkpoint"][-1]["nodes"] > 150
    assert sum(name == "requested" for name, _ in reports) > 15
    kinds = {kind for _, kind, _ in refusals}
    assert {"DuplicateIdError", "UnknownNodeError", "NoSuchEdgeError", "ValueError", "TypeError"} <= kinds, kinds
    assert any("not finite" in message for _, _, message in refusals)
    assert threaded[0] == reports  # every checkpoint and figures, figure for figure
    assert threaded[1] == refusals  # the same exceptions, class and message, for the same calls
    assert threaded[2] == snapshot


def inline_error(*calls):
    """The exception the inline monitor raises at the last of `calls`."""
    monitor = rm.Monitor(rm.MonitorConfig(2, [[0.2, 0.2]]), SCENE)
    for name, *args in calls[:-1]:
        getattr(monitor, name)(*args)
    name, *args = calls[-1]
    with pytest.raises(rm.MonitorError) as raised:
        getattr(monitor, name)(*args)
    assert not hasattr(raised.value, "call")
    return type(raised.value), str(raised.value)


def test_a_refusal_is_raised_by_a_later_call_which_was_made():
    monitor = rm.Monitor(rm.MonitorConfig(2, [[0.2, 0.2]]), SCENE, threaded=True)
    monitor.add_node(0, [0.1, 0.1])
    monitor.add_node(0, [0.3, 0.3])  # call 1: a duplicate, queued
    assert monitor.add_edge(0, 9) is True  # call 2: queued; whether new is not known
    with pytest.raises(rm.DuplicateIdError) as first:
        monitor.checkpoint()
    assert first.value.call == 1
    assert (type(first.value), str(first.value)) == inline_error(("add_node", 0, [0.1, 0.1]), ("add_node", 0, [0.3, 0.3]))
    assert monitor.last_report.checkpoint == 1 and monitor.last_report.nodes == 1  # taken all the same
    with pytest.raises(rm.UnknownNodeError) as second:
        monitor.add_node(1, [0.15, 0.15])  # call 3 raises call 2's refusal, and is made
    assert second.value.call == 2
    assert (type(second.value), str(second.value)) == inline_error(("add_node", 0, [0.1, 0.1]), ("add_edge", 0, 9))
    assert monitor.nodes == 2 and monitor.checkpoint().nodes == 2
    monitor.close()  # nothing left to raise


def test_leaving_a_with_block_joins_and_raises_what_is_left():
    with pytest.raises(rm.UnknownNodeError) as left:
        with rm.Monitor(rm.MonitorConfig(2, [[0.2, 0.2]]), SCENE, threaded=True) as monitor:
            monitor.add_node(0, [0.1, 0.1])
            monitor.add_edge(0, 9)
    assert left.value.call == 1 and not monitor.threaded
    assert (type(left.value), str(left.value)) == inline_error(("add_node", 0, [0.1, 0.1]), ("add_edge", 0, 9))
    with pytest.raises(KeyError, match="the block's own"):
        with rm.Monitor(rm.MonitorConfig(2, [[0.2, 0.2]]), SCENE, threaded=True) as monitor:
            monitor.add_edge(0, 9)
            raise KeyError("the block's own")
    assert not monitor.threaded


def test_an_error_in_the_arguments_raises_at_the_call():
    monitor = rm.Monitor(rm.MonitorConfig(2, [[0.2, 0.2]]), SCENE, threaded=True)
    with pytest.raises(TypeError, match="expected an int") as bad:
        monitor.add_node("zero", [0.1, 0.1])
    assert not hasattr(bad.value, "call")
    with pytest.raises(ValueError, match="ids has 2 entries but qs has 1 rows"):
        monitor.add_nodes([0, 1], [[0.1, 0.1]])
    assert monitor.nodes == 0 and monitor.figures().nodes == 0
    with pytest.raises(ValueError, match="queue: 0 batches"):
        rm.Monitor(rm.MonitorConfig(2, [[0.2, 0.2]]), SCENE, threaded=True, queue=0)


def test_close_and_del_join_the_thread():
    gc.collect()  # the monitors of earlier tests: their joined threads may linger a moment
    before = settled_worker_threads(0)
    monitor = rm.Monitor(rm.MonitorConfig(2, witness_count=20, seed=1), SCENE, threaded=True)
    assert monitor.nodes == 0 and worker_threads() == before + 1  # (the read waits for it to start)
    ids, qs, edges = grow(SCENE, 200, seed=5, radius=0.15)
    monitor.add_nodes(ids, qs, edges=edges)
    monitor.close()
    assert settled_worker_threads(before) == before and not monitor.threaded
    # Inline now, with everything the thread applied.
    assert monitor.nodes == 200 and monitor.edges == len(edges)
    monitor.add_node(500, [0.05, 0.05])
    assert monitor.checkpoint().nodes == 201
    monitor.close()  # again: nothing to do
    dropped = rm.Monitor(rm.MonitorConfig(2, witness_count=20, seed=1), SCENE, threaded=True, queue=1)
    for i in range(5000):
        dropped.add_node(i, qs[i % 200] if i < 200 else qs[i % 200] * 0.5)
    assert worker_threads() == before + 1  # (it took the first batches: the queue holds 1)
    del dropped
    gc.collect()
    assert settled_worker_threads(before) == before


def test_restore_threaded_goes_on_as_the_original():
    ids, qs, edges = grow(SCENE, 300, seed=8, radius=0.15)
    config = rm.MonitorConfig(2, witness_count=50, seed=9)
    original = rm.Monitor(config, SCENE)
    original.add_nodes(ids[:150], qs[:150], edges=edges[edges[:, 1] < 150])
    original.checkpoint()
    restored = rm.Monitor.restore(original.snapshot(), SCENE, threaded=True)
    assert restored.threaded and restored.last_report.to_dict() == original.last_report.to_dict()
    for monitor in (original, restored):
        monitor.add_nodes(ids[150:], qs[150:], edges=edges[edges[:, 1] >= 150])
    assert restored.checkpoint().to_dict() == original.checkpoint().to_dict()
    assert restored.snapshot() == original.snapshot()
    assert restored.converged() == original.converged() and restored.should_stop() == original.should_stop()
    assert np.array_equal(restored.configuration(7), original.configuration(7))
    assert restored.contains_node(299) and restored.configuration(10_000) is None
    assert "threaded" in repr(restored) and len(restored) == 300


def reachable_in_x(p, q):
    """A local planner in Python: a wall at x = 0.5 with a gap above y = 0.6."""
    if (p[0] - 0.5) * (q[0] - 0.5) >= 0:
        return True
    return bool(p[1] > 0.6 and q[1] > 0.6)


def crashing_while(state):
    """`reachable_in_x`, raising KeyError while ``state["fail"]`` is set."""
    def visible(p, q):
        if state["fail"]:
            raise KeyError("planner crashed")
        return reachable_in_x(p, q)
    return visible


def test_a_visible_callable_runs_on_the_thread_and_gives_the_same_reports():
    config = rm.MonitorConfig(2, witness_count=40, seed=3)
    ids, qs, edges = grow(SCENE, 240, seed=4, radius=0.12)
    asked_from = set()

    def visible(p, q):
        asked_from.add(threading.current_thread().name)
        return reachable_in_x(p, q)

    reports = {}
    for threaded in (False, True):
        monitor = rm.Monitor(config, visible=visible, lower=[0, 0], upper=[1, 1], threaded=threaded, queue=1)
        got = []
        for start in range(0, 240, 40):
            for i in range(start, start + 40):
                monitor.add_node(ids[i], qs[i])
            for a, b in edges[(edges[:, 1] >= start) & (edges[:, 1] < start + 40)]:
                monitor.add_edge(a, b)  # one call per edge: the queue of 1 batch fills
            monitor.add_edges(edges[:5])  # repeated: all or none, nothing new
            for a, b in edges[(edges[:, 1] >= start) & (edges[:, 1] < start + 40)][::7]:
                monitor.remove_edge(b, a)  # a split asks the witnesses again: on the thread
            monitor.remove_node(ids[start + 3])
            monitor.add_node(ids[start + 3], qs[start + 3])  # back, alone
            got.append(monitor.checkpoint().to_dict())
        reports[threaded] = got
    assert reports[True] == reports[False] and reports[True][-1]["oracle_calls"] > 500
    assert reports[True][-1]["edges"] > 6 * 128
    assert threading.main_thread().name in asked_from  # inline: on the planner's thread
    assert len(asked_from) > 1  # threaded: on the monitor's (a thread Python did not start)


def test_dropping_a_monitor_whose_thread_asks_a_callable_does_not_deadlock():
    asked = {"n": 0}

    def visible(p, q):
        asked["n"] += 1
        return reachable_in_x(p, q)

    ids, qs, edges = grow(SCENE, 300, seed=6, radius=0.12)
    monitor = rm.Monitor(rm.MonitorConfig(2, witness_count=40, seed=7), visible=visible, lower=[0, 0],
                         upper=[1, 1], threaded=True, queue=1)
    monitor.add_nodes(ids, qs, edges=edges)
    monitor.checkpoint()
    before = asked["n"]
    for a, b in edges:
        monitor.remove_edge(a, b)  # the splits ask the witnesses again, on the thread, with the GIL
    del monitor  # joins without the GIL, while queued removals still ask
    gc.collect()
    assert asked["n"] > before


def test_the_callables_exception_comes_first_then_the_refusal():
    state = {"fail": False}
    visible = crashing_while(state)

    monitor = rm.Monitor(rm.MonitorConfig(2, [[0.1, 0.1], [0.9, 0.9]]), visible=visible,
                         lower=[0, 0], upper=[1, 1], threaded=True)
    monitor.add_nodes([0, 1], [[0.1, 0.1], [0.8, 0.8]])
    monitor.add_edge(0, 77)  # call 1, refused on the thread
    before = monitor.snapshot()
    state["fail"] = True
    with pytest.raises(KeyError, match="planner crashed"):
        monitor.checkpoint()  # about the call itself: no `call`
    assert monitor.snapshot() == before and not monitor.poisoned  # rolled back on the thread
    state["fail"] = False
    with pytest.raises(rm.UnknownNodeError) as late:
        monitor.checkpoint()
    assert late.value.call == 1 and monitor.last_report.checkpoint == 1 and monitor.last_report.nodes == 2
    monitor.close()


def test_a_requested_checkpoint_does_not_wait_for_the_thread():
    """The thread is held inside the callable until the planner has gone on: the request
    returned, and its report arrives once the thread is let go."""
    go = threading.Event()
    go.set()  # drawing the witnesses asks too

    def visible(p, q):
        go.wait(60)
        return reachable_in_x(p, q)

    ids, qs, edges = grow(SCENE, 120, seed=11, radius=0.15)
    config = rm.MonitorConfig(2, witness_count=30, seed=12)
    inline = rm.Monitor(config, visible=lambda p, q: reachable_in_x(p, q), lower=[0, 0], upper=[1, 1])
    monitor = rm.Monitor(config, visible=visible, lower=[0, 0], upper=[1, 1], threaded=True)
    go.clear()
    for m in (inline, monitor):
        m.add_nodes(ids[:60], qs[:60], edges=edges[edges[:, 1] < 60])
        m.request_checkpoint()
        m.add_nodes(ids[60:], qs[60:], edges=edges[edges[:, 1] >= 60])
        m.request_checkpoint()
    assert monitor.next_report() is None  # the thread is still at the first questions
    go.set()
    expected = [inline.next_report().to_dict(), inline.next_report().to_dict()]
    assert inline.next_report() is None and [r["checkpoint"] for r in expected] == [1, 2]
    assert [r.to_dict() for r in monitor.wait_reports()] == expected
    assert monitor.last_report.to_dict() == expected[1] and expected[1]["oracle_calls"] > 100
    monitor.close()


@pytest.mark.parametrize("rollback", [True, False])
def test_a_callable_raising_in_a_requested_checkpoint_is_raised_by_a_later_call(rollback):
    state = {"fail": False}
    visible = crashing_while(state)

    monitor = rm.Monitor(rm.MonitorConfig(2, [[0.1, 0.1], [0.9, 0.9]]), visible=visible, lower=[0, 0],
                         upper=[1, 1], rollback=rollback, threaded=True)
    monitor.add_nodes([0, 1], [[0.1, 0.1], [0.8, 0.8]])  # call 0
    before = monitor.snapshot()
    state["fail"] = True
    monitor.request_checkpoint()  # call 1: queued, it raises on the thread
    with pytest.raises(KeyError, match="planner crashed") as late:
        monitor.wait_reports()
    assert late.value.call == 1 and monitor.poisoned == (not rollback)
    state["fail"] = False
    if rollback:
        assert monitor.snapshot() == before and monitor.wait_reports() == [] and monitor.last_report is None
        monitor.request_checkpoint()
        assert [r.checkpoint for r in monitor.wait_reports()] == [1]
    else:
        assert monitor.next_report() is None  # reports that arrived stay readable: none here
        with pytest.raises(rm.PoisonedError):
            monitor.request_checkpoint()
    monitor.close()


def test_after_a_queued_checkpoint_poisons_no_read_runs_on_its_state():
    """With rollback=False the monitor is half done after the callable raised: the calls
    that wait for the thread raise the callable's exception, then PoisonedError."""
    state = {"fail": False}
    visible = crashing_while(state)

    monitor = rm.Monitor(rm.MonitorConfig(2, [[0.1, 0.1], [0.9, 0.9]]), visible=visible, lower=[0, 0],
                         upper=[1, 1], rollback=False, threaded=True)
    monitor.add_nodes([0, 1], [[0.1, 0.1], [0.8, 0.8]])  # call 0
    monitor.request_checkpoint()  # call 1
    assert [r.checkpoint for r in monitor.wait_reports()] == [1]
    monitor.add_nodes([2, 3], [[0.2, 0.1], [0.7, 0.8]])  # call 2
    state["fail"] = True
    monitor.request_checkpoint()  # call 3: the callable raises on the thread
    monitor.add_node(4, [0.3, 0.1])  # call 4: skipped by the thread
    with pytest.raises(KeyError, match="planner crashed") as raised:
        monitor.figures()  # would read the half-done state
    assert raised.value.call == 3 and monitor.poisoned
    for read in (lambda: monitor.nodes, lambda: monitor.last_report, monitor.snapshot, monitor.figures):
        with pytest.raises(rm.PoisonedError):
            read()
    monitor.close()


def test_other_python_threads_run_while_the_planner_waits_for_the_thread():
    scene = rm.Scene("boxes-4d")
    monitor = rm.Monitor(rm.MonitorConfig(4, witness_count=200, seed=1), scene, threaded=True)
    qs = scene.sample_witnesses(5000, seed=2)
    monitor.add_nodes(np.arange(5000), qs)
    counter = {"n": 0, "stop": False}

    def spin():
        while not counter["stop"]:
            counter["n"] += 1

    thread = threading.Thread(target=spin)
    thread.start()
    try:
        time.sleep(0.05)
        start_count = counter["n"]
        report = monitor.checkpoint()
        during = counter["n"] - start_count
    finally:
        counter["stop"] = True
        thread.join()
    assert report.oracle_calls > 100_000
    assert during > 1000, during
