#!/usr/bin/env bash
# Gate: static analysis of the C sources of src/, tools/, fuzz/,
# tests/errors/ and bench/, clean or failing.  C only: the C++ reference
# adapters (bench/*/*.cpp) are left out of both tools.
#   cppcheck: --enable=warning,performance,portability, C11, inline
#             suppressions only.
#   clang-tidy: the check set in .clang-tidy (every check an error), on the
#             compile commands of a clang configuration in $BUILD_LINT
#             (default build-lint; configured with the bench programs,
#             never built).
#   check-layers: the include graph of src/ against the room table of
#             src/LAYERS (scripts/check-layers.sh); the includes listed in
#             scripts/layers-pending.txt are reported, not failed.
#   check-sizes: no file over 800 lines, no function over 150, unless the
#             file says why (scripts/check-sizes.sh); the findings listed
#             in scripts/sizes-pending.txt are reported, not failed.
# docs/testing.md explains the choice of checks.
#   scripts/check-lint.sh            (JOBS=n, BUILD_LINT=dir, LINT_PATHS="src tools ...")
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/check-env.sh
BUILD="${BUILD_LINT:-build-lint}"
read -r -a PATHS <<<"${LINT_PATHS:-src tools fuzz tests/errors bench}"
status=0

pb_step "cppcheck ${PATHS[*]}"
cppcheck --version
if cppcheck --std=c11 --quiet --enable=warning,performance,portability --inline-suppr \
        --error-exitcode=1 --suppress=missingIncludeSystem -j "$JOBS" \
        -I include -I src -I tools/paintbake -I bench/common --file-filter='*.c' "${PATHS[@]}"; then
    echo "ok: cppcheck clean"
else
    echo "FAIL: cppcheck findings above" >&2
    status=1
fi

pb_step "clang-tidy ${PATHS[*]} (checks: .clang-tidy)"
clang-tidy --version | head -2
CC=clang cmake -S . -B "$BUILD" -DCMAKE_EXPORT_COMPILE_COMMANDS=ON -DCMAKE_BUILD_TYPE=RelWithDebInfo \
      -DPB_BUILD_BENCH=ON >/dev/null
# C files only: compile_commands.json also holds bench_dice's OpenSubdiv
# side (osd_reference.cpp), which the C check set is not meant for.
regex="$(printf '%s|' "${PATHS[@]}")"
regex="^$PWD/(${regex%|})/.*\.c$"
log="$BUILD/clang-tidy.log"
run-clang-tidy -p "$BUILD" -j "$JOBS" -quiet "$regex" 2>&1 | sed 's/\x1b\[[0-9;]*m//g' >"$log" || true
if grep -E '^/.*:[0-9]+:[0-9]+: (warning|error): ' "$log" | sort -u >"$BUILD/clang-tidy.findings" &&
        [ -s "$BUILD/clang-tidy.findings" ]; then
    cat "$BUILD/clang-tidy.findings" >&2
    echo "FAIL: clang-tidy: $(wc -l <"$BUILD/clang-tidy.findings") findings (full log: $log)" >&2
    status=1
else
    echo "ok: clang-tidy clean ($(grep -c '"file"' "$BUILD/compile_commands.json") compile commands, files under: ${PATHS[*]})"
fi
pb_step "check-layers (src/LAYERS)"
scripts/check-layers.sh --pending scripts/layers-pending.txt || status=1
pb_step "check-sizes (800 lines a file, 150 a function)"
scripts/check-sizes.sh --pending scripts/sizes-pending.txt || status=1
exit $status
