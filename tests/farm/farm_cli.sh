# `paintbake farm` without a cluster: --dry-run prints the two batch scripts
# with every option in place and writes nothing; the scripts run by plain
# bash, as another farm manager would run them, give the one-machine bake;
# and bad usage or a work directory in use is refused before anything is
# submitted.
#   bash farm_cli.sh PAINTBAKE SCENE_DIR CASE
source "$(dirname "$0")/lib.sh"

case "$CASE" in
dry_run)
    run 0 "$PB" farm "$SCENE" -o "$TMP/result" --slurm --tasks 3 --partition p1 --time 00:10:00 \
        --cpus-per-task 2 --layout perquad --max-res 16 --dry-run
    for want in "#SBATCH --array=0-2" "#SBATCH --partition=p1" "#SBATCH --time=00:10:00" \
        "#SBATCH --cpus-per-task=2" "#SBATCH --chdir=$TMP/result.farm" \
        "#SBATCH --output=logs/shard-%a.log" "#SBATCH --output=logs/merge.log" \
        "bake '$SCENE' -o \"shards/\$(printf '%05d' \"\$task\")\" --shard \"\$task/3\"" \
        "'--layout' 'perquad' '--max-res' '16'" \
        "merge shards/[0-9][0-9][0-9][0-9][0-9] -o '$TMP/result'" \
        "sbatch --parsable $TMP/result.farm/shard.sbatch" \
        "sbatch --parsable --dependency=afterok:<shard job> $TMP/result.farm/merge.sbatch"; do
        contains "$TMP/out" "$want"
    done
    [ ! -e "$TMP/result.farm" ] && [ ! -e "$TMP/result" ] || fail "--dry-run wrote files"
    ;;
scripts_without_slurm)
    # the scripts of a dry run, each task run by bash in the work directory
    run 0 "$PB" farm "$SCENE" -o "$TMP/result" --slurm --tasks 3 --dry-run
    mkdir -p "$TMP/result.farm"
    awk '/^==> .*\.sbatch <==$/ { f = $2; next } /^==> would run <==$/ { f = "" }
         f { print > f }' "$TMP/out"
    for i in 0 1 2; do
        (cd "$TMP/result.farm" && SLURM_ARRAY_TASK_ID=$i bash shard.sbatch) >"$TMP/task$i" 2>&1 ||
            { cat "$TMP/task$i" >&2; fail "task $i failed"; }
    done
    (cd "$TMP/result.farm" && bash merge.sbatch) >"$TMP/merge" 2>&1 || { cat "$TMP/merge" >&2; fail "merge failed"; }
    contains "$TMP/merge" "merged 3 shards: 154 quads"
    run 0 "$PB" bake "$SCENE" -o "$TMP/plain" --quiet
    same_bake "$TMP/plain" "$TMP/result"
    ;;
usage_errors)
    run 2 "$PB" farm "$SCENE" -o "$TMP/result"
    contains "$TMP/err" "choose the farm: --slurm"
    run 2 "$PB" farm "$SCENE" -o "$TMP/result" --slurm --tasks 0
    contains "$TMP/err" "--tasks: '0' is out of range"
    run 2 "$PB" farm "$SCENE" --slurm
    contains "$TMP/err" "-o OUT is required"
    run 2 "$PB" farm "$SCENE" -o "$TMP/result" --slurm --format exr --data uint8
    contains "$TMP/err" "OpenEXR has no 8- or 16-bit integer channels"
    run 1 "$PB" farm "$TMP/nothere.json" -o "$TMP/result" --slurm
    contains "$TMP/err" "nothere.json"
    run 1 "$PB" farm "$SCENE" -o "$TMP/result" --slurm --work "$TMP/with space"
    contains "$TMP/err" "which #SBATCH lines cannot carry"
    mkdir "$TMP/user" && echo keep >"$TMP/user/notes.txt"
    run 1 "$PB" farm "$SCENE" -o "$TMP/user" --slurm
    contains "$TMP/err" "is not empty and is not a previous bake"
    mkdir "$TMP/result.farm" && echo "tasks 4" >"$TMP/result.farm/jobs.txt"
    run 1 "$PB" farm "$SCENE" -o "$TMP/result" --slurm
    contains "$TMP/err" "holds an earlier farm bake (jobs.txt): --retry-failed"
    run 1 "$PB" farm "$SCENE" -o "$TMP/other" --slurm --retry-failed
    contains "$TMP/err" "--retry-failed needs the work directory of an earlier 'paintbake farm'"
    run 2 "$PB" bake "$SCENE" -o "$TMP/s" --shard 4/4
    contains "$TMP/err" "--shard: '4/4' is not I/N with 0 <= I < N"
    run 2 "$PB" bake "$SCENE" -o "$TMP/s" --shard 1
    run 2 "$PB" merge -o "$TMP/m"
    contains "$TMP/err" "no shard given"
    [ ! -e "$TMP/result" ] && [ ! -e "$TMP/s" ] && [ ! -e "$TMP/m" ] || fail "a refused command wrote files"
    ;;
*) fail "unknown case $CASE" ;;
esac
