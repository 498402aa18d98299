#!/usr/bin/env bash
# Gate: ThreadSanitizer on the test suite minus what cannot or need not run
# under it, chosen by exclusion (PB_TSAN_EXCLUDE, a ctest -E regex) rather
# than by labels, so every new test -- threaded or not -- is covered without
# an edit: every CLI test (dice, eval and views use all cores by default),
# the live evaluator, the bake, the mip pyramid, the texture files.  Left
# out: the reference helpers (osd.*: single-threaded C++ against an
# uninstrumented OpenSubdiv, run plain and under ASan; oiio_*: OpenImageIO's
# own uninstrumented thread pool, which TSan cannot see into and reports
# falsely), the error catalogue and limits (they fail before any thread
# starts, and run under ASan), and subdiv_cache.* (single-threaded bit
# comparisons of 20 M points each against a plain evaluation, ~8 minutes
# apiece under TSan; run plain and under ASan).
#   scripts/check-tsan.sh [extra ctest arguments]     (BUILD_TSAN=dir, JOBS=n)
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/check-env.sh
BUILD="${BUILD_TSAN:-build-tsan}"
TESTS="${PB_TSAN_TESTS:-.}"
EXCLUDE="${PB_TSAN_EXCLUDE:-^(osd|oiio_[a-z_]*|errors|limits|subdiv_cache)\.}"

pb_step "configure $BUILD (thread)"
# No Python module: the interpreter is not instrumented (check-asan.sh
# preloads ASan's runtime into it; TSan's is not tried), and the threads the
# module starts are the library's, which the C tests run here.
cmake -S . -B "$BUILD" "${PB_CMAKE_COMMON[@]}" -DPB_WERROR=OFF -DPB_SANITIZE=thread -DPB_BUILD_BENCH=OFF \
      -DPB_PYTHON=OFF >/dev/null
pb_step "build $BUILD"
cmake --build "$BUILD" -j "$JOBS"
pb_step "ctest $BUILD -R '$TESTS' -E '$EXCLUDE'"
ctest --test-dir "$BUILD" --output-on-failure -j "$JOBS" -R "$TESTS" -E "$EXCLUDE" "$@"
