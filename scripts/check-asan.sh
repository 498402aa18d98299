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
# The Python module's tests run here too: /usr/bin/python3 is not
# instrumented, so tests/python/CMakeLists.txt preloads the runtimes into it.
cmake -S . -B "$BUILD" "${PB_CMAKE_COMMON[@]}" -DPB_WERROR=OFF -DPB_SANITIZE=address,undefined \
      -DPB_BUILD_BENCH=OFF >/dev/null
pb_step "build $BUILD"
cmake --build "$BUILD" -j "$JOBS"
pb_step "ctest $BUILD"
ctest --test-dir "$BUILD" --output-on-failure -j "$JOBS" "$@"
