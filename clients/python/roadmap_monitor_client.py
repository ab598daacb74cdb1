"""Python client of the roadmap-monitor sidecar over iceoryx2 shared memory.

The ctypes records below are byte-for-byte the Rust types of ``roadmap_monitor::client``
(and ``clients/c/roadmap_monitor.h``), with the same iceoryx2 type names; the services and
their quality of service are those of ``docs/ipc.md``.

Usage::

    with SidecarClient("demo", dimension=2) as client:   # or try/finally client.close()
        client.add_node(0, [0.1, 0.1])
        n = client.checkpoint()
        report = client.wait_for_report(n, timeout=5.0)

Always end the client (``finish()``, ``close()`` or the ``with`` block): ports held at
module level are not released at interpreter exit. ``finish()`` and ``close()`` return the
last report, the sidecar's final one when events followed the last checkpoint.

Values the client can judge itself are refused at the call with ``ValueError``: a node or
witness of another length than the session's dimension, a NaN, an infinity.

Blocking: ``add_node``/``add_edge`` only append to a local batch; a full batch, ``flush``
and ``checkpoint`` send, retrying (with short sleeps) while the sidecar's buffer is full.
Nothing is dropped. If the sidecar dies, calls raise ``Disconnected``.
"""

import ctypes
import json
import math
import os
import struct
import time

import iceoryx2 as iox2

MAX_DIMENSION = 32
PROTOCOL_VERSION = 5
BATCH_ADD = 1
BATCH_REMOVE = 2
CONTROL_CHECKPOINT = 1
CONTROL_GOODBYE = 2
REPORT_ACCEPTED = 1
REPORT_REFUSED = 2
REPORT_CHECKPOINT = 3
REPORT_FINAL = 4
HELLO_BUFFER = 4
NODE_BUFFER = 16
EDGE_BUFFER = 32
CONTROL_BUFFER = 64
REPORT_BUFFER = 16
ANSWER_BUFFER = 16
MAX_PORTS = 4
MAX_REPORT_SUBSCRIBERS = 16
STOPPED_BY_LEN = 128
MESSAGE_LEN = 256


def _named(name):
    def wrap(cls):
        cls.type_name = staticmethod(lambda: name)
        return cls

    return wrap


@_named("roadmap_monitor::NodeWord")
class NodeWord(ctypes.Structure):
    """One 8-byte word of a node batch: an id, or a value's IEEE-754 bits. An add batch of
    ``count`` nodes is ``count * (1 + d)`` words (each id, then its d values), a removal
    batch ``count`` words (ids only); d is the hello's dimension."""

    _fields_ = [("bits", ctypes.c_uint64)]


def node_batch_words(kind, count, dimension):
    """The slice length, in NodeWords, of a node batch (None for an unknown kind)."""
    if kind == BATCH_ADD:
        return count * (1 + dimension)
    if kind == BATCH_REMOVE:
        return count
    return None


@_named("roadmap_monitor::EdgeRecord")
class EdgeRecord(ctypes.Structure):
    _fields_ = [("a", ctypes.c_uint64), ("b", ctypes.c_uint64)]


@_named("roadmap_monitor::BatchHeader")
class BatchHeader(ctypes.Structure):
    _fields_ = [
        ("session", ctypes.c_uint64),
        ("sequence", ctypes.c_uint64),
        ("kind", ctypes.c_uint32),
        ("count", ctypes.c_uint32),
    ]


@_named("roadmap_monitor::ControlRecord")
class ControlRecord(ctypes.Structure):
    _fields_ = [
        ("session", ctypes.c_uint64),
        ("sequence", ctypes.c_uint64),
        ("number", ctypes.c_uint64),
        ("kind", ctypes.c_uint32),
        ("reserved", ctypes.c_uint32),
    ]


