/* A minimal test harness: each test program runs one named case chosen on
 * the command line (so ctest lists one test per case) or all of them.
 *
 *   PB_TEST(name) { PB_CHECK(x == 1); PB_CHECK_NEAR(a, b, 1e-9); }
 *   int main(int argc, char **argv) { return pb_test_main(argc, argv); }
 */
#ifndef PB_TEST_UTIL_H
#define PB_TEST_UTIL_H

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef void (*pb_test_fn)(void);
typedef struct pb_test_case {
    const char *name;
    pb_test_fn fn;
} pb_test_case;

enum { PB_TEST_MAX_CASES = 512 };
static pb_test_case pb_test_cases[PB_TEST_MAX_CASES];
static int pb_test_case_count;
static int pb_test_failures;

static inline void pb_test_register(const char *name, pb_test_fn fn)
{
    if (pb_test_case_count < PB_TEST_MAX_CASES)
        pb_test_cases[pb_test_case_count++] = (pb_test_case){name, fn};
}

#define PB_TEST(name)                                                                              \
    static void pb_test_##name(void);                                                              \
    __attribute__((constructor)) static void pb_test_register_##name(void)                         \
    {                                                                                              \
        pb_test_register(#name, pb_test_##name);                                                   \
    }                                                                                              \
    static void pb_test_##name(void)

#define PB_CHECK(cond)                                                                             \
    do {                                                                                           \
        if (!(cond)) {                                                                             \
            fprintf(stderr, "%s:%d: check failed: %s\n", __FILE__, __LINE__, #cond);               \
            pb_test_failures++;                                                                    \
        }                                                                                          \
    } while (0)

#define PB_CHECK_NEAR(a, b, tol)                                                                   \
    do {                                                                                           \
        double pb_a_ = (double)(a), pb_b_ = (double)(b);                                           \
        if (!(fabs(pb_a_ - pb_b_) <= (tol))) {                                                     \
            fprintf(stderr, "%s:%d: %s = %.17g, expected %s = %.17g (tolerance %g)\n", __FILE__,   \
                    __LINE__, #a, pb_a_, #b, pb_b_, (double)(tol));                                \
            pb_test_failures++;                                                                    \
        }                                                                                          \
    } while (0)

#define PB_CHECK_STR_CONTAINS(haystack, needle)                                                    \
    do {                                                                                           \
        const char *pb_h_ = (haystack), *pb_n_ = (needle);                                         \
        if (pb_h_ == NULL || strstr(pb_h_, pb_n_) == NULL) {                                       \
            fprintf(stderr, "%s:%d: \"%s\" does not contain \"%s\"\n", __FILE__, __LINE__,         \
                    pb_h_ ? pb_h_ : "(null)", pb_n_);                                              \
            pb_test_failures++;                                                                    \
        }                                                                                          \
    } while (0)

static inline int pb_test_main(int argc, char **argv)
{
    int ran = 0;
    for (int i = 0; i < pb_test_case_count; i++) {
        if (argc > 1 && strcmp(argv[1], pb_test_cases[i].name) != 0)
            continue;
        int before = pb_test_failures;
        pb_test_cases[i].fn();
        ran++;
        fprintf(stderr, "%s %s\n", pb_test_failures == before ? "ok  " : "FAIL",
                pb_test_cases[i].name);
    }
    if (ran == 0) {
        fprintf(stderr, "no test case named '%s'\n", argc > 1 ? argv[1] : "");
        return 2;
    }
    return pb_test_failures ? 1 : 0;
}

/* Lists the case names, one per line (ctest registration uses the source instead). */
#endif
