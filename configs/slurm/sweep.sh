#!/usr/bin/env bash
# A gastric-mill sweep on a SLURM cluster: one job array of shards, then one
# merge job that starts only when every shard succeeded. Walk-through:
# docs/sweep.md ("On a cluster"). Run it on the login node, from anywhere:
#
#   configs/slurm/sweep.sh SWEEP.toml OUT_DIR          submit the shards and the merge
#   ARRAY=3,7 configs/slurm/sweep.sh SWEEP.toml OUT_DIR
#                                                      resubmit only shards 3 and 7
#                                                      (after they failed), then the merge
#
# Every setting is here, in one place (or the same name in the environment):
SHARDS=${SHARDS:-16}       # number of shards = array size: --array and --shard I/N both follow it
THROTTLE=${THROTTLE:-8}    # at most this many shards run at once (%THROTTLE)
CPUS=${CPUS:-2}            # CPUs per shard = the sweep's threads; at most a node's CPUs
TIME=${TIME:-01:00:00}     # wall-time limit per shard (a 60 s run takes ~15 ms on the Rosenbrock solver)
MEM=${MEM:-200M}           # memory per CPU (a shard needs ~15 MB)
PARTITION=${PARTITION:-}   # empty: the cluster's default partition
ARRAY=${ARRAY:-}           # empty: every shard, 0-(SHARDS-1); or a list of shard indices to resubmit
WAIT=${WAIT:-0}            # 1: return when the merge has ended, with its exit status (sbatch --wait)
BIN=${BIN:-}               # the gastric-mill binary; empty: build it once here
set -euo pipefail

if [[ $# -ne 2 ]]; then
    sed -n '2,10p' "$0" >&2
    exit 2
fi
sweep=$(realpath "$1")
out=$(realpath -m "$2")
repo=$(cd "$(dirname "$0")/../.." && pwd)
source "$repo/configs/slurm/common.sh"
mkdir -p "$out/logs" "$out/bin"
bin=$(install_binary "$repo" "$out/bin")

# Refuse what would pend forever or fail later: a sweep file with errors,
# more CPUs per shard than any node has.
"$bin" sweep status "$sweep" --out "$out" > /dev/null
check_cpus "$CPUS" "the shards"
name=$(sed -n 's/^name *= *"\(.*\)".*/\1/p' "$sweep" | head -1)
part=${PARTITION:+--partition=$PARTITION}

array=${ARRAY:-0-$((SHARDS - 1))}
shards=$(sbatch --parsable --job-name="sweep-$name" $part \
    --array="$array%$THROTTLE" --cpus-per-task="$CPUS" --time="$TIME" --mem-per-cpu="$MEM" \
    --requeue --open-mode=append --output="$out/logs/%x-%A_%a.out" --chdir="$out" \
    --wrap="exec '$bin' sweep '$sweep' --out '$out' --shard \$SLURM_ARRAY_TASK_ID/$SHARDS --threads $CPUS --resume")
shards=${shards%%;*}
merge_cmd="exec '$bin' sweep merge '$out/$name'.shard-*-of-$SHARDS.csv --sweep '$sweep' --out '$out/$name.csv'"
wait_flag=()
[[ "$WAIT" == 1 ]] && wait_flag=(--wait)
echo "shards: job $shards (array $array of $SHARDS, logs in $out/logs)"
echo "progress: $bin sweep status $sweep --out $out"
echo "if a shard fails: ARRAY=<its index> $0 $1 $2"
merge=$(sbatch --parsable "${wait_flag[@]}" --job-name="merge-$name" $part \
    --dependency="afterok:$shards" --kill-on-invalid-dep=yes --time=00:10:00 --mem-per-cpu="$MEM" \
    --output="$out/logs/%x-%j.out" --chdir="$out" --wrap="$merge_cmd")
echo "merge: job ${merge%%;*} (after every shard succeeded) -> $out/$name.csv"
