# `paintbake farm --slurm` on a real one-node Slurm cluster started for the
# test (scripts/slurm-local.sh, stopped on every exit): the 4-task farm bake
# is byte for byte the one-machine bake; a shard task cancelled mid-run
# (scancel) leaves no shard and no temporary directory, holds the merge
# back, and --retry-failed resubmits that task alone and a new merge, which
# then gives the same bytes.  Skipped (exit 77) without slurm-wlm and munge.
#   bash slurm.sh PAINTBAKE SCENE_DIR CASE SLURM_LOCAL_SH
source "$(dirname "$0")/lib.sh"
SLURM_LOCAL="$4"

for tool in munged slurmctld slurmd sbatch squeue scancel scontrol; do
    if ! command -v "$tool" >/dev/null 2>&1 && [ ! -x "/usr/sbin/$tool" ]; then
        echo "SKIP: $tool not found (scripts/install-deps.sh test installs slurm-wlm and munge)"
        exit 77
    fi
done

CLUSTER=$(bash "$SLURM_LOCAL" start) || fail "scripts/slurm-local.sh start failed"
trap 'bash "$SLURM_LOCAL" stop "$CLUSTER" >/dev/null 2>&1 || true; rm -rf "$TMP"' EXIT
# shellcheck disable=SC1091
source "$CLUSTER/env"

now() { date +%s.%N; }

# in_queue JOB: the job (or a task of the array) is still in the queue.
in_queue() {
    squeue --noheader --array --format=%F | grep -qx "$1"
}

# wait_gone JOB SECONDS
wait_gone() {
    local end=$((SECONDS + $2))
    while in_queue "$1"; do
        [ $SECONDS -lt $end ] || { squeue >&2; fail "job $1 still queued after $2 s"; }
        sleep 0.1
    done
}

# job_field JOB KEY: KEY=value of scontrol show job (kept 300 s after the
# end: MinJobAge).
job_field() {
    scontrol show job "$1" | tr ' ' '\n' | sed -n "s/^$2=//p" | head -1
}

# farm_ids: shard_job and merge_job of the farm's last line in $TMP/out.
farm_ids() {
    local last
    last=$(tail -1 "$TMP/out")
    SHARD_JOB=$(sed -n 's/^farm: shard_job=\([0-9]*\) merge_job=[0-9]*$/\1/p' <<<"$last")
    MERGE_JOB=$(sed -n 's/^farm: shard_job=[0-9]* merge_job=\([0-9]*\)$/\1/p' <<<"$last")
    [ -n "$SHARD_JOB" ] && [ -n "$MERGE_JOB" ] || fail "no job ids in: $last"
}

t0=$(now)
run 0 "$PB" bake "$SCENE" -o "$TMP/plain" --threads 2 --quiet
t_plain=$(awk -v a="$t0" -v b="$(now)" 'BEGIN { printf "%.2f", b - a }')

case "$CASE" in
bake)
    t0=$(now)
    run 0 "$PB" farm "$SCENE" -o "$TMP/result" --slurm --tasks 4
    farm_ids
    contains "$TMP/out" "merge   job $MERGE_JOB, once every shard succeeded (--dependency=afterok:$SHARD_JOB)"
    wait_gone "$MERGE_JOB" 300
    t_farm=$(awk -v a="$t0" -v b="$(now)" 'BEGIN { printf "%.2f", b - a }')
    expect_eq "merge job state" "$(job_field "$MERGE_JOB" JobState)" COMPLETED
    for i in 0 1 2 3; do
        expect_eq "task $i state" "$(job_field "${SHARD_JOB}_$i" JobState)" COMPLETED
    done
    same_bake "$TMP/plain" "$TMP/result"
    contains "$TMP/result.farm/logs/merge.log" "merged 4 shards: 154 quads"
    echo "farm: plain bake ${t_plain} s, 4-task farm bake (submit to merged) ${t_farm} s"
    ;;
cancel_retry)
    run 0 "$PB" farm "$SCENE" -o "$TMP/result" --slurm --tasks 4
    farm_ids
    # task 3 runs last (2 CPUs, one per task): cancel it once its bake has
    # made its temporary directory, i.e. mid-run
    end=$((SECONDS + 300))
    until compgen -G "$TMP/result.farm/shards/00003.tmp-*" >/dev/null; do
        [ ! -e "$TMP/result.farm/shards/00003" ] || fail "task 3 finished before it could be cancelled"
        [ $SECONDS -lt $end ] || fail "task 3 never started"
        sleep 0.02
    done
    scancel "${SHARD_JOB}_3"
    wait_gone "$SHARD_JOB" 120
    expect_eq "task 3 state" "$(job_field "${SHARD_JOB}_3" JobState)" CANCELLED
    [ ! -e "$TMP/result.farm/shards/00003" ] || fail "the cancelled shard is complete"
    ! compgen -G "$TMP/result.farm/shards/00003.tmp-*" >/dev/null ||
        fail "the cancelled shard left its temporary directory"
    for i in 0 1 2; do
        expect_eq "task $i state" "$(job_field "${SHARD_JOB}_$i" JobState)" COMPLETED
    done
    # the merge can never start: its dependency failed
    expect_eq "merge state" "$(job_field "$MERGE_JOB" JobState)" PENDING
    # slurmctld re-evaluates dependencies on its own schedule: until it has,
    # the reason still reads "Dependency"
    for _ in $(seq 60); do
        [ "$(job_field "$MERGE_JOB" Reason)" = DependencyNeverSatisfied ] && break
        sleep 0.5
    done
    expect_eq "merge reason" "$(job_field "$MERGE_JOB" Reason)" DependencyNeverSatisfied
    [ ! -e "$TMP/result" ] || fail "output written without shard 3"
    old_merge=$MERGE_JOB
    run 0 "$PB" farm "$SCENE" -o "$TMP/result" --slurm --retry-failed
    contains "$TMP/out" "resubmitted 1 failed shard task of 4 and the merge"
    farm_ids
    wait_gone "$MERGE_JOB" 300
    expect_eq "retried task state" "$(job_field "${SHARD_JOB}_3" JobState)" COMPLETED
    expect_eq "old merge state" "$(job_field "$old_merge" JobState)" CANCELLED
    expect_eq "new merge state" "$(job_field "$MERGE_JOB" JobState)" COMPLETED
    same_bake "$TMP/plain" "$TMP/result"
    # nothing left to retry
    run 0 "$PB" farm "$SCENE" -o "$TMP/result" --slurm --retry-failed
    contains "$TMP/out" "nothing to retry: the 4 shards are complete"
    ;;
*) fail "unknown case $CASE" ;;
esac
