#!/usr/bin/env bash
# OMPL's own PRM linked to the monitor through the C ABI (examples/cpp/ompl_prm.cpp): builds
# it against libompl-dev and the crate's cdylib, runs it, and checks that its final figures
# equal `roadmap-monitor eval` on the roadmap and witnesses it exported. Installs
# libompl-dev and g++ when they are missing.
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
trap 'rm -rf "$dir"' EXIT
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
capped=$(run_case capped --criterion none --max-nodes 40 --slice 10 --seed 5 --witnesses 300)
python3 -c 'import json,sys; d=json.loads(sys.argv[1]); assert d["stopped_by"] == "node_cap" and d["figures"]["coverage"] < 1, d' "$capped" \
    || fail "the capped run: $capped"
echo "cpp-e2e: ok"
echo "$converged"
