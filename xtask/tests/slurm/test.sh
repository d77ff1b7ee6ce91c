#!/usr/bin/env bash
# The cluster path end to end on a real one-node SLURM (see cluster.sh):
# the shipped job script for a small sweep as an array, waited for and
# merged, compared byte for byte with a single-machine run; then one shard
# cancelled, the merge refusing the gap, the shard resubmitted as
# docs/sweep.md says, and the merge byte-identical again; then an inference
# as one job of two tasks (configs/slurm/infer.sh), its posterior byte for
# byte the single-machine one.
# Usage: test.sh SCRATCH_DIR XTASK_BINARY
set -euo pipefail
dir=$(realpath -m "$1")
bin=$2
here=$(cd "$(dirname "$0")" && pwd)
repo=$(cd "$here/../../.." && pwd)
mkdir -p "$dir"
cd "$dir"
"$here/cluster.sh" start "$dir/cluster"
trap '"$here/cluster.sh" stop "$dir/cluster"' EXIT
export SLURM_CONF="$dir/cluster/slurm.conf"

cat > s.toml <<TOML
name = "g"
pattern = "proctolin"
duration = 6.0
design = "grid"
[[parameter]]
path = "muscles.gm1.f_max"
values = [150.0, 170.0, 190.0, 210.0, 230.0, 250.0, 270.0, 290.0]
TOML
"$bin" sweep s.toml --out single > /dev/null

echo "== the whole array, waited for, merged"
SHARDS=4 THROTTLE=4 CPUS=1 WAIT=1 BIN="$bin" "$repo/configs/slurm/sweep.sh" s.toml arr
cmp arr/g.csv single/g.csv
echo "merged results are byte-identical to the single-machine run"

echo "== one shard cancelled, then resubmitted"
submitted=$(SHARDS=4 THROTTLE=1 CPUS=1 BIN="$bin" "$repo/configs/slurm/sweep.sh" s.toml arr2)
echo "$submitted"
job=$(sed -n 's/^shards: job \([0-9]*\).*/\1/p' <<< "$submitted")
scancel "${job}_3"
for _ in $(seq 600); do
    [[ -z "$(squeue -h -o %i)" ]] && break
    sleep 0.2
done
if [[ -n "$(squeue -h -o %i)" ]]; then
    echo "jobs still queued after 120 s:" >&2
    squeue >&2
    exit 1
fi
if [[ -e arr2/g.csv ]]; then
    echo "the merge ran although a shard was cancelled" >&2
    exit 1
fi
"$bin" sweep status s.toml --out arr2 | tee status.txt
grep -q "missing: 3, 7" status.txt
if "$bin" sweep merge arr2/g.shard-*-of-4.csv --sweep s.toml --out arr2/g.csv 2> merge.err; then
    echo "merge accepted a missing shard" >&2
    exit 1
fi
grep -q "2 of 8 runs are missing: 3, 7" merge.err
ARRAY=3 SHARDS=4 CPUS=1 WAIT=1 BIN="$bin" "$repo/configs/slurm/sweep.sh" s.toml arr2
cmp arr2/g.csv single/g.csv
echo "after resubmitting the cancelled shard: byte-identical again"

echo "== an inference as one job of two tasks (srun), against one machine"
sed -e 's/^particles = .*/particles = 40/' -e 's/^max_moves = .*/max_moves = 3/' \
    "$repo/configs/inverse/cut-and-grind.toml" > inf.toml
"$bin" infer inf.toml --out inf-single > /dev/null
TASKS=2 CPUS=1 WAIT=1 TIMEOUT=300 BIN="$bin" "$repo/configs/slurm/infer.sh" inf.toml inf-job
cmp inf-job/posterior.csv inf-single/posterior.csv
if [[ -e .inf-job.shards ]]; then
    echo "the shards' exchange folder was left behind" >&2
    exit 1
fi
grep -q "shard 1/2 done" inf-job.slurm/logs/*.out
echo "the two tasks' posterior is byte-identical to the single-machine run"
