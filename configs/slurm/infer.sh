#!/usr/bin/env bash
# A gastric-mill inference on a SLURM cluster: one job of TASKS tasks that
# start together (srun), each running the same seeded method and simulating
# every TASKS-th point of each batch, exchanging results through a folder
# beside OUT_DIR that every node sees; task 0 writes the checkpoints and the
# results, the same files a single machine writes. Walk-through:
# docs/inverse.md ("On a cluster"). Run it on the login node, from anywhere:
#
#   configs/slurm/infer.sh INFER.toml OUT_DIR    submit; submit the same again to resume
#                                                after a time limit or a failed task
#
# Every setting is here, in one place (or the same name in the environment):
TASKS=${TASKS:-8}          # processes = --shard I/N's N; all run at once, so TASKS x CPUS CPUs must be free together
CPUS=${CPUS:-2}            # CPUs per task = its threads; at most a node's CPUs
TIME=${TIME:-04:00:00}     # wall-time limit of the job (a 60 s run takes ~40 ms of a core on the Rosenbrock solver)
MEM=${MEM:-200M}           # memory per CPU (a task needs ~30 MB)
TIMEOUT=${TIMEOUT:-3600}   # s a task waits for another's results before it stops (--shard-timeout)
PARTITION=${PARTITION:-}   # empty: the cluster's default partition
WAIT=${WAIT:-0}            # 1: return when the job has ended, with its exit status (sbatch --wait)
BIN=${BIN:-}               # the gastric-mill binary; empty: build it once here
set -euo pipefail

if [[ $# -ne 2 ]]; then
    sed -n '2,11p' "$0" >&2
    exit 2
fi
config=$(realpath "$1")
out=$(realpath -m "$2")
repo=$(cd "$(dirname "$0")/../.." && pwd)
source "$repo/configs/slurm/common.sh"
# The job's own files beside the output folder, which only the inference writes.
work="$out.slurm"
mkdir -p "$work/logs" "$work/bin"
bin=$(install_binary "$repo" "$work/bin")
check_cpus "$CPUS" "the job"
name=$(sed -n 's/^name *= *"\(.*\)".*/\1/p' "$config" | head -1)
part=${PARTITION:+--partition=$PARTITION}

# One task's command: its share, its threads.
cat > "$work/task.sh" <<TASK
#!/usr/bin/env bash
export RAYON_NUM_THREADS=\${SLURM_CPUS_PER_TASK:-1}
exec '$bin' infer '$config' --out '$out' --shard "\$SLURM_PROCID/\$SLURM_NTASKS" --shard-timeout $TIMEOUT
TASK
chmod +x "$work/task.sh"

wait_flag=()
[[ "$WAIT" == 1 ]] && wait_flag=(--wait)
job=$(sbatch --parsable "${wait_flag[@]}" --job-name="infer-$name" $part \
    --ntasks="$TASKS" --cpus-per-task="$CPUS" --time="$TIME" --mem-per-cpu="$MEM" \
    --open-mode=append --output="$work/logs/%x-%j.out" --chdir="$work" \
    --wrap="srun --kill-on-bad-exit=1 '$work/task.sh'")
echo "inference: job ${job%%;*} ($TASKS tasks of $CPUS CPUs, logs in $work/logs) -> $out"
echo "if it stops (time limit, a failed task): run the same command again; it resumes from the checkpoint"
