# Sourced by the scripts/check-*.sh drivers: the shared settings of the
# quality gates (docs/testing.md).  Not executable on its own.
#
# Sanitizer runtime options.  Every report is fatal and has its own exit
# status, so a test that expects exit 1 ("bad input") cannot mistake a
# sanitizer report for the error it wanted: ASan/LSan exit 86, UBSan 87
# (UBSan's default is 1!), TSan 88.  No suppression files: a report in
# project code is a bug to fix, never to silence.
export ASAN_OPTIONS="${ASAN_OPTIONS:-detect_leaks=1:halt_on_error=1:exitcode=86:detect_stack_use_after_return=1:check_initialization_order=1:strict_init_order=1:allocator_may_return_null=0}"
export LSAN_OPTIONS="${LSAN_OPTIONS:-exitcode=86}"
export UBSAN_OPTIONS="${UBSAN_OPTIONS:-halt_on_error=1:print_stacktrace=1:exitcode=87}"
export TSAN_OPTIONS="${TSAN_OPTIONS:-halt_on_error=1:second_deadlock_stack=1:exitcode=88}"

JOBS="${JOBS:-$(nproc)}"
# The configuration every build of the gates shares with `make test-unit`.
# The sanitizer builds add -DPB_WERROR=OFF: instrumentation changes what
# gcc's value-range warnings (-Wformat-truncation, -Wstringop-*) can prove,
# so they warn on code the plain -Werror build accepts; warnings are the
# unit gate's job, reports are the sanitizers'.  The fuzz and lint builds
# keep -Werror (clang sees the code as the lint does).
PB_CMAKE_COMMON=(-DCMAKE_BUILD_TYPE=RelWithDebInfo -DPB_WERROR=ON)

pb_step() {
    printf '\n==> %s\n' "$*"
}
