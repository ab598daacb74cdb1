#!/usr/bin/env bash
# Slurm end to end (docs/cluster.md): installs Debian's Slurm, munge and ompl-demos, starts
# a one-node cluster in the foreground (no systemd), and checks on a small grid that
#  - an array of 4 tasks (sbatch --wait) merges into the database a single process makes,
#    run by run and figure by figure (timings aside);
#  - a task killed midway and the array resubmitted leaves no run missing or twice, and the
#    rerun redoes only the unfinished runs;
#  - a missing or duplicated shard is refused with one line naming it;
#  - OMPL's ompl_benchmark_statistics reads the log files with no error into the same rows;
# and prints the array's wall time against one process on both cores, and the per-run cost
# of sharding and merging, as one JSON line. Stops every daemon it started, even on failure.
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$PWD
BIN=${BIN:-$ROOT/target/release/roadmap-monitor}
WORK=${WORK:-$ROOT/target/ci-slurm}
say() { printf '[slurm-e2e %3ss] %s\n' "$SECONDS" "$*"; }
fail() { printf 'slurm-e2e: FAILED: %s\n' "$*" >&2; exit 1; }

[ -x "$BIN" ] || cargo build --release --quiet
need=()
command -v slurmctld >/dev/null || need+=(slurmctld)
command -v slurmd >/dev/null || need+=(slurmd)
command -v sbatch >/dev/null || need+=(slurm-client)
command -v munged >/dev/null || need+=(munge)
command -v ompl_benchmark_statistics >/dev/null || need+=(ompl-demos)
command -v sqlite3 >/dev/null || need+=(sqlite3)
if [ ${#need[@]} -gt 0 ]; then
  say "installing ${need[*]}"
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "${need[@]}" >/dev/null
fi

rm -rf "$WORK"
mkdir -p "$WORK"/{state,spool,logs}
PIDS=()
cleanup() {
  local status=$?
  # Reverse order of start: slurmd, slurmctld, munged; each by its PID.
  for ((i = ${#PIDS[@]} - 1; i >= 0; i--)); do
    kill "${PIDS[$i]}" 2>/dev/null || true
    wait "${PIDS[$i]}" 2>/dev/null || true
  done
  if [ $status -ne 0 ]; then
    for f in "$WORK"/logs/*.log "$WORK"/tasks/*.out; do
      [ -f "$f" ] && { echo "== $f"; tail -20 "$f"; }
    done
  fi
  exit $status
}
trap cleanup EXIT

say "munge"
mkdir -p /run/munge /var/log/munge /var/lib/munge /etc/munge
chown munge:munge /run/munge /var/log/munge /var/lib/munge /etc/munge
chmod 0755 /run/munge
if [ ! -s /etc/munge/munge.key ]; then
  dd if=/dev/urandom of=/etc/munge/munge.key bs=1024 count=1 status=none
  chown munge:munge /etc/munge/munge.key
  chmod 0400 /etc/munge/munge.key
fi
runuser -u munge -- munged -F >"$WORK/logs/munged.log" 2>&1 &
PIDS+=($!)
for _ in $(seq 100); do [ -S /run/munge/munge.socket.2 ] && break; sleep 0.1; done
[ -S /run/munge/munge.socket.2 ] || fail "munged did not start"

say "slurm"
NODE=$(slurmd -C | head -1 | sed 's/ RealMemory=[0-9]*//')
HOST=$(echo "$NODE" | sed -n 's/^NodeName=\([^ ]*\).*/\1/p')
CPUS=$(echo "$NODE" | sed -n 's/.*CPUs=\([0-9]*\).*/\1/p')
export SLURM_CONF=$WORK/slurm.conf
cat >"$SLURM_CONF" <<EOF
ClusterName=ci
SlurmctldHost=$HOST(127.0.0.1)
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SchedulerType=sched/backfill
# Test pending jobs every second, not every minute: a one-node cluster frees a CPU
# without another event to start the next task on it.
SchedulerParameters=sched_interval=1
MpiDefault=none
ReturnToService=2
StateSaveLocation=$WORK/state
SlurmdSpoolDir=$WORK/spool
SlurmctldPidFile=$WORK/slurmctld.pid
SlurmdPidFile=$WORK/slurmd.pid
SlurmctldLogFile=$WORK/logs/slurmctld.log
SlurmdLogFile=$WORK/logs/slurmd.log
$NODE NodeAddr=127.0.0.1 State=UNKNOWN
PartitionName=ci Nodes=$HOST Default=YES MaxTime=INFINITE State=UP
EOF
slurmctld -D -c -f "$SLURM_CONF" >>"$WORK/logs/slurmctld.out" 2>&1 &
PIDS+=($!)
slurmd -D -f "$SLURM_CONF" >>"$WORK/logs/slurmd.out" 2>&1 &
PIDS+=($!)
for _ in $(seq 300); do
  sinfo -h -N -o '%t' 2>/dev/null | grep -q idle && break
  sleep 0.1
done
sinfo -h -N -o '%t' | grep -q idle || fail "the node did not come up: $(sinfo -N 2>&1 | tail -1)"
say "cluster up: $NODE"

# The grid: a few seconds of runs per task, 4 tasks.
GRID=$WORK/grid.json
cat >"$GRID" <<'EOF'
{"scenes": ["boxes-2d", "hook-2d"], "samplers": ["basic", "gauss", "bridge", "obprm"],
 "seeds": "1-4", "criteria": ["default", "spec3b", "node_cap:500", "quiet_nodes:250"],
 "horizon": 700, "step": 50, "witnesses": 60}
EOF
RUNS=$(( 2 * 4 * 4 ))
TASKS=4
mkdir -p "$WORK/tasks"
# The tool under bash's `time`: each task's log and the single run end with its CPU seconds,
# which a shared machine's load does not distort as it does wall times.
printf '#!/bin/bash\nTIMEFORMAT=%s\ntime %q "$@"\n' "'{\"cpu_s\": %U, \"sys_s\": %S}'" "$BIN" >"$WORK/timed"
chmod +x "$WORK/timed"

# Submits the array into $1 and waits (sbatch --wait); prints the seconds from the
# submission to the last run file written, then to sbatch's return (it polls the
# controller at growing intervals, so it returns some seconds after the last task).
array() {
  local out=$1 started ended
  started=$(date +%s.%N)
  sbatch --wait --quiet --array=0-$((TASKS - 1)) --cpus-per-task=1 \
    --output="$WORK/tasks/$(basename "$out")-%a.out" \
    --export=ALL,SWEEP_GRID="$GRID",SWEEP_OUT="$out",ROADMAP_MONITOR="$WORK/timed" \
    examples/slurm/sweep.sbatch >/dev/null
  ended=$(date +%s.%N)
  python3 - "$out" "$started" "$ended" <<'PY'
import glob, os, sys
out, started, ended = sys.argv[1], float(sys.argv[2]), float(sys.argv[3])
last = max(os.path.getmtime(p) for p in glob.glob(f"{out}/shard-*/run-*.json"))
print(f"{last - started} {ended - started}")
PY
}
single() {
  local out=$1 started ended
  started=$(date +%s.%N)
  "$WORK/timed" sweep run --grid "$GRID" --out "$out" --threads "$CPUS" >"$WORK/tasks/$(basename "$out").out" 2>&1
  ended=$(date +%s.%N)
  python3 -c "print($ended - $started)"
}
# srun/sbatch can exit 0 with a task that never ran: every task must have printed its summary.
tasks_ran() {
  local name=$1
  for i in $(seq 0 $((TASKS - 1))); do
    grep -q '"shard":"'"$i/$TASKS"'"' "$WORK/tasks/$name-$i.out" || fail "task $i of $name printed no summary"
  done
}

say "array and single process, interleaved (array, single, single, array)"
read -r A1 W1 < <(array "$WORK/array1"); tasks_ran array1
S1=$(single "$WORK/single1")
S2=$(single "$WORK/single2")
read -r A2 W2 < <(array "$WORK/array2"); tasks_ran array2
say "array $A1 s, $A2 s (sbatch --wait returned at $W1 s, $W2 s); single process ($CPUS threads) $S1 s, $S2 s"

say "merge"
merge() { "$BIN" sweep merge "$1" --db "$1.db" --logs "$1-logs"; }
MERGE_ARRAY=$(merge "$WORK/array1")
merge "$WORK/single1" >/dev/null
merge "$WORK/array2" >/dev/null

# Equal run by run and figure by figure; only the clocks (time columns, dates) differ.
same_db() {
  python3 - "$1" "$2" "${3:-timings}" <<'PY'
import math, sqlite3, sys
a, b, mode = sys.argv[1], sys.argv[2], sys.argv[3]
skip = {"time", "horizon_time", "totaltime", "date"} if mode == "timings" else set()
def same(u, v):
    # ompl_benchmark_statistics inserts the logs' text, which Debian's SQLite turns into a
    # double that can differ from the shortest exact text's in the last bit or two.
    if mode == "text" and isinstance(u, float) and isinstance(v, float):
        return math.isclose(u, v, rel_tol=4 * 2.0**-52, abs_tol=0.0)
    return u == v
def rows(path, table, order):
    c = sqlite3.connect(path)
    cols = [r[1] for r in c.execute(f"PRAGMA table_info({table})") if r[1] not in skip]
    return cols, c.execute(f"SELECT {','.join(cols)} FROM {table} ORDER BY {order}").fetchall()
tables = {"experiments": "id", "plannerConfigs": "id", "enums": "name, value",
          "runs": "id", "progress": "runid, time"}
for table, order in tables.items():
    ca, ra = rows(a, table, order)
    cb, rb = rows(b, table, order)
    if ca != cb:
        sys.exit(f"{table}: columns differ: {ca} vs {cb}")
    if len(ra) != len(rb):
        sys.exit(f"{table}: {len(ra)} rows in {a}, {len(rb)} in {b}")
    for i, (x, y) in enumerate(zip(ra, rb)):
        diff = [(c, u, v) for c, u, v in zip(ca, x, y) if not same(u, v)]
        if diff:
            sys.exit(f"{table} row {i + 1}: {diff[:4]}")
print(f"equal: {a} and {b}")
PY
}
same_db "$WORK/array1.db" "$WORK/single1.db"
same_db "$WORK/array2.db" "$WORK/single1.db"
n=$(sqlite3 "$WORK/array1.db" "SELECT count(DISTINCT experimentid || '-' || seed || '-' || plannerid) FROM runs")
[ "$n" -eq $((RUNS * 4)) ] || fail "the database holds $n runs, expected $((RUNS * 4))"

say "ompl_benchmark_statistics on the log files"
ompl_benchmark_statistics -d "$WORK/ompl.db" "$WORK"/array1-logs/*.log >"$WORK/logs/ompl.out" 2>&1 ||
  { cat "$WORK/logs/ompl.out"; fail "ompl_benchmark_statistics failed"; }
if grep -qiE 'error|exception|traceback' "$WORK/logs/ompl.out"; then
  cat "$WORK/logs/ompl.out"; fail "ompl_benchmark_statistics reported an error"
fi
same_db "$WORK/ompl.db" "$WORK/array1.db" text

say "a missing and a duplicated shard are refused"
cp -r "$WORK/array1" "$WORK/broken"
rm -rf "$WORK/broken/shard-2-of-4"
set +e
msg=$("$BIN" sweep merge "$WORK/broken" --db "$WORK/broken.db" 2>&1); st=$?
set -e
[ $st -eq 2 ] && [[ $msg == *"shard 2/4 is missing"* ]] || fail "missing shard: status $st: $msg"
cp -r "$WORK/array1/shard-2-of-4" "$WORK/broken/"
"$BIN" sweep run --grid "$GRID" --out "$WORK/broken" --shard 1/2 --threads "$CPUS" >/dev/null
set +e
msg=$("$BIN" sweep merge "$WORK/broken" --db "$WORK/broken.db" 2>&1); st=$?
set -e
[ $st -eq 2 ] && [[ $msg == *"shard written twice"* ]] || fail "duplicated shard: status $st: $msg"
[ ! -e "$WORK/broken.db" ] || fail "a refused merge wrote a database"

say "a task killed midway, then the array resubmitted"
PER_SHARD=$((RUNS / TASKS))
# The kill must land between shard 0's first and last run; on a loaded machine it may come
# too late, and the array is then run again in a fresh directory (three tries).
for TRY in 1 2 3; do
  KILL=$WORK/killed$TRY
  JOB=$(sbatch --parsable --array=0-$((TASKS - 1)) --cpus-per-task=1 \
    --output="$WORK/tasks/killed$TRY-%a.out" \
    --export=ALL,SWEEP_GRID="$GRID",SWEEP_OUT="$KILL",ROADMAP_MONITOR="$BIN" \
    examples/slurm/sweep.sbatch)
  for _ in $(seq 3000); do
    [ "$(ls "$KILL/shard-0-of-4" 2>/dev/null | grep -c '^run-')" -ge 1 ] && break
    sleep 0.02
  done
  scancel --signal=KILL "${JOB}_0"
  for _ in $(seq 600); do
    [ -z "$(squeue -h -j "$JOB" 2>/dev/null)" ] && break
    sleep 0.2
  done
  DONE0=$(ls "$KILL/shard-0-of-4" | grep -c '^run-' || true)
  [ "$DONE0" -ge 1 ] && [ "$DONE0" -lt "$PER_SHARD" ] && break
  say "try $TRY: the kill came when shard 0 held $DONE0 of $PER_SHARD runs"
done
[ "$DONE0" -ge 1 ] && [ "$DONE0" -lt "$PER_SHARD" ] ||
  fail "the kill did not land midway: shard 0 holds $DONE0 of $PER_SHARD runs"
BEFORE=$(ls "$KILL"/shard-*-of-4 | grep -c '^run-' || true)
say "killed task 0 after $DONE0 of its $PER_SHARD runs; $BEFORE of $RUNS runs finished"
array "$KILL" >/dev/null
for i in $(seq 0 $((TASKS - 1))); do
  cp "$WORK/tasks/$(basename "$KILL")-$i.out" "$WORK/tasks/rerun-$i.out"
done
tasks_ran rerun
REDONE=$(cat "$WORK"/tasks/rerun-*.out | python3 -c "import json,sys; print(sum(json.loads(l)['recorded'] for l in sys.stdin if 'recorded' in l))")
[ "$REDONE" -eq $((RUNS - BEFORE)) ] || fail "the rerun recorded $REDONE runs, expected $((RUNS - BEFORE))"
merge "$KILL" >/dev/null
same_db "$KILL.db" "$WORK/single1.db"

python3 - "$A1" "$A2" "$S1" "$S2" "$RUNS" "$TASKS" "$CPUS" "$WORK" "$MERGE_ARRAY" "$W1" "$W2" <<'PY'
import glob, json, sys
a1, a2, s1, s2, runs, tasks, cpus, work, merge, w1, w2 = sys.argv[1:]
a1, a2, s1, s2, runs, w1, w2 = float(a1), float(a2), float(s1), float(s2), int(runs), float(w1), float(w2)
merge = json.loads(merge)
# Sharding's own cost per run: a task's wall time less the seconds of its runs.
def lines(path):
    return [json.loads(l) for l in open(path) if l.startswith("{")]
def cpu(path):
    return sum(l["cpu_s"] + l["sys_s"] for l in lines(path) if "cpu_s" in l)
task_s, run_s = 0.0, 0.0
for path in glob.glob(f"{work}/tasks/array1-*.out"):
    task_s += sum(l["seconds"] for l in lines(path) if "recorded" in l)
for path in glob.glob(f"{work}/array1/shard-*/run-*.json"):
    run_s += json.load(open(path))["seconds"]
print(json.dumps({
    "grid_runs": runs, "array_tasks": int(tasks), "node_cpus": int(cpus),
    "array_s": [a1, a2], "single_process_s": [s1, s2],
    "array_over_single": (a1 + a2) / (s1 + s2), "target": 1.25,
    "sbatch_wait_s": [w1, w2], "sbatch_wait_over_single": (w1 + w2) / (s1 + s2),
    "shard_overhead_s_per_run": (task_s - run_s) / runs,
    "merge_s": merge["seconds"], "merge_s_per_run": merge["seconds"] / runs,
    "array_cpu_s": [sum(cpu(p) for p in glob.glob(f"{work}/tasks/array{i}-*.out")) for i in (1, 2)],
    "single_process_cpu_s": [cpu(f"{work}/tasks/single{i}.out") for i in (1, 2)],
}))
PY
say "passed"
