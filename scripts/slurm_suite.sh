#!/usr/bin/env bash
# A suite on a Slurm cluster: a job array of N shards, then one job that merges them
# (experiments/README.md, "On a cluster: shards and merge"; tests/cluster/slurm_test.sh runs it on
# a single-node Slurm and compares the merged summary with an unsharded run).
#
#   scripts/slurm_suite.sh SUITE.yaml DIR N [SUITE_OPTION...]
#
# Run it where you submit jobs (outside a job). It submits two jobs and prints their ids:
#
#   sbatch --array=1-N THIS_SCRIPT ...   task k (SLURM_ARRAY_TASK_ID) runs
#       softmpc suite SUITE.yaml --shard k/N --out DIR/shard-k --quiet [SUITE_OPTION...]
#   sbatch --dependency=afterok:ARRAY THIS_SCRIPT ...   once every task succeeded, runs
#       softmpc merge --out DIR/merged DIR/shard-1 ... DIR/shard-N
#
# DIR/merged is then exactly the directory `softmpc suite SUITE.yaml --out DIR/merged` writes
# (runs, summary.csv/md/html, plots). Each job's output is in DIR/logs/ (shard-K.out, merge.out).
# SUITE_OPTIONs are the suite's per-run overrides (--set KEY=VALUE, --plant TYPE, --duration S,
# --jobs N; not --out or --shard). DIR must be on a filesystem every node sees, and must not hold
# shards or a merged suite already. A shard whose runs ended with a plant failure (softmpc's exit
# status 3) counts as done, so the merge runs; the merge job then exits with 3, naming the runs.
# If a task fails otherwise, the merge job never runs (squeue shows DependencyNeverSatisfied):
# scancel it, fix the cause and submit again into a fresh DIR.
#
# Environment:
#   SOFTMPC   the program (default: softmpc on PATH, else this checkout's build/bin/softmpc),
#             resolved to an absolute path when submitting
#   SBATCH_*  sbatch's own variables for your cluster, e.g. SBATCH_PARTITION, SBATCH_ACCOUNT,
#             SBATCH_TIMELIMIT; they apply to both jobs
# Inside the jobs SOFTMPC_SLURM_ROLE (shard or merge) says what to run; a task started by hand
# with `sbatch --array=1-N scripts/slurm_suite.sh SUITE.yaml DIR N` runs its shard.
set -euo pipefail

usage() {
  echo "usage: scripts/slurm_suite.sh SUITE.yaml DIR N [SUITE_OPTION...]" >&2
  exit 2
}
[ $# -ge 3 ] || usage
suite=$1 dir=$2 n=$3
shift 3
if ! [[ $n =~ ^[1-9][0-9]*$ ]]; then
  echo "slurm_suite: N must be a positive integer, not '$n'" >&2
  exit 2
fi
for a in "$@"; do
  case $a in
    --out | --out=* | -o | --shard | --shard=*)
      echo "slurm_suite: '$a' is set by this script (DIR/shard-K, K/N)" >&2
      exit 2
      ;;
  esac
done

role=${SOFTMPC_SLURM_ROLE:-}
if [ -z "$role" ] && [ -n "${SLURM_ARRAY_TASK_ID:-}" ]; then role=shard; fi

case ${role:-submit} in
  shard)
    k=${SLURM_ARRAY_TASK_ID:?slurm_suite: a shard runs as a task of a job array}
    status=0
    "${SOFTMPC:-softmpc}" suite "$suite" --shard "$k/$n" --out "$dir/shard-$k" --quiet "$@" ||
      status=$?
    if [ "$status" -eq 3 ]; then
      echo "slurm_suite: shard $k/$n written with plant failures (the merge names them)" >&2
      status=0
    fi
    exit "$status"
    ;;
  merge)
    shards=()
    for ((k = 1; k <= n; k++)); do shards+=("$dir/shard-$k"); done
    exec "${SOFTMPC:-softmpc}" merge --out "$dir/merged" "${shards[@]}"
    ;;
  submit) ;;
  *)
    echo "slurm_suite: unknown SOFTMPC_SLURM_ROLE '$role' (shard or merge)" >&2
    exit 2
    ;;
esac

# Submitting: absolute paths, so the jobs find everything whatever directory they start in.
if ! command -v sbatch >/dev/null; then
  echo "slurm_suite: no sbatch here; run this where Slurm jobs are submitted" >&2
  exit 2
fi
if [ -z "${SOFTMPC:-}" ]; then
  if command -v softmpc >/dev/null; then
    SOFTMPC=$(command -v softmpc)
  else
    SOFTMPC="$(cd "$(dirname "$0")/.." && pwd)/build/bin/softmpc"
  fi
fi
if ! [ -x "$SOFTMPC" ] && ! SOFTMPC=$(command -v "$SOFTMPC"); then
  echo "slurm_suite: no softmpc program (set SOFTMPC, or put softmpc on PATH)" >&2
  exit 2
fi
SOFTMPC=$(realpath "$SOFTMPC")
export SOFTMPC
# A suite file given by path is made absolute; anything else is left to softmpc (installed files).
if [ -f "$suite" ]; then suite=$(realpath "$suite"); fi
mkdir -p "$dir/logs"
dir=$(realpath "$dir")
if [ -e "$dir/merged" ] || compgen -G "$dir/shard-*" >/dev/null; then
  echo "slurm_suite: $dir already holds shards or a merged suite; use a fresh DIR" >&2
  exit 2
fi

script=$(realpath "$0")
array=$(sbatch --parsable --job-name=softmpc-shards --array="1-$n" \
  --output="$dir/logs/shard-%a.out" --export=ALL,SOFTMPC_SLURM_ROLE=shard \
  "$script" "$suite" "$dir" "$n" "$@")
array=${array%%;*}
merge=$(sbatch --parsable --job-name=softmpc-merge --dependency="afterok:$array" \
  --output="$dir/logs/merge.out" --export=ALL,SOFTMPC_SLURM_ROLE=merge \
  "$script" "$suite" "$dir" "$n")
merge=${merge%%;*}
echo "shards: job $array (array 1-$n, logs in $dir/logs)"
echo "merge: job $merge (after every shard succeeded; writes $dir/merged)"
