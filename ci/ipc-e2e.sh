#!/usr/bin/env bash
# End to end: OMPL's PRM (Python, PyPI ompl==2.0.1) streams its roadmap over iceoryx2
# (PyPI iceoryx2==0.10.0) to a release-built `roadmap-monitor sidecar` and stops on
# convergence. Fails unless the sidecar's node and edge counts equal OMPL's
# milestoneCount() and edgeCount() and the run ended on convergence, also in a scene where
# some milestones stay isolated (OMPL's PlannerData leaves those out).
set -euo pipefail
ROOT="$(cd "$(dirname "$0")/.." && pwd)"
VENV="${IPC_E2E_VENV:-${TMPDIR:-/tmp}/roadmap-monitor-ipc-venv}"
WORK="$(mktemp -d)"
SIDECAR_PID=""
cleanup() {
    if [ -n "$SIDECAR_PID" ] && kill -0 "$SIDECAR_PID" 2>/dev/null; then kill "$SIDECAR_PID" 2>/dev/null || true; fi
    rm -rf "$WORK"
}
trap cleanup EXIT

if [ ! -x "$VENV/bin/python" ]; then
    if ! python3 -m venv "$VENV" 2>/dev/null; then
        # Debian ships venv separately.
        rm -rf "$VENV"
        apt-get update -qq && apt-get install -y -qq python3-venv >/dev/null
        python3 -m venv "$VENV"
    fi
fi
"$VENV/bin/pip" install --quiet --disable-pip-version-check ompl==2.0.1 iceoryx2==0.10.0

(cd "$ROOT" && cargo build --release --quiet --bin roadmap-monitor)
BIN="${CARGO_TARGET_DIR:-$ROOT/target}/release/roadmap-monitor"

# The Python ctypes records equal the C header (which a cargo test holds equal to Rust):
# Python writes a C program from its own _fields_, cc compiles it, both print offsets.
"$VENV/bin/python" - "$ROOT" "$WORK" <<'PY'
import ctypes, os, subprocess, sys
root, work = sys.argv[1], sys.argv[2]
sys.path.insert(0, os.path.join(root, "clients", "python"))
import roadmap_monitor_client as rmc
types = {"rm_node_word": rmc.NodeWord, "rm_edge_record": rmc.EdgeRecord,
         "rm_batch_header": rmc.BatchHeader, "rm_control_record": rmc.ControlRecord,
         "rm_witness_record": rmc.WitnessRecord, "rm_hello": rmc.Hello,
         "rm_report_record": rmc.ReportRecord}
lines, expected = [], []
for c_name, t in types.items():
    lines.append('printf("%s size %%zu\\n", sizeof(%s));' % (c_name, c_name))
    expected.append("%s size %d" % (c_name, ctypes.sizeof(t)))
    for field, _ in t._fields_:
        lines.append('printf("%s.%s %%zu\\n", offsetof(%s, %s));' % (c_name, field, c_name, field))
        expected.append("%s.%s %d" % (c_name, field, getattr(t, field).offset))
source = os.path.join(work, "py_layout.c")
with open(source, "w") as f:
    f.write('#include <stddef.h>\n#include <stdio.h>\n#include "roadmap_monitor.h"\nint main(void) {\n%s\nreturn 0;\n}\n' % "\n".join(lines))
binary = os.path.join(work, "py_layout")
subprocess.run(["cc", "-std=c11", "-I", os.path.join(root, "clients", "c"), source, "-o", binary], check=True)
got = subprocess.run([binary], check=True, capture_output=True, text=True).stdout.split("\n")[:-1]
if got != expected:
    print("ipc-e2e: Python ctypes layouts differ from clients/c/roadmap_monitor.h:")
    for g, e in zip(got, expected):
        if g != e:
            print("  C: %s   Python: %s" % (g, e))
    sys.exit(1)
print("ipc-e2e: Python ctypes layouts equal the C header (%d fields)" % len(expected))
PY

