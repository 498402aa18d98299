#!/usr/bin/env bash
# `make test`: every quality gate in sequence (docs/testing.md), each one
# run to the end even when an earlier one failed, then a summary with the
# time of each.  Exit 0 only when all passed.  A failed gate's summary line
# is followed by what failed in it (the ctest names that failed, or the
# compiler's errors), because a CI log is often read from its end only.
#   scripts/check-all.sh [GATE...]    gates: unit asan tsan fuzz lint format
set -uo pipefail
cd "$(dirname "$0")/.."
gates=("$@")
[ ${#gates[@]} -gt 0 ] || gates=(unit asan tsan fuzz lint format)
declare -A target=([unit]=test-unit [asan]=test-asan [tsan]=test-tsan [fuzz]=fuzz [lint]=lint
                   [format]=format-check)
declare -A about=([unit]="build -Werror + ctest" [asan]="ASan+UBSan+LSan build + ctest"
                  [tsan]="TSan build + threaded tests" [fuzz]="libFuzzer targets, ${FUZZ_SECONDS:-60}s each"
                  [lint]="cppcheck + clang-tidy + include layering" [format]="clang-format check")
# Advisory gates run and report (WARN) but do not fail `make test`: none
# today.  A gate goes here only while its open findings are listed in
# docs/testing.md.
advisory=" "
mkdir -p build
# What failed in a gate's log: ctest's list of failed tests when there is
# one and the failure lines the tests printed, otherwise the last lines
# that say error, FAIL or *** (a build's or a script's).
what_failed() {
    if grep -q '^The following tests FAILED:' "$1"; then
        sed -n '/^The following tests FAILED:/,/^[^[:space:]]/{/^[[:space:]]/p}' "$1" | head -n 40
        # and what they said: the C checks' and the shell tests' failure lines
        grep -E '(: check failed: |does not contain|, expected .* \(tolerance|^FAIL: |^FAIL |^allocation [0-9]+ of )' "$1" |
            head -n 20
    else
        grep -E '(error|FAIL|\*\*\*)' "$1" | grep -v -E '^(ok|PASS)' | tail -n 15
    fi
}
results=()
failed=0
start_all=$SECONDS
for g in "${gates[@]}"; do
    [ -n "${target[$g]:-}" ] || { echo "check-all: unknown gate '$g'" >&2; exit 2; }
    printf '\n######## %s: %s (make %s)\n' "$g" "${about[$g]}" "${target[$g]}"
    t0=$SECONDS
    log="build/gate-$g.log"
    if make --no-print-directory "${target[$g]}" 2>&1 | tee "$log"; [ "${PIPESTATUS[0]}" = 0 ]; then
        status=PASS
    elif [[ "$advisory" == *" $g "* ]]; then
        status=WARN
    else
        status=FAIL
        failed=1
    fi
    results+=("$(printf '%-7s %-5s %4ds  %s' "$g" "$status" $((SECONDS - t0)) "${about[$g]}")")
    [ "$status" = PASS ] || while IFS= read -r line; do results+=("          $line"); done < <(what_failed "$log")
done
printf '\n######## summary (make test)\n'
printf '%s\n' "${results[@]}" | tee build/check-summary.txt
total=$((SECONDS - start_all))
printf 'total %dm%02ds: %s\n' $((total / 60)) $((total % 60)) \
    "$([ $failed = 0 ] && echo 'all gates passed' || echo 'SOME GATES FAILED')" | tee -a build/check-summary.txt
exit $failed
