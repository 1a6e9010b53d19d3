#!/usr/bin/env bash
# The cluster path of experiments/README.md ("On a cluster: shards and merge") against a real
# Slurm: brings up a single-node Slurm on this machine (its own munged, slurmctld and slurmd, all
# state in a scratch directory, free ports), submits scripts/slurm_suite.sh for
# tests/cluster/cluster_suite.yaml in 3 shards, waits for the array and the merge job, runs the
# same suite unsharded, and compares the two: the same runs, summary.csv equal row by row and
# every run's log.csv equal, solve times aside (solve_ms*, overruns: wall clock).
#
#   slurm_test.sh SOURCE_DIR SOFTMPC
#
# Exits 77 (CTest's SKIP_RETURN_CODE), saying why, when not root, when Slurm or munge is not
# installed (Debian: slurm-wlm, munge; scripts/setup.sh installs them), or when the daemons do not
# start or the node does not come up idle within a timeout. Stops the daemons it started (by
# their process ids) and removes its scratch directory whatever happens.
set -euo pipefail
src=$(realpath "$1")
softmpc=$(realpath "$2")
suite=$src/tests/cluster/cluster_suite.yaml
shards=3
duration=1.5
SKIP=77
PATH=$PATH:/usr/sbin:/sbin

skip() {
  echo "SKIP: $*"
  exit "$SKIP"
}
fail() {
  echo "FAIL: $*"
  exit 1
}

[ "$(id -u)" -eq 0 ] || skip "not root (munged, slurmctld and slurmd are started as root)"
for c in munged munge unmunge slurmctld slurmd sbatch squeue sinfo scontrol scancel; do
  command -v "$c" >/dev/null ||
    skip "$c is not installed (Debian: apt-get install slurm-wlm munge; scripts/setup.sh does)"
done
command -v /usr/bin/python3 >/dev/null || skip "no /usr/bin/python3 to compare the summaries"

# Nothing of an enclosing Slurm job (a CI job in Slurm) reaches ours: our own cluster's config.
for v in $(compgen -v | grep -E '^(SLURM_|SBATCH_|SALLOC_|SRUN_|SOFTMPC_SLURM_)' || true); do
  unset "$v"
done

tmp=$(mktemp -d /tmp/softmpc-slurm.XXXXXX)
chmod 711 "$tmp"  # munged wants its socket's directory searchable by all
munged_pid='' ctld_pid='' slurmd_pid='' jobs=''