# The built-in boxes-2d scene, as a file both sides read.
cat > "$WORK/scene.json" <<'JSON'
{"type": "boxes", "lower": [0, 0], "upper": [1, 1], "obstacles": [
  {"lower": [0.45, 0.0], "upper": [0.55, 0.45]},
  {"lower": [0.45, 0.52], "upper": [0.55, 1.0]},
  {"lower": [0.1, 0.7], "upper": [0.35, 0.75]},
  {"lower": [0.7, 0.2], "upper": [0.75, 0.6]}
]}
JSON

SERVICE="ci-e2e-$$"
"$BIN" sidecar --scene "$WORK/scene.json" --witness-count 200 --seed 1 --service "$SERVICE" --once --json \
    > "$WORK/sidecar.jsonl" 2> "$WORK/sidecar.err" &
SIDECAR_PID=$!

set +e
timeout 150 "$VENV/bin/python" "$ROOT/examples/python/ompl_prm.py" --scene "$WORK/scene.json" \
    --service "$SERVICE" --slice 0.05 --max-seconds 90 > "$WORK/ompl.json" 2> "$WORK/ompl.err"
STATUS=$?
set -e
for _ in $(seq 1 100); do kill -0 "$SIDECAR_PID" 2>/dev/null || break; sleep 0.1; done

echo "--- planner (stderr, last lines)"; grep -v "nanobind\| - leaked\|skipped remainder" "$WORK/ompl.err" | tail -n 5 || true
echo "--- sidecar (stderr)"; cat "$WORK/sidecar.err"
echo "--- result"; cat "$WORK/ompl.json"

"$VENV/bin/python" - "$WORK/ompl.json" "$WORK/sidecar.jsonl" "$STATUS" <<'PY'
import json, sys
result_path, sidecar_path, status = sys.argv[1], sys.argv[2], int(sys.argv[3])
failures = []
try:
    r = json.load(open(result_path))
except Exception as e:
    print("ipc-e2e: no result from the OMPL example (%s), exit status %d" % (e, status))
    sys.exit(1)
lines = [json.loads(l) for l in open(sidecar_path) if l.strip()]
last = lines[-1] if lines else {}
if not r.get("converged"):
    failures.append("the run did not end on convergence")
if r["sidecar_nodes"] != r["milestones"] or last.get("nodes") != r["milestones"]:
    failures.append("nodes: sidecar %s, OMPL milestoneCount %s" % (last.get("nodes"), r["milestones"]))
if r["sidecar_edges"] != r["ompl_edges"] or last.get("edges") != r["ompl_edges"]:
    failures.append("edges: sidecar %s, OMPL edgeCount %s" % (last.get("edges"), r["ompl_edges"]))
if r["planner_data_edges"] != 2 * r["ompl_edges"]:
    failures.append("PlannerData edges %s, expected 2 x edgeCount" % r["planner_data_edges"])
if r["rejected"] != 0:
    failures.append("the sidecar rejected %s records" % r["rejected"])
if not last.get("converged"):
    failures.append("the sidecar's last report is not converged")
if failures or status != 0:
    print("ipc-e2e: FAILED: " + "; ".join(failures or ["exit status %d" % status]))
    print("0 passed, 1 failed")
    sys.exit(1)
print("ipc-e2e: OMPL PRM converged after %d checkpoints: %d milestones, %d edges, equal on both sides"
      % (r["checkpoints"], r["milestones"], r["ompl_edges"]))
print("1 passed, 0 failed")
PY

# Milestones without edges: a grid of 36 closed rooms, each small enough that the one
# sample landing in it stays isolated. OMPL's PlannerData leaves such milestones out; the
# example must send them all (they are the revealing nodes).
"$VENV/bin/python" - > "$WORK/rooms.json" <<'PY'
import json
obstacles, n, h, t = [], 6, 0.01, 0.04
for i in range(n):
    for j in range(n):
        cx, cy = (i + 0.5) / n, (j + 0.5) / n
        for lo, hi in [((cx - h - t, cy - h - t), (cx + h + t, cy - h)),
                       ((cx - h - t, cy + h), (cx + h + t, cy + h + t)),
                       ((cx - h - t, cy - h), (cx - h, cy + h)),
                       ((cx + h, cy - h), (cx + h + t, cy + h))]:
            obstacles.append({"lower": [round(v, 4) for v in lo], "upper": [round(v, 4) for v in hi]})
