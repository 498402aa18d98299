#!/usr/bin/env bash
# Gate: the whole test suite built with AddressSanitizer (LeakSanitizer on)
# and UndefinedBehaviorSanitizer, -fno-sanitize-recover=all, in its own
# build directory.  Tests that run `paintbake` (tests/cli/*.sh, the error
# catalogue) get the sanitized binary from the same build.
#   scripts/check-asan.sh [extra ctest arguments]     (BUILD_ASAN=dir, JOBS=n)
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/check-env.sh
BUILD="${BUILD_ASAN:-build-asan}"

pb_step "configure $BUILD (address,undefined)"
# No Python module here: /usr/bin/python3 is not instrumented, so the ASan
# runtime cannot come first in its process; the module's tests run in the
# unit gate.
cmake -S . -B "$BUILD" "${PB_CMAKE_COMMON[@]}" -DPB_WERROR=OFF -DPB_SANITIZE=address,undefined \
      -DPB_BUILD_BENCH=OFF -DPB_PYTHON=OFF >/dev/null
pb_step "build $BUILD"
cmake --build "$BUILD" -j "$JOBS"
pb_step "ctest $BUILD"
ctest --test-dir "$BUILD" --output-on-failure -j "$JOBS" "$@"