@_named("roadmap_monitor::WitnessRecord")
class WitnessRecord(ctypes.Structure):
    _fields_ = [
        ("dimension", ctypes.c_uint32),
        ("reserved", ctypes.c_uint32),
        ("values", ctypes.c_double * MAX_DIMENSION),
    ]


@_named("roadmap_monitor::Hello")
class Hello(ctypes.Structure):
    _fields_ = [
        ("session", ctypes.c_uint64),
        ("scene_fingerprint", ctypes.c_uint64),
        ("planner_node_high", ctypes.c_uint64),
        ("planner_node_low", ctypes.c_uint64),
        ("protocol_version", ctypes.c_uint32),
        ("dimension", ctypes.c_uint32),
        ("witness_count", ctypes.c_uint32),
        ("flags", ctypes.c_uint32),
    ]


class Figures(ctypes.Structure):
    """The figures of one roadmap: the Rust ``roadmap_monitor::Figures``."""

    _fields_ = [
        ("nodes", ctypes.c_uint64),
        ("edges", ctypes.c_uint64),
        ("components", ctypes.c_uint64),
        ("usable_components", ctypes.c_uint64),
        ("largest_component", ctypes.c_uint64),
        ("witnesses", ctypes.c_uint64),
        ("witness_connectable", ctypes.c_uint64),
        ("coverage", ctypes.c_double),
        ("witness_queries", ctypes.c_uint64),
        ("connectivity", ctypes.c_double),
        ("efficiency", ctypes.c_double),
        ("coverage_low", ctypes.c_double),
        ("coverage_high", ctypes.c_double),
        ("connectivity_low", ctypes.c_double),
        ("connectivity_high", ctypes.c_double),
    ]


class CheckpointNumbers(ctypes.Structure):
    """Every number of a checkpoint's report: the Rust ``roadmap_monitor::CheckpointNumbers``."""

    _fields_ = [
        ("checkpoint", ctypes.c_uint64),
        ("figures", Figures),
        ("revealing", ctypes.c_uint64),
        ("trapped", ctypes.c_uint64),
        ("new_nodes", ctypes.c_uint64),
        ("oracle_calls", ctypes.c_uint64),
        ("ruled_out_chance", ctypes.c_double),
        ("quiet_nodes", ctypes.c_uint64),
        ("witness_unreached", ctypes.c_uint64),
    ]


def _leaves(record, out):
    """The fields of a (nested) ctypes record into ``out``, each under its own name."""
    for name, kind in record._fields_:
        value = getattr(record, name)
        if isinstance(kind, type) and issubclass(kind, ctypes.Structure):
            _leaves(value, out)
        else:
            out[name] = value
    return out


@_named("roadmap_monitor::ReportRecord")
class ReportRecord(ctypes.Structure):
    _fields_ = (
        [("session", ctypes.c_uint64), ("numbers", CheckpointNumbers)]
        + [
            (n, ctypes.c_uint64)
            for n in [
                "accepted_events", "rejected_nodes", "rejected_edges", "rejected_removals",
                "rejected_messages", "sidecar_node_high", "sidecar_node_low",
            ]
        ]
        + [
            ("kind", ctypes.c_uint32),
            ("status", ctypes.c_uint32),
            ("converged", ctypes.c_uint32),
            ("dimension", ctypes.c_uint32),
            ("stopped_by", ctypes.c_uint8 * STOPPED_BY_LEN),
            ("message", ctypes.c_uint8 * MESSAGE_LEN),
        ]
    )

    def to_dict(self):
        """The report as a flat dict with the docs/metrics.md §6 names (text fields decoded)."""
        out = _leaves(self, {})
        for name in ("stopped_by", "message"):
            out[name] = bytes(out[name]).split(b"\0", 1)[0].decode("utf-8", "replace") or None
        out["converged"] = bool(self.converged)
        return out


class Disconnected(Exception):
    """The sidecar is gone."""


class Refused(Exception):
    """The sidecar refused the session (wrong dimension or scene, bad witnesses, busy)."""


