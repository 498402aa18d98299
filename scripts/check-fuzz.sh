#!/usr/bin/env bash
# Gate: every libFuzzer target in fuzz/ for a bounded time each.
#
# Builds $BUILD_FUZZ (default build-fuzz) with clang and -DPB_FUZZ=ON (the
# whole library instrumented: fuzzer-no-link, ASan, UBSan), then runs each
# target for FUZZ_SECONDS (default 60) from its seed corpus fuzz/corpus/T/
# (read only) plus the inputs earlier runs found ($BUILD/corpus/T/), with
# its dictionary fuzz/T.dict when there is one.  Fails on any crash,
# sanitizer report, leak, timeout (-timeout, 10 s per input) or memory use
# over -rss_limit_mb (2048 MiB) or a single allocation over -malloc_limit_mb
# (512 MiB: the harnesses cap their inputs far below that).  The failing input is
# left in $BUILD/artifacts/; once fixed, copy it into fuzz/corpus/T/ so
# the corpus replay test keeps it fixed.
#
#   scripts/check-fuzz.sh [TARGET...]     (FUZZ_SECONDS=n, BUILD_FUZZ=dir)
#   FUZZ_MERGE=1 scripts/check-fuzz.sh    also merge inputs that add
#                                         coverage into fuzz/corpus/T/
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/check-env.sh
BUILD="${BUILD_FUZZ:-build-fuzz}"
SECONDS_EACH="${FUZZ_SECONDS:-60}"
if [ $# -gt 0 ]; then
    TARGETS=("$@")
else
    read -r -a TARGETS <<<"$(sed -n 's/^set(PB_FUZZ_TARGETS \(.*\))$/\1/p' fuzz/CMakeLists.txt)"
fi
CLANG="${CLANG:-clang}"
command -v "$CLANG" >/dev/null || { echo "check-fuzz: $CLANG not found (scripts/install-deps.sh test)" >&2; exit 1; }

pb_step "configure $BUILD (clang, libFuzzer + address,undefined)"
cmake -S . -B "$BUILD" "${PB_CMAKE_COMMON[@]}" -DCMAKE_C_COMPILER="$CLANG" -DPB_FUZZ=ON \
      -DBUILD_SHARED_LIBS=OFF -DPB_BUILD_TESTS=OFF -DPB_BUILD_BENCH=OFF >/dev/null
pb_step "build $BUILD"
cmake --build "$BUILD" -j "$JOBS" --target "${TARGETS[@]}"

mkdir -p "$BUILD/artifacts" "$BUILD/tmp"
failed=()
for t in "${TARGETS[@]}"; do
    seeds="fuzz/corpus/$t"
    work="$BUILD/corpus/$t"
    mkdir -p "$work"
    args=(-max_total_time="$SECONDS_EACH" -timeout=10 -rss_limit_mb=2048 -malloc_limit_mb=512
          -max_len=16384 -print_final_stats=1 -artifact_prefix="$BUILD/artifacts/$t-")
    [ -f "fuzz/$t.dict" ] && args+=(-dict="fuzz/$t.dict")
    pb_step "fuzz $t for ${SECONDS_EACH}s (seeds $seeds, $(ls "$seeds" | wc -l) files)"
    log="$BUILD/$t.log"
    if TMPDIR="$PWD/$BUILD/tmp" "$BUILD/fuzz/$t" "${args[@]}" "$work" "$seeds" >"$log" 2>&1; then
        grep -E '^(Done|stat::number_of_executed_units|stat::peak_rss_mb)' "$log" || true
        echo "ok: $t: $(grep -m1 -o 'cov: [0-9]*' <(tac "$log") || true), corpus $(ls "$work" | wc -l) files"
    else
        grep -E 'ERROR|SUMMARY|Test unit written|==[0-9]+==' "$log" | head -20 >&2 || true
        echo "FAIL: $t (full log: $log); reproduce with: $BUILD/fuzz/$t ARTIFACT" >&2
        failed+=("$t")
    fi
    if [ "${FUZZ_MERGE:-0}" = 1 ]; then
        TMPDIR="$PWD/$BUILD/tmp" "$BUILD/fuzz/$t" -merge=1 "$seeds" "$work" >"$BUILD/$t.merge.log" 2>&1 &&
            echo "merged into $seeds: $(ls "$seeds" | wc -l) files"
    fi
done
if [ ${#failed[@]} -gt 0 ]; then
    echo "check-fuzz: FAILED: ${failed[*]}" >&2
    exit 1
fi
echo "check-fuzz: ${#TARGETS[@]} targets, ${SECONDS_EACH}s each, no failures"