print(json.dumps({"type": "boxes", "lower": [0, 0], "upper": [1, 1], "obstacles": obstacles}))
PY
SERVICE="ci-e2e-rooms-$$"
"$BIN" sidecar --scene "$WORK/rooms.json" --witness-count 50 --seed 1 --service "$SERVICE" --once --json \
    > "$WORK/rooms.jsonl" 2> "$WORK/rooms.err" &
SIDECAR_PID=$!
set +e
timeout 60 "$VENV/bin/python" "$ROOT/examples/python/ompl_prm.py" --scene "$WORK/rooms.json" \
    --service "$SERVICE" --slice 0.05 --max-seconds 5 --seed 3 > "$WORK/rooms-ompl.json" 2> "$WORK/rooms-ompl.err"
set -e
for _ in $(seq 1 100); do kill -0 "$SIDECAR_PID" 2>/dev/null || break; sleep 0.1; done
"$VENV/bin/python" - "$WORK/rooms-ompl.json" "$WORK/rooms.jsonl" <<'PY'
import json, sys
try:
    r = json.load(open(sys.argv[1]))
except Exception as e:
    print("ipc-e2e: no result from the OMPL example in the rooms scene (%s)" % e)
    print("0 passed, 1 failed")
    sys.exit(1)
lines = [json.loads(l) for l in open(sys.argv[2]) if l.strip()]
last = lines[-1] if lines else {}
failures = []
if r["left_out_by_planner_data"] <= 0:
    failures.append("no milestone stayed isolated (PlannerData left none out): the scene tests nothing")
if not (r["milestones"] == r["sent_nodes"] == r["sidecar_nodes"] == last.get("nodes")):
    failures.append("milestones %s, sent %s, sidecar %s/%s" % (r["milestones"], r["sent_nodes"],
                                                            r["sidecar_nodes"], last.get("nodes")))
if r["sidecar_edges"] != r["ompl_edges"]:
    failures.append("edges: sidecar %s, OMPL edgeCount %s" % (r["sidecar_edges"], r["ompl_edges"]))
if failures:
    print("ipc-e2e: rooms: FAILED: " + "; ".join(failures))
    print("0 passed, 1 failed")
    sys.exit(1)
print("ipc-e2e: rooms: %d milestones sent, %d of them isolated (left out by PlannerData), equal on both sides"
      % (r["milestones"], r["left_out_by_planner_data"]))
print("1 passed, 0 failed")
PY

# Removals from Python: a path cut in two, then a node pruned, over the same wire.
SERVICE="ci-e2e-remove-$$"
"$BIN" sidecar --scene "$WORK/scene.json" --witness-count 20 --seed 2 --service "$SERVICE" --once --json \
    > "$WORK/remove.jsonl" 2> "$WORK/remove.err" &
SIDECAR_PID=$!
"$VENV/bin/python" - "$ROOT" "$SERVICE" <<'PY'
import os, sys
sys.path.insert(0, os.path.join(sys.argv[1], "clients", "python"))
import roadmap_monitor_client as rmc
client = rmc.SidecarClient(sys.argv[2], 2)
try:
    for i in range(4):
        client.add_node(i, [0.1 + 0.05 * i, 0.2])
    for a, b in [(0, 1), (1, 2), (2, 3)]:
        client.add_edge(a, b)
    first = client.wait_for_report(client.checkpoint())
    client.remove_edge(2, 1)
    second = client.wait_for_report(client.checkpoint())
    client.remove_node(3)
    third = client.wait_for_report(client.checkpoint())
    # Node batches are packed by the session's dimension: another length is refused here.
    try:
        client.add_node(9, [0.5, 0.5, 0.5])
        wrong_dimension = "taken"
    except ValueError:
        wrong_dimension = "refused"
    # Values the client can judge itself are refused at the call.
    bad_values = []
    for q in ([float("nan"), 0.5], [float("inf"), 0.5], [0.5, -float("inf")], [0.5, "x"]):
        try:
            client.add_node(10, q)
            bad_values.append("taken")
        except ValueError:
            bad_values.append("refused")
    # Events after the last checkpoint: finish() returns the sidecar's final report.
    client.add_node(11, [0.9, 0.9])