def scene_fingerprint(scene_json_text):
    """FNV-1a of the scene's canonical JSON (sorted keys, no spaces): the Rust
    ``LoadedScene::fingerprint``."""
    canonical = json.dumps(json.loads(scene_json_text), separators=(",", ":"), sort_keys=True)
    h = 0xCBF29CE484222325
    for b in canonical.encode("utf-8"):
        h ^= b
        h = (h * 0x100000001B3) & 0xFFFFFFFFFFFFFFFF
    return h


def _raw(value):
    """A property or a method: the nanobind bindings have both forms across versions."""
    return value() if callable(value) else value


def _service(name, part):
    return iox2.ServiceName.new("roadmap-monitor/%s/%s" % (name, part))


def _check_values(what, values, dimension):
    """Raises ValueError unless `values` are `dimension` finite numbers."""
    if len(values) > MAX_DIMENSION:
        raise ValueError("%s: %d values, at most %d can be sent" % (what, len(values), MAX_DIMENSION))
    if len(values) != dimension:
        raise ValueError("%s: %d values, the session is %d-D" % (what, len(values), dimension))
    for i, v in enumerate(values):
        try:
            finite = math.isfinite(float(v))
        except (TypeError, ValueError):
            finite = False
        if not finite:
            raise ValueError("%s: value %d is %r, not a finite number" % (what, i, v))


