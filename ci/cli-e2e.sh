#!/usr/bin/env bash
# End-to-end checks of `eval` and `replay` on the docs/metrics.md §5 examples: exact figures, exit codes,
# and one line on stderr for bad input.
set -euo pipefail
bin=${1:-target/release/roadmap-monitor}
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
cat > "$dir/scene.json" <<'JSON'
{"type": "boxes", "lower": [0, 0], "upper": [1, 1],
 "obstacles": [{"lower": [0.2, 0.2], "upper": [0.4, 0.9]}]}
JSON
cat > "$dir/roadmap.json" <<'JSON'
{"nodes": [{"id": 0, "q": [0.1, 0.1]}, {"id": 7, "q": [0.9, 0.1]}],
 "edges": [[0, 7]]}
JSON
echo '{"witnesses": [[0.5, 0.05], [0.95, 0.95]]}' > "$dir/witnesses.json"
cat > "$dir/events.jsonl" <<'JSON'
{"op": "node", "id": 0, "q": [0.1, 0.1]}
{"op": "node", "id": 7, "q": [0.9, 0.1]}
{"op": "checkpoint"}
{"op": "edge", "a": 0, "b": 7}
{"op": "node", "id": 8, "q": [0.1, 0.95]}
JSON

fail() { echo "cli-e2e: $*" >&2; exit 1; }
field() { python3 -c "import json,sys; d=json.loads(sys.argv[1]); print(json.dumps(d[sys.argv[2]]))" "$1" "$2"; }

out=$("$bin" eval --scene "$dir/scene.json" --roadmap "$dir/roadmap.json" --witnesses "$dir/witnesses.json" --json)
[ "$(field "$out" nodes)" = 2 ] || fail "eval nodes: $out"
[ "$(field "$out" components)" = 1 ] || fail "eval components: $out"
[ "$(field "$out" witness_connectable)" = 2 ] || fail "eval witness_connectable: $out"
[ "$(field "$out" witness_queries)" = 1 ] || fail "eval witness_queries: $out"
[ "$(field "$out" coverage)" = 1.0 ] || fail "eval coverage: $out"

lines=$("$bin" replay --scene "$dir/scene.json" --events "$dir/events.jsonl" --witnesses "$dir/witnesses.json" --json)
[ "$(echo "$lines" | wc -l)" = 2 ] || fail "replay should print 2 lines (the last for the events after the checkpoint): $lines"
last=$(echo "$lines" | tail -1)
[ "$(field "$last" checkpoint)" = 2 ] || fail "replay checkpoint: $last"
[ "$(field "$last" new_nodes)" = 1 ] || fail "replay new_nodes: $last"
# Node 8 at (0.1, 0.95) sees node 0 straight down the left corridor: not revealing.
[ "$(field "$last" revealing)" = 0 ] || fail "replay revealing: $last"
# Both witnesses covered and connected: nothing is left to gain, which the default
# (confident) criterion takes as converged; docs/metrics.md §3b needs k + 1 = 4 checkpoints.
[ "$(field "$last" stopped_by)" = '"confident"' ] || fail "replay stopped_by: $last"
spec=$("$bin" replay --scene "$dir/scene.json" --events "$dir/events.jsonl" --witnesses "$dir/witnesses.json" --criterion spec3b --json | tail -1)
[ "$(field "$spec" stopped_by)" = null ] || fail "replay --criterion spec3b stopped_by: $spec"

echo '{"op": "edge", "a": 0, "b": 99}' >> "$dir/events.jsonl"
set +e
"$bin" replay --scene "$dir/scene.json" --events "$dir/events.jsonl" --json > "$dir/out" 2> "$dir/err"
status=$?
set -e
[ $status = 2 ] || fail "bad event: exit $status, expected 2"
[ "$(wc -l < "$dir/err")" = 1 ] || fail "bad event: stderr should be one line: $(cat "$dir/err")"
grep -q "line 6" "$dir/err" || fail "bad event: stderr should name line 6: $(cat "$dir/err")"
[ "$(wc -l < "$dir/out")" = 1 ] || fail "bad event: the checkpoint before the bad line stands"

echo '{"nodes": [{"id": 0, "q": [0.1, "x"]}]}' > "$dir/bad.json"
set +e
"$bin" eval --scene "$dir/scene.json" --roadmap "$dir/bad.json" --json > "$dir/out" 2> "$dir/err"
status=$?
set -e
[ $status = 2 ] || fail "bad roadmap: exit $status"
grep -q 'nodes\[0\].q\[1\]' "$dir/err" || fail "bad roadmap: stderr should name nodes[0].q[1]: $(cat "$dir/err")"
[ ! -s "$dir/out" ] || fail "bad roadmap: nothing on stdout"
echo "cli-e2e: 9 passed, 0 failed"
