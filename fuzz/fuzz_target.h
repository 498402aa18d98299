/* What every fuzz target shares: the libFuzzer entry point (declared so the
 * targets build warnings-clean), and a per-process scratch directory for the
 * readers that take a path rather than bytes.
 *
 * Each target is built twice: with clang -fsanitize=fuzzer as a libFuzzer
 * program (-DPB_FUZZ=ON, see fuzz/CMakeLists.txt), and with the ordinary
 * compiler linked to fuzz/replay.c, which feeds it every file of its corpus
 * as an ordinary ctest, so the corpus (and every crash ever found, which is
 * added to it) is a regression suite in every build. */
#ifndef PB_FUZZ_TARGET_H
#define PB_FUZZ_TARGET_H

#include <stddef.h>
#include <stdint.h>

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

/* A private directory (created on first use under $TMPDIR or /tmp, removed
 * at exit) and a path inside it.  Abort on failure: the harness is broken,
 * not the input. */
const char *pb_fuzz_dir(void);
/* Writes `size` bytes to pb_fuzz_dir()/name and returns the full path (in
 * a static buffer, valid until the next call). */
const char *pb_fuzz_write(const char *name, const uint8_t *data, size_t size);

/* With PB_FUZZ_VERBOSE set in the environment, prints what an input did
 * ("obj: ok" or "scene: parse error: ...") so a corpus can be checked for
 * inputs that reach deep code; silent otherwise (fuzzing speed). */
#include <paintbake/core.h>
void pb_fuzz_note(const char *what, pb_result result, const pb_error *err);

#endif
