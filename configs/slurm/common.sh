# What configs/slurm/sweep.sh and infer.sh share (sourced, not run).

# install_binary REPO DIR: the xtask binary ($BIN, or built once here from
# REPO) copied to DIR/xtask, so that the tasks neither compile in their
# allocation nor run whatever the tree holds when they start; prints its path.
install_binary() {
    local repo=$1 dir=$2 bin=${BIN:-}
    if [[ -z "$bin" ]]; then
        (cd "$repo" && cargo build --release --locked -p xtask) >&2
        bin="$repo/target/release/xtask"
    fi
    if [[ ! -x "$dir/xtask" ]] || ! cmp -s "$bin" "$dir/xtask"; then
        cp "$bin" "$dir/xtask.new" && mv "$dir/xtask.new" "$dir/xtask"
    fi
    echo "$dir/xtask"
}

# check_cpus CPUS WHAT: refuses more CPUs per task than the largest node of
# $PARTITION (or the cluster) has: such a job would pend forever.
check_cpus() {
    local max_cpus
    max_cpus=$(sinfo -h -o %c ${PARTITION:+-p "$PARTITION"} | tr -d '+' | sort -n | tail -1)
    if [[ -n "$max_cpus" && "$1" -gt "$max_cpus" ]]; then
        echo "CPUS=$1 but the largest node has $max_cpus CPUs: $2 would pend forever" >&2
        exit 1
    fi
}
