#!/usr/bin/env bash
# A campaign on a real Slurm equals the same campaign run here (CI
# runs it after the tests):
#   1. starts a one-node cluster (scripts/slurm-cluster.sh; stopped on any exit),
#   2. `cosim campaign slurm SPEC --shards 4 --submit`, then waits for the array job and the
#      merge job (squeue and the output files; no accounting),
#   3. runs the same SPEC here unsharded and merges it,
#   4. compares the merged rows.csv, campaign.json and campaign.csv byte for byte (cmp).
# Exit status 0 when they are equal; 1 on any difference or failure (what failed is printed,
# with the jobs' logs).
#
# It builds nothing: target/release/cosim (with plant, guidance, monitor beside it) must be
# built. Settings (environment):
#   SPEC       the campaign spec (default scenarios/campaigns/slurm-check.toml: 8 flights, linear,
#              lockstep)
#   COSIM      the cosim that writes and submits the scripts (default target/release/cosim)
#   JOB_BIN    the `cosim` the jobs and the local run call for `campaign` and `campaign
#              merge` (default COSIM)
#   SHARDS     shards (default 4)
#   TIMEOUT_S  longest wait for the two jobs, s (default 900)
#   KEEP       a folder to copy the Slurm run and the local run into before the temporary
#              folder is removed (default: nothing kept)
set -euo pipefail

root=$(cd "$(dirname "$0")/.." && pwd)
target=${CARGO_TARGET_DIR:-$root/target}
SPEC=${SPEC:-$root/scenarios/campaigns/slurm-check.toml}
COSIM=${COSIM:-$target/release/cosim}
JOB_BIN=${JOB_BIN:-$COSIM}
SHARDS=${SHARDS:-4}
TIMEOUT_S=${TIMEOUT_S:-900}

fail() {
    echo "slurm-campaign-check: FAILED: $*" >&2
    exit 1
}

[ -x "$COSIM" ] || fail "$COSIM is missing: build it first (cargo build --release -p cosim -p plant -p guidance -p monitor)"
[ -x "$JOB_BIN" ] || fail "JOB_BIN $JOB_BIN is not an executable"
[ -f "$SPEC" ] || fail "SPEC $SPEC does not exist"

work=$(mktemp -d /tmp/pmpc-slurm-check.XXXXXX)
export SLURM_CLUSTER_STATE=$work/cluster.state
cleanup() {
    local rc=$?
    "$root/scripts/slurm-cluster.sh" stop || rc=1
    if [ -n "${KEEP:-}" ]; then
        mkdir -p "$KEEP" && cp -r "$work/slurm-run" "$work/local" "$KEEP"/ 2>/dev/null || true
    fi
    rm -rf -- "$work"
    exit "$rc"
}
trap cleanup EXIT
trap 'exit 130' INT TERM

"$root/scripts/slurm-cluster.sh" start
eval "$("$root/scripts/slurm-cluster.sh" env)"
# A job array task's variables in this shell would shard the local run.
unset SLURM_ARRAY_TASK_ID SLURM_ARRAY_TASK_COUNT JOB_COMPLETION_INDEX

run=$work/slurm-run
echo "== cosim campaign slurm $SPEC --shards $SHARDS --submit"
"$COSIM" campaign slurm "$SPEC" --shards "$SHARDS" --out "$run" --submit \
    --cpus-per-task 1 --time 00:30:00 --cosim-bin "$JOB_BIN"
array=$(sed -n 's/^array=//p' "$run/slurm/jobs")
merge=$(sed -n 's/^merge=//p' "$run/slurm/jobs")
[ -n "$array" ] && [ -n "$merge" ] || fail "no job ids in $run/slurm/jobs"

show_logs() {
    local f
    for f in "$run"/logs/*; do
        [ -f "$f" ] || continue
        echo "--- $f" >&2
        tail -n 30 "$f" >&2
    done
}

# The merge job's state, or `gone` once squeue has forgotten it (MinJobAge).
merge_state() {
    local s
    s=$(squeue -h -t all -j "$merge" -o '%T' 2>/dev/null || true)
    echo "${s:-gone}"
}

echo "== waiting for array job $array and merge job $merge (at most $TIMEOUT_S s)"
start=$SECONDS
while :; do
    state=$(merge_state)
    case "$state" in
    COMPLETED) break ;;
    gone)
        [ -f "$run/merged/campaign.json" ] && break
        show_logs
        fail "merge job $merge is gone from squeue and $run/merged/campaign.json is missing"
        ;;
    PENDING | RUNNING | CONFIGURING | COMPLETING) ;;
    *)
        squeue -h -t all -j "$array,$merge" -o '%i %T %r' >&2 || true
        show_logs
        fail "merge job $merge ended $state (an array task failed, or the merge did)"
        ;;
    esac
    if ((SECONDS - start > TIMEOUT_S)); then
        squeue -h -t all -o '%i %T %r' >&2 || true
        show_logs
        fail "the jobs did not finish within $TIMEOUT_S s (TIMEOUT_S)"
    fi
    sleep 1
done
echo "== the jobs are done after $((SECONDS - start)) s"

echo "== the same campaign here, unsharded"
local_dir=$work/local
local_start=$SECONDS
"$JOB_BIN" campaign "$SPEC" --out "$local_dir/shard"
echo "== the local run took $((SECONDS - local_start)) s"
"$JOB_BIN" campaign merge "$local_dir/shard" --out "$local_dir/merged"

status=0
for f in rows.csv campaign.json campaign.csv; do
    [ -f "$run/merged/$f" ] || fail "the Slurm run wrote no merged/$f"
    if cmp "$local_dir/merged/$f" "$run/merged/$f"; then
        echo "== $f: the Slurm run ($SHARDS shards) equals the local run"
    else
        diff "$local_dir/merged/$f" "$run/merged/$f" | head -n 20 >&2 || true
        status=1
    fi
done
[ "$status" = 0 ] || fail "the merged results differ"
echo "slurm-campaign-check: OK"
