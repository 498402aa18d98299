#!/usr/bin/env bash
# Runs one entry of the bad-input catalogue (catalogue.txt; docs/errors.md).
#
#   run_case.sh [--show] ID PAINTBAKE MAKE_INPUTS [VMEM_KB [FAIL_ALLOC_SO]]
#
# In a fresh scratch directory holding a copy of inputs/ plus the generated
# hostile files (MAKE_INPUTS), two canaries (out.txt, an existing output
# file, and out/keep.txt, an existing output directory) and whatever the
# entry's `setup:` lines make, runs the entry's `run:` command with the real
# PAINTBAKE binary (under `ulimit -v VMEM_KB` when that is not 0; for an
# entry with `fail-alloc-over: BYTES`, with FAIL_ALLOC_SO preloaded, so
# that every allocation of more than BYTES fails: tests/sampler/fail_alloc.c,
# skipped when the shim is not given, as in a sanitized build) and checks:
#   - the exit status is the entry's `exit:`;
#   - stderr is exactly the entry's `stderr:` lines (or begins with its
#     `stderr-head:` lines), after the scratch path is replaced by @DIR;
#   - stdout is empty;
#   - no file or directory in the scratch directory was created, changed
#     (size, mode, mtime, content) or removed: nothing written, nothing
#     overwritten.
# --show prints what the command did, in catalogue syntax, for writing an
# entry (read it before pasting: an unclear message is a bug to report).
set -uo pipefail

show=0
if [ "${1:-}" = --show ]; then
    show=1
    shift
fi
ID="$1"
PB="$2"
GEN="$3"
VMEM="${4:-0}"
SHIM="${5:-}"
case "$PB" in /*) ;; *) PB="$PWD/$PB" ;; esac
case "$GEN" in /*) ;; *) GEN="$PWD/$GEN" ;; esac
HERE="$(cd "$(dirname "$0")" && pwd)"
CATALOGUE="$HERE/catalogue.txt"

fail() {
    echo "FAIL [$ID]: $*" >&2
    exit 1
}

entry="$(awk -v id="[$ID]" '$0 == id { on = 1; next } /^\[/ || /^== / { on = 0 } on' "$CATALOGUE")"
[ -n "$entry" ] || fail "no entry [$ID] in $CATALOGUE"
field() { # all values of one key, one per line
    printf '%s\n' "$entry" | awk -v k="$1:" '$1 == k { sub("^" k " ?", ""); print }'
}
run_line="$(field run)"
want_exit="$(field exit)"
[ -n "$run_line" ] || fail "entry has no run: line"
[ -n "$want_exit" ] || [ $show = 1 ] || fail "entry has no exit: line"
if [ "$(field skip-if-root)" = yes ] && [ "$(id -u)" = 0 ]; then
    echo "skipped [$ID]: cannot be checked as root"
    exit 77
fi
fail_over="$(field fail-alloc-over)"
if [ -n "$fail_over" ] && [ ! -f "$SHIM" ]; then
    echo "skipped [$ID]: no allocation-failure shim (a sanitized build has its own allocator)"
    exit 77
fi

WORK="$(mktemp -d "${TMPDIR:-/tmp}/pb-errors.XXXXXX")"
trap 'chmod -R u+rwx "$WORK" 2>/dev/null; rm -rf "$WORK"' EXIT
S="$WORK/s"
mkdir "$S"
cp -R "$HERE/inputs/." "$S/"
"$GEN" "$S" || fail "cannot generate the hostile inputs"
printf 'canary: an existing output file that must survive\n' >"$S/out.txt"
mkdir "$S/out"
printf 'canary\n' >"$S/out/keep.txt"
while IFS= read -r line; do
    [ -n "$line" ] || continue
    (cd "$S" && eval "$line") || fail "setup failed: $line"
done < <(field setup)

snapshot() {
    (
        cd "$S" || exit 1
        find . -mindepth 1 -printf '%y %m %s %T@ %p\n' | LC_ALL=C sort
        find . -type f -size -1024k -print0 | LC_ALL=C sort -z | xargs -0 -r sha256sum
    )
}
before="$(snapshot)"

eval "set -- $run_line"
[ "${1:-}" = paintbake ] || fail "run: must start with 'paintbake'"
shift
got_exit=0
(
    cd "$S" || exit 99
    if [ "$VMEM" != 0 ]; then ulimit -v "$VMEM" || exit 99; fi
    if [ -n "$fail_over" ]; then
        export LD_PRELOAD="$SHIM" PB_FAIL_ALLOC_OVER="$fail_over"
    fi
    exec "$PB" "$@"
) >"$WORK/stdout" 2>"$WORK/stderr.raw" || got_exit=$?
sed "s|$S|@DIR|g" "$WORK/stderr.raw" >"$WORK/stderr"
after="$(snapshot)"

if [ $show = 1 ]; then
    echo "exit: $got_exit"
    sed 's/^/stderr: /' "$WORK/stderr"
    [ ! -s "$WORK/stdout" ] || { echo "# stdout:"; head -5 "$WORK/stdout"; }
    [ "$before" = "$after" ] || { echo "# files changed:"; diff <(echo "$before") <(echo "$after"); }
    exit 0
fi

[ "$got_exit" = "$want_exit" ] || {
    cat "$WORK/stderr" >&2
    fail "exit status $got_exit, expected $want_exit"
}
if [ -n "$(field stderr-head)" ]; then
    field stderr-head >"$WORK/want"
    head -n "$(wc -l <"$WORK/want")" "$WORK/stderr" >"$WORK/got"
else
    field stderr >"$WORK/want"
    cp "$WORK/stderr" "$WORK/got"
fi
if ! cmp -s "$WORK/want" "$WORK/got"; then
    echo "--- expected stderr / +++ actual stderr:" >&2
    diff -u "$WORK/want" "$WORK/got" | tail -n +3 >&2
    fail "stderr differs from the catalogue"
fi
[ ! -s "$WORK/stdout" ] || {
    head -5 "$WORK/stdout" >&2
    fail "something was written to stdout"
}
if [ "$before" != "$after" ]; then
    diff <(echo "$before") <(echo "$after") >&2
    fail "files in the working directory were created, changed or removed"
fi
echo "ok [$ID]: exit $got_exit, $(head -1 "$WORK/got")"
