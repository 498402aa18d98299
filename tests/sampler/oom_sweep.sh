#!/usr/bin/env bash
# Out of memory is never reported as damage and never crashes: a command
# is run once per allocation of a clean run, with that one allocation
# failing (fail_alloc.c, LD_PRELOAD).  Each run must succeed with the clean
# run's output or fail saying "out of memory"; a message calling a good
# file corrupt, truncated, not ours or not JSON would tell a user to delete
# a good bake.
#   oom_sweep.sh PAINTBAKE FAIL_ALLOC_SO INPUTS FORMAT [LAYOUT [SCENE]]
# INPUTS: tests/errors/inputs.  Without SCENE, `paintbake info` and
# `paintbake sample` of its scene/good.json baked in FORMAT and LAYOUT
# (perquad or atlas; default perquad) are swept.  With SCENE (a scene file
# whose directory's files are copied beside INPUTS' scene/plane.obj),
# `paintbake bake` of it into FORMAT and LAYOUT is: a failed bake
# must also leave nothing behind, and a successful one the clean run's
# files.  PB_OOM_EVERY=1 fails every allocation in turn (a few minutes);
# the ctests fail about 60 spread over the run.
set -euo pipefail
PB="$1" SHIM="$2" INPUTS="$3" FORMAT="$4" LAYOUT="${5:-perquad}" SCENE="${6:-}"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
cp -r "$INPUTS"/. "$work"
[ -z "$SCENE" ] || cp "$(dirname "$SCENE")"/* "$work/scene/"
cd "$work"
run() { # the command under the shim; $1: the allocation to fail
    PB_FAIL_ALLOC="$1" LD_PRELOAD="$SHIM" "$PB" "${@:2}"
}
# What a command leaves in the working directory besides its stdout: its
# output file or directory.  A bake's stdout names its time, so only its
# files are compared.
written() { find out.txt newbake -type f -exec cksum {} + 2>/dev/null | sort -k3 || true; }
# The rest of the working directory (the runs' own stdout and stderr aside).
others() { find . -mindepth 1 -maxdepth 1 ! -name 'run.*' ! -name newbake ! -name out.txt | sort; }
if [ -n "$SCENE" ]; then
    cmds=("bake scene/$(basename "$SCENE") -o newbake --layout $LAYOUT --format $FORMAT --max-res 8 --threads 1")
else
    "$PB" bake scene/good.json -o pqbake --layout "$LAYOUT" --format "$FORMAT" --max-res 8 >/dev/null
    cmds=("info pqbake" "sample pqbake --subdiv plane --var Cs --rate 2 -o out.txt")
fi
# Every failing run must say out of memory: a crash (libtiff 4.5 used to
# crash after two of its allocations failed: core/tiff_io.h), a message
# calling the file damaged, or any other message fails the test.
bad=0
for cmd in "${cmds[@]}"; do
    # shellcheck disable=SC2086
    "$PB" $cmd >clean.out
    written >clean.files
    [ -n "$SCENE" ] && : >clean.out
    rm -rf out.txt newbake
    others >before.ls
    # shellcheck disable=SC2086
    total="$(PB_FAIL_ALLOC_COUNT=1 LD_PRELOAD="$SHIM" "$PB" $cmd 2>&1 >/dev/null |
             sed -n 's/^fail_alloc: \([0-9]*\) calls$/\1/p')"
    rm -rf out.txt newbake
    [ -n "$total" ] || { echo "no allocation count for: $cmd"; exit 1; }
    step="${PB_OOM_EVERY:-$(( total / 60 + 1 ))}"
    tried=0 oom=0 ok=0 crashed=0 corrupt=0 other=0
    for ((n = 1; n <= total; n += step)); do
        rc=0
        # shellcheck disable=SC2086
        run "$n" $cmd >run.out 2>run.err || rc=$?
        [ -n "$SCENE" ] && : >run.out
        tried=$((tried + 1))
        if [ "$rc" = 0 ]; then
            ok=$((ok + 1))
            if ! cmp -s run.out clean.out || ! cmp -s <(written) clean.files; then
                echo "allocation $n of '$cmd': exit 0 with output that differs from the clean run"
                corrupt=$((corrupt + 1)) bad=1
            fi
        elif [ "$rc" -ge 128 ]; then
            echo "allocation $n of '$cmd': killed by signal $((rc - 128)): $(head -c 300 run.err)"
            crashed=$((crashed + 1)) bad=1
        elif grep -qiE 'corrupt|truncated|not a paintbake|not valid JSON|not our JSON|damaged' run.err; then
            echo "allocation $n of '$cmd' failed, reported as damage: $(head -c 300 run.err)"
            corrupt=$((corrupt + 1)) bad=1
        elif grep -q 'out of memory' run.err; then
            oom=$((oom + 1))
        else
            echo "allocation $n of '$cmd' failed without saying out of memory: $(head -c 300 run.err)"
            other=$((other + 1)) bad=1
        fi
        # a failure leaves nothing, or (a bake whose report ran out of
        # memory after it was in place) the clean run's files
        if [ "$rc" != 0 ] && [ "$rc" -lt 128 ] &&
           { ! cmp -s <(others) before.ls || [ -e out.txt ] ||
             { [ -e newbake ] && ! cmp -s <(written) clean.files; }; }; then
            echo "allocation $n of '$cmd': failed, and left files behind: $(others | tr '\n' ' ')"
            corrupt=$((corrupt + 1)) bad=1
        fi
        rm -rf out.txt newbake
    done
    echo "'$cmd': $total allocations, $tried runs: $ok succeeded, $oom said out of memory, $crashed crashed, $corrupt said damaged or wrote wrong files, $other said something else"
done
exit "$bad"
