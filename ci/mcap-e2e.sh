#!/usr/bin/env bash
# End to end: a `roadmap-monitor run --out DIR` writes DIR/run.mcap; the Python `mcap`
# package (PyPI mcap==1.6.0, in the CI venv) reads it, and its checkpoint channel must
# equal `replay --json` on the same file, message for message and figure for figure; the
# settings metadata and the event channel must be there with the documented encodings.
set -euo pipefail
ROOT="$(cd "$(dirname "$0")/.." && pwd)"
VENV="${IPC_E2E_VENV:-${TMPDIR:-/tmp}/roadmap-monitor-ipc-venv}"
WORK="$(mktemp -d)"
trap 'rm -rf "$WORK"' EXIT

if [ ! -x "$VENV/bin/python" ]; then
    if ! python3 -m venv "$VENV" 2>/dev/null; then
        # Debian ships venv separately.
        rm -rf "$VENV"
        apt-get update -qq && apt-get install -y -qq python3-venv >/dev/null
        python3 -m venv "$VENV"
    fi
fi
"$VENV/bin/pip" install --quiet --disable-pip-version-check mcap==1.6.0

(cd "$ROOT" && cargo build --release --quiet --bin roadmap-monitor)
BIN="${CARGO_TARGET_DIR:-$ROOT/target}/release/roadmap-monitor"

"$BIN" run --scene hook-2d --max-nodes 2000 --out "$WORK/run" --json > "$WORK/summary.json"
"$BIN" replay --events "$WORK/run/run.mcap" --json > "$WORK/replay.jsonl"

"$VENV/bin/python" - "$WORK/run/run.mcap" "$WORK/replay.jsonl" <<'PY'
import json, sys
from mcap.reader import make_reader

path, replay_path = sys.argv[1], sys.argv[2]
replayed = [json.loads(line) for line in open(replay_path)]
assert replayed, "replay printed no checkpoint"

checkpoints, event_messages, metadata = [], 0, {}
with open(path, "rb") as f:
    reader = make_reader(f)
    for record in reader.iter_metadata():
        metadata[record.name] = record.metadata
    for schema, channel, message in reader.iter_messages():
        if channel.topic == "/roadmap/checkpoints":
            assert channel.message_encoding == "json", channel.message_encoding
            assert schema.encoding == "jsonschema", schema.encoding
            json_schema = json.loads(schema.data)
            checkpoints.append((message.log_time, json.loads(message.data)))
        elif channel.topic == "/roadmap/events":
            assert channel.message_encoding == "roadmap-monitor.events.v2"
            assert schema.name == "roadmap_monitor.EventBatch"
            event_messages += 1

header = metadata.get("roadmap_monitor.header")
assert header is not None, f"no settings metadata: {sorted(metadata)}"
config = json.loads(header["config"])
assert config["dimension"] == int(header["dimension"])
assert header["scene"] == "hook-2d", header
assert event_messages > 0, "no event messages"

assert len(checkpoints) == len(replayed), (len(checkpoints), len(replayed))
times = [t for t, _ in checkpoints]
assert times == sorted(times), "checkpoint log times do not follow the run"
for (time, figures), line in zip(checkpoints, replayed):
    assert figures == line, f"log time {time}: {figures} != {line}"
    assert sorted(figures) == sorted(json_schema["required"]), sorted(figures)
    for name in ("coverage_low", "coverage_high", "connectivity_low", "connectivity_high", "converged"):
        assert name in figures, name
last = checkpoints[-1][1]
print(f"mcap-e2e: {len(checkpoints)} checkpoints and {event_messages} event messages read by "
      f"the Python mcap package equal replay --json (last: nodes {last['nodes']}, "
      f"coverage {last['coverage']:.3f}, connectivity {last['connectivity']:.3f}, "
      f"converged {last['converged']})")
PY