class SidecarClient:
    """A planner's session with a ``roadmap-monitor sidecar --service NAME``."""

    def __init__(self, service, dimension, scene_fingerprint=0, witnesses=(),
                 node_batch=256, edge_batch=1024, connect_timeout=10.0,
                 liveness_interval=0.1, report_spin=200e-6):
        self.dimension = dimension
        # Seconds wait_for_report polls before it blocks, as the Rust client's
        # ConnectOptions::report_spin: a report within it costs no wake-up.
        self.report_spin = report_spin
        self.node_batch = node_batch
        self.edge_batch = edge_batch
        self.liveness_interval = liveness_interval
        self._sequence = 0
        self._checkpoints = 0
        # Pending batches, packed as they go on the wire (native byte order, like ctypes).
        self._node_format = struct.Struct("=Q%dd" % dimension)
        self._nodes = bytearray()
        self._node_count = 0
        self._edges = []
        self._latest = None
        self._final = None
        # Events since the last checkpoint: the sidecar answers the goodbye with a final
        # report only then.
        self._unreported = False
        self._closed = False
        self._disconnected = False
        self._lost = False
        self._last_check = time.monotonic()
        iox2.set_log_level_from_env_or(iox2.LogLevel.Error)
        self.node = (
            iox2.NodeBuilder.new()
            .name(iox2.NodeName.new("roadmap-monitor-planner"))
            .signal_handling_mode(iox2.SignalHandlingMode.Disabled)
            .create(iox2.ServiceType.Ipc)
        )
        self._ports = []
        witnesses = [list(w) for w in witnesses]
        for i, w in enumerate(witnesses):
            _check_values("witness %d" % i, w, dimension)
        try:
            self._open(service, len(witnesses))
            self._hello(service, dimension, scene_fingerprint, witnesses, connect_timeout)
        except BaseException:
            self._release()
            raise

    def _port(self, port):
        self._ports.append(port)
        return port

    def _open(self, service, witness_count):
        def pubsub(part, payload, header, buffer, overflow=False, history=0, subscribers=MAX_PORTS):
            b = self.node.service_builder(_service(service, part)).publish_subscribe(payload)
            if header is not None:
                b = b.user_header(header)
            return (
                b.enable_safe_overflow(overflow)
                .subscriber_max_buffer_size(buffer)
                .history_size(history)
                .max_publishers(MAX_PORTS)
                .max_subscribers(subscribers)
                .open_or_create()
            )

        discard = iox2.BackpressureStrategy.DiscardData
        hello = pubsub("hello", iox2.Slice[WitnessRecord], Hello, HELLO_BUFFER)
        nodes = pubsub("nodes", iox2.Slice[NodeWord], BatchHeader, NODE_BUFFER)
        edges = pubsub("edges", iox2.Slice[EdgeRecord], BatchHeader, EDGE_BUFFER)
        control = pubsub("control", ControlRecord, None, CONTROL_BUFFER)
        report = pubsub("report", ReportRecord, None, REPORT_BUFFER, True, 1, MAX_REPORT_SUBSCRIBERS)
        answer = pubsub("answer", ReportRecord, None, ANSWER_BUFFER, True, 0, MAX_REPORT_SUBSCRIBERS)
        wake = self.node.service_builder(_service(service, "wake")).event().open_or_create()
        verdict = self.node.service_builder(_service(service, "verdict")).event().open_or_create()
        self.hello_pub = self._port(
            hello.publisher_builder().initial_max_slice_len(max(1, witness_count))
            .backpressure_strategy(discard).create())
        self.nodes_pub = self._port(
            nodes.publisher_builder()
            .initial_max_slice_len(max(1, node_batch_words(BATCH_ADD, self.node_batch, self.dimension)))
            .backpressure_strategy(discard).create())
        self.edges_pub = self._port(
            edges.publisher_builder().initial_max_slice_len(self.edge_batch)
            .backpressure_strategy(discard).create())
        self.control_pub = self._port(
            control.publisher_builder().backpressure_strategy(discard).create())
        self.report_sub = self._port(report.subscriber_builder().buffer_size(REPORT_BUFFER).create())
        # Held only until the hello is answered: other planners' answers must not take
        # this session's slots.
        self.answer_sub = self._port(answer.subscriber_builder().buffer_size(ANSWER_BUFFER).create())
        self.wake = self._port(wake.notifier_builder().create())
        self.verdict = self._port(verdict.listener_builder().create())
        self._services = [hello, nodes, edges, control, report, answer, wake, verdict]

    def _hello(self, service, dimension, fingerprint, witnesses, timeout):
        self.session = (time.time_ns() ^ (os.getpid() << 40)) & 0xFFFFFFFFFFFFFFFF or 1
        node_id = _raw(_raw(self.node.id).value)
        header = Hello(self.session, fingerprint, node_id >> 64, node_id & 0xFFFFFFFFFFFFFFFF,
                       PROTOCOL_VERSION, dimension, len(witnesses), 0)
        records = []
        for w in witnesses:
            r = WitnessRecord()
            r.dimension = len(w)
            for i, v in enumerate(w):
                r.values[i] = v
            records.append(r)
        deadline = time.monotonic() + timeout
        while True:
            if self._send_slice(self.hello_pub, header, WitnessRecord, records) > 0:
                break
            if time.monotonic() > deadline:
                raise TimeoutError("no sidecar on roadmap-monitor/%s/ took the hello" % service)
            time.sleep(0.005)
        while True:
            for r in self._receive(self.answer_sub):
                if r.kind == REPORT_ACCEPTED:
                    self.sidecar_node = (r.sidecar_node_high << 64) | r.sidecar_node_low
                    self.accepted = r.to_dict()
                    self._ports.remove(self.answer_sub)
                    self.answer_sub.delete()
                    self.answer_sub = None
                    return
                if r.kind == REPORT_REFUSED:
                    raise Refused(r.to_dict()["message"])
            if time.monotonic() > deadline:
                raise TimeoutError("the sidecar did not answer the hello")
            self.verdict.timed_wait(iox2.Duration.from_millis(20))

    def _send_slice(self, publisher, header, record_type, records):
        array = (record_type * len(records))(*records)
        return self._send_bytes(publisher, header, len(records), bytes(array))

    def _send_bytes(self, publisher, header, elements, payload):
        """Sends `elements` slice elements whose bytes are `payload`."""
        sample = publisher.loan_slice_uninit(elements)
        ctypes.memmove(sample.user_header_ptr, ctypes.byref(header), ctypes.sizeof(header))
        if payload:
            ctypes.memmove(sample.payload_ptr, payload, len(payload))
        sent = sample.assume_init().send()
        self.wake.notify()
        return sent

    def _receive_reports(self):
        return self._receive(self.report_sub)

    def _receive(self, subscriber):
        out = []
        while True:
            sample = subscriber.receive()
            if sample is None:
                return out
            record = ReportRecord.from_buffer_copy(sample.payload().contents)
            sample.delete()
            if record.session == self.session:
                out.append(record)

    def _check_alive(self, force=False):
        if self._disconnected:
            raise Disconnected("the sidecar is gone")
        now = time.monotonic()
        if not force and now - self._last_check < self.liveness_interval:
            return
        self._last_check = now
        alive = False
        for state in iox2.Node.list(iox2.ServiceType.Ipc, iox2.config.global_config()):
            view = getattr(state, "_0", None)
            if view is None:
                continue
            if _raw(_raw(view.id).value) == self.sidecar_node:
                if isinstance(state, iox2.NodeState.Dead):
                    view.try_remove_stale_resources()
                else:
                    alive = True
                break
        if not alive:
            self._disconnected = True
            raise Disconnected("the sidecar is gone")

    def _deliver(self, send):
        delay = 0.00002
        while True:
            if send() > 0:
                return
            self._check_alive()
            time.sleep(delay)
            delay = min(delay * 2, 0.001)

    def _header(self, kind, count):
        return BatchHeader(self.session, self._sequence, kind, count)

    def _send_nodes(self, kind=BATCH_ADD):
        if not self._node_count:
            return
        header = self._header(kind, self._node_count)
        payload = bytes(self._nodes)
        words = len(payload) // ctypes.sizeof(NodeWord)
        self._deliver(lambda: self._send_bytes(self.nodes_pub, header, words, payload))
        self._nodes = bytearray()
        self._node_count = 0
        self._sequence += 1

    def _send_edges(self, kind=BATCH_ADD):
        if not self._edges:
            return
        self._send_nodes()
        header = self._header(kind, len(self._edges))
        self._deliver(lambda: self._send_slice(self.edges_pub, header, EdgeRecord, self._edges))
        self._edges = []
        self._sequence += 1

    def _send_control(self, kind, number):
        record = ControlRecord(self.session, self._sequence, number, kind, 0)

        def send():
            sent = self.control_pub.send_copy(record)
            self.wake.notify()
            return sent

        self._deliver(send)
        self._sequence += 1

    def add_node(self, node_id, q):
        """Adds a node (sent when the batch is full)."""
        if self._disconnected:
            raise Disconnected("the sidecar is gone")
        # Node batches are packed by the session's dimension; a NaN or an infinity would
        # only come back later as a rejected node.
        _check_values("node %d" % node_id, q, self.dimension)
        if self._node_count >= self.node_batch:
            self._send_nodes()
        self._nodes += self._node_format.pack(node_id, *q)
        self._node_count += 1
        self._unreported = True

    def add_edge(self, a, b):
        """Adds an undirected edge (sent when the batch is full, after pending nodes)."""
        if self._disconnected:
            raise Disconnected("the sidecar is gone")
        if len(self._edges) >= self.edge_batch:
            self._send_edges()
        self._edges.append(EdgeRecord(a, b))
        self._unreported = True

    def remove_edge(self, a, b):
        """Removes an edge (a lazy PRM dropping an invalid one). Everything pending goes
        first, so the sidecar sees the events in the order they were made."""
        if self._disconnected:
            raise Disconnected("the sidecar is gone")
        self.flush()
        self._edges.append(EdgeRecord(a, b))
        self._unreported = True
        self._send_edges(BATCH_REMOVE)

    def remove_node(self, node_id):
        """Removes a node and its edges; everything pending goes first."""
        if self._disconnected:
            raise Disconnected("the sidecar is gone")
        self.flush()
        self._nodes += struct.pack("=Q", node_id)  # a removal batch carries ids only
        self._node_count = 1
        self._unreported = True
        self._send_nodes(BATCH_REMOVE)

    def flush(self):
        """Sends everything pending, waiting while the sidecar's buffers are full."""
        self._send_nodes()
        self._send_edges()

    def checkpoint(self):
        """Sends everything pending and a checkpoint marker; returns its number."""
        self.flush()
        self._checkpoints += 1
        self._send_control(CONTROL_CHECKPOINT, self._checkpoints)
        self._unreported = False
        return self._checkpoints

    def _poll(self):
        self.verdict.try_wait()
        for r in self._receive_reports():
            if r.kind in (REPORT_CHECKPOINT, REPORT_FINAL):
                self._latest = r.to_dict()
            if r.kind == REPORT_FINAL:
                self._final = self._latest

    def latest_report(self):
        """The newest report (a dict), or None. Never blocks."""
        self._poll()
        return self._latest

    def converged(self):
        """Whether the newest report says converged. Never blocks."""
        report = self.latest_report()
        return bool(report and report["converged"])

    def wait_for_report(self, checkpoint, timeout=10.0):
        """Waits for the report of `checkpoint` (or a later one): polls for
        ``report_spin`` seconds (yielding), then blocks on the sidecar's verdict event."""
        start = time.monotonic()
        deadline = start + timeout

        def arrived():
            self._poll()
            return self._latest is not None and self._latest["checkpoint"] >= checkpoint

        while time.monotonic() - start < self.report_spin:
            if arrived():
                return self._latest
            time.sleep(0)
        while True:
            if arrived():
                return self._latest
            self._check_alive()
            left = deadline - time.monotonic()
            if left <= 0:
                raise TimeoutError("no report for checkpoint %d" % checkpoint)
            self.verdict.timed_wait(iox2.Duration.from_millis(int(min(left, 0.1) * 1000) + 1))

    def _release(self):
        for port in reversed(self._ports):
            try:
                port.delete()
            except Exception:
                pass
        self._ports = []
        self._services = []
        try:
            self.node.delete()
        except Exception:
            pass

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False

    def finish(self, timeout=5.0):
        """Flushes, ends the session, releases every iceoryx2 port, and returns the last
        report (a dict, or None before any): the sidecar's final report when events came
        after the last checkpoint (waited for at most `timeout` seconds), else the report
        of the last checkpoint. Calling it again returns the same report.

        Raises ``Disconnected`` (after releasing the ports) when the sidecar died with
        events after the last report: the last report is then not the run's."""
        if self._closed:
            if self._lost:
                raise Disconnected("the sidecar is gone: the events after the last report were never reported")
            return self._latest
        self._closed = True
        try:
            if not self._disconnected:
                self.flush()
                self._send_control(CONTROL_GOODBYE, self._checkpoints)
                deadline = time.monotonic() + timeout
                while self._unreported and self._final is None:
                    self._poll()
                    left = deadline - time.monotonic()
                    if self._final is not None or left <= 0:
                        break
                    self._check_alive()
                    self.verdict.timed_wait(
                        iox2.Duration.from_millis(int(min(left, 0.1) * 1000) + 1))
                self._poll()
        except Disconnected:
            pass
        finally:
            self._release()
        if self._disconnected and self._unreported and self._final is None:
            self._lost = True
            raise Disconnected("the sidecar is gone: the events after the last report were never reported")
        return self._latest

    def close(self):
        """Ends the session as ``finish()`` does (call one of them always) and returns the
        same last report, or None when ``finish()`` would raise ``Disconnected``."""
        try:
            return self.finish()
        except Disconnected:
            return None
