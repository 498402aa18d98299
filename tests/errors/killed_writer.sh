#!/usr/bin/env bash
# hardening.killed_*_leaves_no_temporary: a CLI run killed (SIGKILL) while it
# writes its output file leaves the target as it was and only the atomic-file
# protocol's own temporary (".NAME.pbtmp-PID-..."), no other debris (such as
# OpenEXR's "NAME.tmpPID.0" of a library writing on its own), and the next
# run writing the same target removes that temporary, whose process is gone
# (src/core/atomic_file.c).  The kill comes at the first write to the
# temporary (kill_on_write.c), the middle of the output's write.
#   killed_writer.sh PAINTBAKE KILL_ON_WRITE_SO INPUTS CASE
# CASE: render_exr (`render -o x.exr`), render_png, sample (`sample -o`).
set -uo pipefail
PB="$1" SHIM="$2" INPUTS="$3" CASE="$4"
work="$(mktemp -d "${TMPDIR:-/tmp}/pb-killed.XXXXXX")"
trap 'rm -rf "$work"' EXIT
cp -R "$INPUTS"/. "$work"
cd "$work" || exit 1
case "$CASE" in
render_exr | render_png)
    target="out/x.${CASE#render_}"
    cmd=(render scene/good.json --subdiv plane --var Cs --live --view front --width 64
         --height 64 -o "$target")
    ;;
sample)
    "$PB" bake scene/good.json -o killbake --quiet >/dev/null || exit 1
    target="out/x.txt"
    cmd=(sample killbake --subdiv plane --var Cs --rate 2 -o "$target")
    ;;
*)
    echo "unknown case $CASE"
    exit 2
    ;;
esac
mkdir out
status=0
listing() { find out -mindepth 1 -printf '%f\n' | sort | tr '\n' ' '; }
LD_PRELOAD="$SHIM" "$PB" "${cmd[@]}" >/dev/null 2>&1
rc=$?
if [ "$rc" != 137 ]; then
    echo "FAIL: the killed run exited $rc, not by SIGKILL (137)"
    status=1
fi
left="$(listing)"
echo "after the kill: $left"
[ -e "$target" ] && { echo "FAIL: $target exists after the kill"; status=1; }
others="$(find out -mindepth 1 -printf '%f\n' | grep -v '^\.x\.[a-z]*\.pbtmp-[0-9]*-[0-9a-f]*$' | tr '\n' ' ')"
[ -n "$others" ] && { echo "FAIL: left besides the temporary: $others"; status=1; }
"$PB" "${cmd[@]}" >/dev/null || { echo "FAIL: the next run failed"; status=1; }
left="$(listing)"
echo "after the next run: $left"
[ "$left" = "x.${target##*.} " ] || { echo "FAIL: expected only x.${target##*.}"; status=1; }
exit $status
