#!/usr/bin/env bash
# OMPL's own PRM linked to the monitor through the C ABI (examples/cpp/ompl_prm.cpp): builds
# it against libompl-dev and the crate's cdylib, runs it, and checks that its final figures
# equal `roadmap-monitor eval` on the roadmap and witnesses it exported. Then runs it again
# with the same seeds streaming to a real `roadmap-monitor sidecar` process (--sidecar) and
# checks that the verdict is the in-process one: stopped_by, the nodes at the stop, the
# final figures. Installs libompl-dev and g++ when they are missing.
set -euo pipefail
cd "$(dirname "$0")/.."
fail() { echo "cpp-e2e: $*" >&2; exit 1; }

if ! dpkg -s libompl-dev >/dev/null 2>&1 || ! command -v g++ >/dev/null; then
    export DEBIAN_FRONTEND=noninteractive
    apt-get install -y libompl-dev g++ >/dev/null || { apt-get update >/dev/null && apt-get install -y libompl-dev g++ >/dev/null; }
fi

cargo build --release --quiet --lib --bin roadmap-monitor
lib=$PWD/target/release
dir=$(mktemp -d)
sidecar_pid=
trap 'if [ -n "$sidecar_pid" ]; then kill "$sidecar_pid" 2>/dev/null || true; fi; rm -rf "$dir"' EXIT
# libompl.so brings its own Boost; pkg-config's ompl.pc names Boost files that -dev
# packages may lack, so only its include flags are taken.
g++ -std=c++17 -O2 -Wall -Wextra -Werror examples/cpp/ompl_prm.cpp -I clients/c \
    $(pkg-config --cflags-only-I ompl eigen3 2>/dev/null || echo -I/usr/include/ompl-1.5 -I/usr/include/eigen3) \
    -L "$lib" -Wl,-rpath,"$lib" -lroadmap_monitor -lompl -lpthread -o "$dir/ompl_prm"

# The figures of the example's last checkpoint against eval's, key by key and bit for bit
# (both print shortest round-trip or %.17g decimals, which read back exactly).
compare() {
    python3 - "$1" "$2" <<'PY'
import json, sys
run, ev = json.loads(sys.argv[1]), json.loads(sys.argv[2])
f = run["figures"]
bad = [k for k in f if k not in ev or float(f[k]) != float(ev[k])]
if bad or run["monitor"]["nodes"] != run["ompl"]["milestones"] or run["monitor"]["edges"] != run["ompl"]["edges"]:
    sys.exit(f"differ on {bad}: {run} vs {ev}")
PY
}

run_case() {
    local name=$1; shift
    mkdir -p "$dir/$name"
    local out
    out=$("$dir/ompl_prm" --out "$dir/$name" "$@") || fail "$name: ompl_prm failed"
    local ev
    ev=$(target/release/roadmap-monitor eval --scene boxes-2d --roadmap "$dir/$name/roadmap.json" \
        --witnesses "$dir/$name/witnesses.json" --json) || fail "$name: eval failed"
    compare "$out" "$ev" || fail "$name: the example's figures are not eval's"
    echo "$out"
}

# Until the default criterion stops it, then a run cut short by the node cap, with parts
# of the space still unseen (coverage below 1, several components).
converged=$(run_case converged --seed 1)
python3 -c 'import json,sys; d=json.loads(sys.argv[1]); assert d["stopped_by"] == "confident", d' "$converged" \
    || fail "the default run did not stop by the confident rule: $converged"
# On the monitor's thread, one checkpoint in flight: the same figures as eval's at the end,
# the stop read one slice later.
threaded=$(run_case threaded --seed 1 --threaded)
python3 -c 'import json,sys; t,c=json.loads(sys.argv[1]),json.loads(sys.argv[2]); assert t["monitor_in"] == "thread" and t["stopped_by"] == "confident" and t["checkpoints"] == c["checkpoints"] + 1, (t, c)' "$threaded" "$converged" \
    || fail "the threaded run: $threaded"
capped=$(run_case capped --criterion none --max-nodes 40 --slice 10 --seed 5 --witnesses 300)
python3 -c 'import json,sys; d=json.loads(sys.argv[1]); assert d["stopped_by"] == "node_cap" and d["figures"]["coverage"] < 1, d' "$capped" \
    || fail "the capped run: $capped"

# The verdict of a sidecar run against the in-process one: OMPL's roadmap, the monitor's
# counts, the checkpoints, every figure (bit for bit), stopped_by.
same_verdict() {
    python3 - "$1" "$2" <<'PY'
import json, sys
inproc, side = json.loads(sys.argv[1]), json.loads(sys.argv[2])
assert (inproc["monitor_in"], side["monitor_in"]) == ("process", "sidecar"), (inproc, side)
keys = ["ompl", "monitor", "checkpoints", "revealing", "trapped", "ruled_out_chance", "quiet_nodes",
        "converged", "stopped_by"]
bad = [k for k in keys if inproc[k] != side[k]]
f, g = inproc["figures"], side["figures"]
bad += [f"figures.{k}" for k in f if float(f[k]) != float(g[k])]
if bad:
    sys.exit(f"differ on {bad}:\n in process {inproc}\n sidecar    {side}")
PY
}

# Runs in a command substitution, whose shell has no EXIT trap: stops the sidecar itself.
give_up() { kill "$sidecar_pid" 2>/dev/null || true; fail "$@"; }

# NAME IN_PROCESS_JSON SIDECAR_FLAGS... -- EXAMPLE_FLAGS...: starts `roadmap-monitor sidecar
# --once` on boxes-2d, runs the example against it, checks that the sidecar ended with the
# session and that the verdict is the in-process one.
sidecar_case() {
    local name=$1 inproc=$2 sidecar_flags=()
    shift 2
    while [ "$1" != "--" ]; do sidecar_flags+=("$1"); shift; done
    shift
    local service="cpp-e2e-$$-$name" log="$dir/$name.sidecar.log"
    target/release/roadmap-monitor sidecar --scene boxes-2d --service "$service" --once \
        "${sidecar_flags[@]}" >/dev/null 2>"$log" &
    sidecar_pid=$!
    for _ in $(seq 300); do
        grep -q serving "$log" && break
        kill -0 "$sidecar_pid" 2>/dev/null || break
        sleep 0.1
    done
    grep -q serving "$log" || give_up "$name: the sidecar did not start: $(cat "$log")"
    local out
    out=$("$dir/ompl_prm" --sidecar "$service" "$@") || give_up "$name: ompl_prm --sidecar failed"
    for _ in $(seq 100); do
        kill -0 "$sidecar_pid" 2>/dev/null || break
        sleep 0.1
    done
    if kill -0 "$sidecar_pid" 2>/dev/null; then give_up "$name: the sidecar did not exit after the session"; fi
    wait "$sidecar_pid" || fail "$name: the sidecar exited with status $?: $(cat "$log")"
    sidecar_pid=
    same_verdict "$inproc" "$out" || fail "$name: the sidecar's verdict is not the in-process one"
    echo "$out"
}

# The sidecar samples the example's witnesses (--witness-count N --seed S as the example's
# --witnesses N --seed S) and judges by the same criterion; the node cap is the example's.
side_converged=$(sidecar_case converged "$converged" --witness-count 200 --seed 1 -- --seed 1)
side_capped=$(sidecar_case capped "$capped" --witness-count 300 --seed 5 --criterion none -- \
    --criterion none --max-nodes 40 --slice 10 --seed 5 --witnesses 300)
echo "cpp-e2e: ok (in process and over a sidecar)"
echo "$converged"
echo "$side_converged"
