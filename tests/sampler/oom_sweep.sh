#!/usr/bin/env bash
# Out of memory is never reported as damage: `paintbake info` and
# `paintbake sample` of a per-quad bake are run once per allocation of a
# clean run, with that one allocation failing (fail_alloc.c, LD_PRELOAD).
# Each run must succeed with the clean run's output or fail saying "out of
# memory"; a message calling a good file corrupt, truncated, not ours or
# not JSON would tell a user to delete a good bake.
#   oom_sweep.sh PAINTBAKE FAIL_ALLOC_SO INPUTS FORMAT [LAYOUT]
# INPUTS: tests/errors/inputs (its scene/good.json is baked per quad, or in
# LAYOUT: perquad or atlas).  PB_OOM_EVERY=1 fails every allocation in turn
# (a few minutes); the ctest fails about 60 spread over the run.
set -euo pipefail
PB="$1" SHIM="$2" INPUTS="$3" FORMAT="$4" LAYOUT="${5:-perquad}"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
cp -r "$INPUTS"/. "$work"
cd "$work"
"$PB" bake scene/good.json -o pqbake --layout "$LAYOUT" --format "$FORMAT" --max-res 8 >/dev/null
sub=plane var=Cs
run() { # the command under the shim; $1: the allocation to fail
    PB_FAIL_ALLOC="$1" LD_PRELOAD="$SHIM" "$PB" "${@:2}"
}
# Every failing run must say out of memory: a crash (libtiff 4.5 used to
# crash after two of its allocations failed: core/tiff_io.h), a message
# calling the file damaged, or any other message fails the test.
bad=0
for cmd in "info pqbake" "sample pqbake --subdiv $sub --var $var --rate 2 -o out.txt"; do
    # shellcheck disable=SC2086
    "$PB" $cmd >clean.out
    [ -f out.txt ] && mv out.txt clean.txt
    # shellcheck disable=SC2086
    total="$(PB_FAIL_ALLOC_COUNT=1 LD_PRELOAD="$SHIM" "$PB" $cmd 2>&1 >/dev/null |
             sed -n 's/^fail_alloc: \([0-9]*\) calls$/\1/p')"
    rm -f out.txt
    [ -n "$total" ] || { echo "no allocation count for: $cmd"; exit 1; }
    step="${PB_OOM_EVERY:-$(( total / 60 + 1 ))}"
    tried=0 oom=0 ok=0 crashed=0 corrupt=0 other=0
    for ((n = 1; n <= total; n += step)); do
        rc=0
        # shellcheck disable=SC2086
        run "$n" $cmd >run.out 2>run.err || rc=$?
        tried=$((tried + 1))
        if [ "$rc" = 0 ]; then
            ok=$((ok + 1))
            if ! cmp -s run.out clean.out || { [ -f clean.txt ] && ! cmp -s out.txt clean.txt; }; then
                echo "allocation $n of '$cmd': exit 0 with output that differs from the clean run"
                bad=1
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
        rm -f out.txt
    done
    echo "'$cmd': $total allocations, $tried runs: $ok succeeded, $oom said out of memory, $crashed crashed, $corrupt said damaged, $other said something else"
    rm -f clean.txt
done
exit "$bad"