finally:
    final = client.finish()
if bad_values != ["refused"] * 4 or final is None or final["nodes"] != 4 or final["rejected_nodes"] != 0:
    print("ipc-e2e: Python client: non-finite values %s; final report %s" % (bad_values, final))
    print("0 passed, 1 failed")
    sys.exit(1)
if client.close() is not final:
    print("ipc-e2e: close() after finish() does not return the same final report")
    print("0 passed, 1 failed")
    sys.exit(1)
got = [(r["nodes"], r["edges"], r["components"], r["rejected_removals"]) for r in (first, second, third)]
want = [(4, 3, 1, 0), (4, 2, 2, 0), (3, 1, 2, 0)]
if got != want or wrong_dimension != "refused":
    print("ipc-e2e: removals from Python: got %s, want %s; a 3-D node in a 2-D session was %s"
          % (got, want, wrong_dimension))
    print("0 passed, 1 failed")
    sys.exit(1)
print("ipc-e2e: removals from Python: (nodes, edges, components) %s" % [g[:3] for g in got])
print("1 passed, 0 failed")
PY
for _ in $(seq 1 100); do kill -0 "$SIDECAR_PID" 2>/dev/null || break; sleep 0.1; done

# A sidecar killed (SIGKILL) mid-session: finish() must not pass the last report off as
# the run's when events came after it (it raises Disconnected; close() returns None), and
# returns it when nothing followed it.
for CASE in unreported reported; do
    SERVICE="ci-e2e-killed-$CASE-$$"
    "$BIN" sidecar --scene "$WORK/scene.json" --witness-count 20 --seed 2 --service "$SERVICE" --json \
        > "$WORK/killed-$CASE.jsonl" 2> "$WORK/killed-$CASE.err" &
    SIDECAR_PID=$!
    "$VENV/bin/python" - "$ROOT" "$SERVICE" "$SIDECAR_PID" "$CASE" <<'PY'
import os, signal, sys, time
sys.path.insert(0, os.path.join(sys.argv[1], "clients", "python"))
import roadmap_monitor_client as rmc
service, pid, case = sys.argv[2], int(sys.argv[3]), sys.argv[4]
client = rmc.SidecarClient(service, 2)
for i in range(4):
    client.add_node(i, [0.1 + 0.05 * i, 0.2])
client.add_edge(0, 1)
last = client.wait_for_report(client.checkpoint())
if case == "unreported":
    client.add_node(9, [0.8, 0.8])  # never reported: the sidecar dies first
os.kill(pid, signal.SIGKILL)
while os.path.exists("/proc/%d" % pid) and open("/proc/%d/stat" % pid).read().split()[2] != "Z":
    time.sleep(0.01)
started = time.monotonic()
failures = []
if case == "unreported":
    for attempt in ("finish()", "finish() again"):
        try:
            got = client.finish()
            failures.append("%s returned %s, the stale report of 4 nodes" % (attempt, got))
        except rmc.Disconnected as e:
            if "never reported" not in str(e):
                failures.append("%s: Disconnected(%r) does not say the events were lost" % (attempt, str(e)))
    if client.close() is not None:
        failures.append("close() did not return None")
else:
    got = client.finish()
    if got is None or got["nodes"] != 4 or got["checkpoint"] != last["checkpoint"]:
        failures.append("finish() with nothing after the last report returned %s, not it" % got)
    if client.close() is not got:
        failures.append("close() after finish() is not the same report")
if time.monotonic() - started > 10:
    failures.append("finish() took %.1f s" % (time.monotonic() - started))
if failures:
    print("ipc-e2e: killed sidecar (%s): FAILED: %s" % (case, "; ".join(failures)))
    print("0 passed, 1 failed")
    sys.exit(1)
print("ipc-e2e: killed sidecar (%s): finish() %s" % (
    case, "raised Disconnected, close() returned None" if case == "unreported" else "returned the last report"))
print("1 passed, 0 failed")
PY
    # The group's stderr takes bash's "Killed" notice of the job.
    { wait "$SIDECAR_PID" || true; } 2>/dev/null
done
SIDECAR_PID=""