stop() {  # stop PID: SIGTERM, then SIGKILL after 15 s
  local pid=$1 i
  [ -n "$pid" ] || return 0
  kill "$pid" 2>/dev/null || return 0
  for ((i = 0; i < 150; i++)); do
    kill -0 "$pid" 2>/dev/null || break
    sleep 0.1
  done
  kill -9 "$pid" 2>/dev/null || true
  wait "$pid" 2>/dev/null || true
}
cleanup() {
  set +e
  if [ -n "$jobs" ] && [ -n "$ctld_pid" ]; then
    # shellcheck disable=SC2086  # the job ids, one argument each
    scancel ${jobs//,/ } 2>/dev/null
    for ((i = 0; i < 100; i++)); do
      [ -z "$(squeue -h -j "$jobs" -o %i 2>/dev/null)" ] && break
      sleep 0.2
    done
  fi
  stop "$slurmd_pid"
  stop "$ctld_pid"
  stop "$munged_pid"
  rm -rf "$tmp"
}
trap cleanup EXIT
trap 'exit 1' INT TERM HUP

show_logs() {
  local f
  for f in "$@"; do
    [ -f "$f" ] || continue
    echo "--- ${f#"$tmp"/}"
    tail -n 25 "$f"
  done
}

# munged: a private key, socket, pid, seed and log file; the system's munge is not touched.
mkdir -m 711 "$tmp/munge"
key=$tmp/munge/munge.key
dd if=/dev/urandom of="$key" bs=1024 count=1 status=none
chmod 400 "$key"
socket=$tmp/munge/socket
munged -F --socket="$socket" --key-file="$key" --pid-file="$tmp/munge/munged.pid" \
  --seed-file="$tmp/munge/munged.seed" --log-file="$tmp/munge/munged.log" \
  >"$tmp/munge/munged.out" 2>&1 &
munged_pid=$!
for ((i = 0; ; i++)); do
  munge -S "$socket" -n </dev/null 2>/dev/null | unmunge -S "$socket" >/dev/null 2>&1 && break
  if ! kill -0 "$munged_pid" 2>/dev/null || [ "$i" -ge 100 ]; then
    show_logs "$tmp/munge/munged.out" "$tmp/munge/munged.log"
    skip "munged did not start within 10 s"
  fi
  sleep 0.1
done

# Two free TCP ports (nothing answers on them) for slurmctld and slurmd.
free_port() {
  local p
  while :; do
    p=$((20000 + RANDOM % 40000))
    [ "$p" != "${1:-}" ] || continue
    (exec 3<>"/dev/tcp/127.0.0.1/$p") 2>/dev/null || break
  done
  echo "$p"
}
ctld_port=$(free_port)
slurmd_port=$(free_port "$ctld_port")

node=$(hostname -s)
mkdir -p "$tmp/slurm/state" "$tmp/slurm/spool"
conf=$tmp/slurm/slurm.conf
cat >"$conf" <<EOF
# A single-node Slurm for tests/cluster/slurm_test.sh: no accounting, no cgroups.
ClusterName=softmpc-test
SlurmctldHost=$node(127.0.0.1)
SlurmctldPort=$ctld_port
SlurmdPort=$slurmd_port
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$socket
SlurmUser=root
SlurmdUser=root
StateSaveLocation=$tmp/slurm/state
SlurmdSpoolDir=$tmp/slurm/spool
SlurmctldPidFile=$tmp/slurm/slurmctld.pid
SlurmdPidFile=$tmp/slurm/slurmd.pid
SlurmctldLogFile=$tmp/slurm/slurmctld.log
SlurmdLogFile=$tmp/slurm/slurmd.log
SlurmctldDebug=info
SlurmdDebug=info
SlurmdParameters=config_overrides
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SchedulerType=sched/builtin
DependencyParameters=kill_invalid_depend
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
MpiDefault=none
SwitchType=switch/none
MailProg=/bin/true
ReturnToService=2
MinJobAge=600
NodeName=$node NodeAddr=127.0.0.1 CPUs=2 State=UNKNOWN
PartitionName=test Nodes=$node Default=YES MaxTime=INFINITE State=UP
EOF
export SLURM_CONF=$conf

slurmctld -D -f "$conf" >"$tmp/slurm/slurmctld.out" 2>&1 &
ctld_pid=$!
slurmd -D -f "$conf" -N "$node" >"$tmp/slurm/slurmd.out" 2>&1 &
slurmd_pid=$!
state=''
for ((i = 0; ; i++)); do
  state=$(sinfo -h -n "$node" -o %t 2>/dev/null || true)
  [ "$state" = idle ] && break
  if ! kill -0 "$ctld_pid" 2>/dev/null || ! kill -0 "$slurmd_pid" 2>/dev/null || [ "$i" -ge 60 ]; then
    show_logs "$tmp/slurm/slurmctld.out" "$tmp/slurm/slurmd.out"
    skip "single-node Slurm did not come up within 60 s (node $node: '${state:-no answer}')"
  fi
  sleep 1
done
echo "slurm: node $node idle (slurmctld port $ctld_port, slurmd port $slurmd_port)"

# The documented submission, exactly: scripts/slurm_suite.sh SUITE DIR N [SUITE_OPTION...].
work=$tmp/work
mkdir "$work"
cluster=$work/cluster
start=$SECONDS
submitted=$(cd "$work" && SOFTMPC=$softmpc "$src/scripts/slurm_suite.sh" "$suite" "$cluster" \
  "$shards" --duration "$duration" 2>&1) || fail "scripts/slurm_suite.sh did not submit: $submitted"
echo "$submitted"
array=$(sed -n 's/^shards: job \([0-9][0-9]*\) .*/\1/p' <<<"$submitted")
merge=$(sed -n 's/^merge: job \([0-9][0-9]*\) .*/\1/p' <<<"$submitted")
if [ -z "$array" ] || [ -z "$merge" ]; then fail "no job ids in the script's output"; fi
jobs=$array,$merge

# Meanwhile the same suite, unsharded, on this machine.
"$softmpc" suite "$suite" --out "$work/full" --duration "$duration" --quiet >/dev/null ||
  fail "the unsharded suite failed"

# Wait until neither job is pending or running, or the merge waits for shards that failed
# (DependencyNeverSatisfied; kill_invalid_depend may cancel it first), at most 5 minutes.
for ((i = 0; ; i++)); do
  queued=$(squeue -h -j "$jobs" -o '%i %T %r' 2>/dev/null) || queued='(squeue failed)'
  [ -z "$queued" ] && break
  if grep -q DependencyNeverSatisfied <<<"$queued"; then
    echo "$queued"
    break
  fi
  if [ "$i" -ge 300 ]; then
    echo "$queued"
    show_logs "$cluster"/logs/*.out "$tmp/slurm/slurmctld.log"
    fail "the jobs did not finish within 300 s"
  fi
  sleep 1
done
echo "slurm: waited $((SECONDS - start)) s for the array and the merge job"

# Every task of the array and the merge job: COMPLETED with exit code 0.
states=$(for j in "$array" "$merge"; do scontrol -o show job "$j"; done | awk '{
  for (i = 1; i <= NF; i++) { split($i, kv, "="); f[kv[1]] = substr($i, length(kv[1]) + 2) }
  print f["JobId"], f["JobName"], f["ArrayTaskId"] == "" ? "-" : f["ArrayTaskId"], f["JobState"],
        f["ExitCode"]; delete f }')
echo "$states"
tasks=$(grep -c '^[0-9]* softmpc-shards [0-9]* COMPLETED 0:0$' <<<"$states" || true)
merged=$(grep -c '^[0-9]* softmpc-merge - COMPLETED 0:0$' <<<"$states" || true)
if [ "$tasks" != "$shards" ] || [ "$merged" != 1 ]; then
  show_logs "$cluster"/logs/*.out
  fail "expected $shards completed shard tasks and a completed merge job"
fi
for ((k = 1; k <= shards; k++)); do
  [ -f "$cluster/shard-$k/suite.json" ] || fail "no shard $k in $cluster/shard-$k"
done

/usr/bin/python3 - "$cluster/merged" "$work/full" <<'EOF' || fail "the merged suite differs from the unsharded one"
import csv, os, sys

merged, full = sys.argv[1:]
# Wall-clock columns: the measured solve times and the solves longer than the control period.
TIMING = {"solve_ms_p50", "solve_ms_p99", "solve_ms_max", "overruns", "solve_ms"}

def rows(path):
    with open(path, newline="") as f:
        return list(csv.reader(f))

def compare(name, a, b):
    ra, rb = rows(a), rows(b)
    if not ra or ra[0] != rb[0]:
        sys.exit(f"{name}: headers differ:\n  {ra[:1]}\n  {rb[:1]}")
    if len(ra) != len(rb):
        sys.exit(f"{name}: {len(ra) - 1} rows merged, {len(rb) - 1} unsharded")
    keep = [i for i, c in enumerate(ra[0]) if c not in TIMING]
    for n, (x, y) in enumerate(zip(ra[1:], rb[1:]), start=2):
        for i in keep:
            if x[i] != y[i]:
                sys.exit(f"{name} line {n}, column {ra[0][i]}: merged {x[i]!r}, unsharded {y[i]!r}")
    return len(ra) - 1

runs_m = sorted(os.listdir(os.path.join(merged, "runs")))
runs_f = sorted(os.listdir(os.path.join(full, "runs")))
if runs_m != runs_f:
    sys.exit(f"runs differ: merged {runs_m}, unsharded {runs_f}")
n = compare("summary.csv", os.path.join(merged, "summary.csv"), os.path.join(full, "summary.csv"))
if n != len(runs_f):
    sys.exit(f"summary.csv: {n} rows for {len(runs_f)} runs")
for run in runs_f:
    compare(f"runs/{run}/log.csv", os.path.join(merged, "runs", run, "log.csv"),
            os.path.join(full, "runs", run, "log.csv"))
print(f"merged = unsharded: {len(runs_f)} runs, summary.csv and every log.csv (solve times aside)")
EOF
echo "PASS"
