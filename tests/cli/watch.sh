# paintbake bake --watch: a save (written, then renamed over the old file, as
# painters' tools save) re-bakes incrementally, and the result is byte for
# byte a fresh full bake; a broken image saved mid-watch prints its error,
# keeps the previous bake and keeps watching; a scene that names a new image
# watches it from then on; SIGINT while idle exits 0 with the bake complete;
# SIGTERM during a re-bake cancels it and leaves the last complete bake.
source "$(dirname "$0")/lib.sh"

D="$TMP/d"
(cd "$TMP" && "$PB" demo --fast --threads 2 --quiet d >/dev/null)
B="$D/bake"
S="$D/scene.json"
OPTS=(--max-res 32 --threads 2)
PID=
trap '[ -z "$PID" ] || kill -KILL "$PID" 2>/dev/null; rm -rf "$TMP"' EXIT

# wait_for FILE TEXT COUNT: until FILE has COUNT lines containing TEXT (at
# most 120 s: the machine may be busy).
wait_for() {
    local i
    for ((i = 0; i < 1200; i++)); do
        [ "$(grep -cF -- "$2" "$1" || true)" -ge "$3" ] && return 0
        sleep 0.1
    done
    echo "--- log:" >&2
    cat "$TMP/log" >&2
    echo "--- stderr:" >&2
    cat "$TMP/werr" >&2
    fail "no $3 lines with '$2' in $1 after 120 s"
}
# line N: summary line N of the watch.
line() {
    grep -F '] baked ' "$TMP/log" | sed -n "$1p"
}
# shaded_of LINE
shaded_of() {
    sed -n 's/.*(\([0-9]*\) shaded, .*/\1/p' <<<"$1"
}
# same_as_full: the bake equals a full bake of the scene as it is now (but
# for the depth-map cache, which only incremental bakes keep).
same_as_full() {
    rm -rf "$TMP/full"
    "$PB" bake "$S" -o "$TMP/full" "${OPTS[@]}" --quiet >/dev/null
    diff -r -x .depth-cache "$B" "$TMP/full" >/dev/null || fail "the watched bake differs from a full bake ($1)"
}
# complete: nothing of a bake left beside it.
complete() {
    [ -z "$(find "$D" -maxdepth 1 \( -name 'bake.tmp-*' -o -name 'bake.lock' \))" ] ||
        fail "a temporary directory or the lock is left beside the bake ($1)"
}
# save SOURCE TARGET: write a copy beside TARGET, then rename it over TARGET.
save() {
    cp "$1" "$(dirname "$2")/.saving.tmp"
    mv "$(dirname "$2")/.saving.tmp" "$2"
}

"$PB" bake "$S" -o "$B" --incremental "${OPTS[@]}" --watch >"$TMP/log" 2>"$TMP/werr" &
PID=$!
wait_for "$TMP/werr" "watching" 1
line 1 | grep -Eq '^\[[0-9]{2}:[0-9]{2}:[0-9]{2}\] baked 154 quads \(0 shaded, 154 reused, 0 holes\)' ||
    fail "first line: '$(line 1)'"

# One save, one re-bake of the quads that view's changed tiles reach.
cp "$D/paint/rest_left_Cs.png" "$TMP/left.png"
save "$D/paint/rest_back_Cs.png" "$D/paint/rest_front_Cs.png"
wait_for "$TMP/log" "] baked " 2
N=$(shaded_of "$(line 2)")
[ "$N" -gt 0 ] && [ "$N" -lt 154 ] || fail "second line: '$(line 2)'"
same_as_full "after a paint save"

# A broken image: the error, the previous bake intact, still watching.
printf 'not an image\n' >"$TMP/bad.png"
save "$TMP/bad.png" "$D/paint/rest_left_Cs.png"
wait_for "$TMP/werr" "re-bake failed" 1
contains "$TMP/werr" "rest_left_Cs.png: not a PNG, TIFF or OpenEXR image"
kill -0 "$PID" || fail "the watch ended after a failed re-bake"
diff -r -x .depth-cache "$B" "$TMP/full" >/dev/null || fail "a failed re-bake changed the bake"
complete "after a failed re-bake"
save "$TMP/left.png" "$D/paint/rest_left_Cs.png" # mended: the bake's own image again
wait_for "$TMP/log" "] baked " 3
expect_eq "shaded after the mend" "$(shaded_of "$(line 3)")" 0

# The scene names a new image: re-baked, and that image is watched.
cp "$D/paint/rest_right_Cs.png" "$D/paint/new_front.png"
sed 's#paint/rest_front_Cs.png#paint/new_front.png#' "$S" >"$TMP/scene.json"
save "$TMP/scene.json" "$S"
wait_for "$TMP/log" "] baked " 4
[ "$(shaded_of "$(line 4)")" -gt 0 ] || fail "fourth line: '$(line 4)'"
save "$D/paint/rest_top_Cs.png" "$D/paint/new_front.png"
wait_for "$TMP/log" "] baked " 5
same_as_full "after the scene changed"
expect_eq "summary lines" "$(grep -cF '] baked ' "$TMP/log")" 5

# Ctrl-C while idle: exit 0, the bake complete and current.
kill -INT "$PID"
status=0
wait "$PID" || status=$?
PID=
expect_eq "exit status after SIGINT" "$status" 0
complete "after SIGINT"
run 0 "$PB" status "$B" "$S"

# SIGTERM during a re-bake: cancelled, the last complete bake kept.  (If the
# re-bake finishes first, it is the complete bake left.)
cp -r "$B" "$TMP/before"
"$PB" bake "$S" -o "$B" --incremental "${OPTS[@]}" --watch >"$TMP/log" 2>"$TMP/werr" &
PID=$!
wait_for "$TMP/werr" "watching" 1
save "$D/paint/rest_bottom_Cs.png" "$D/paint/rest_back_Cs.png"
for ((i = 0; i < 600; i++)); do
    [ -n "$(find "$D" -maxdepth 1 -name 'bake.tmp-*')" ] && break
    [ "$(grep -cF '] baked ' "$TMP/log" || true)" -ge 2 ] && break
    sleep 0.02
done
kill -TERM "$PID"
status=0
wait "$PID" || status=$?
PID=
complete "after SIGTERM"
if [ "$status" = 143 ]; then
    diff -r "$B" "$TMP/before" >/dev/null || fail "a cancelled re-bake changed the bake"
else
    expect_eq "exit status after SIGTERM" "$status" 0
    same_as_full "a re-bake that finished before SIGTERM"
fi
echo ok
