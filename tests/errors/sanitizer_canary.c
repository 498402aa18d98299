/* Proof that a sanitizer gate is live: each mode commits one bug the
 * sanitizer of the build must catch, and the ctest (tests/errors/
 * CMakeLists.txt, sanitized builds only) passes only when the process dies
 * with that sanitizer's exit status from scripts/check-env.sh (ASan/LSan
 * 86, UBSan 87, TSan 88).  So a gate whose flags or runtime options were
 * lost fails instead of passing silently. */
#include <limits.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static volatile int g_sink;
static int g_shared;

static void *racer(void *arg)
{
    (void)arg;
    for (int i = 0; i < 100000; i++)
        g_shared++;
    return NULL;
}

int main(int argc, char **argv)
{
    const char *mode = argc > 1 ? argv[1] : "";
    if (strcmp(mode, "heap-overflow") == 0) {
        /* A size the compiler cannot see, so the report is ASan's (UBSan's
         * object-size check would catch a constant one first). */
        size_t n = strlen(mode) / 2;
        char *p = malloc(n);
        memset(p, 0, n);
        g_sink = p[n]; /* one past the end */
        free(p);
    } else if (strcmp(mode, "leak") == 0) {
        char *p = malloc(64);
        memset(p, 1, 64);
        g_sink = p[3];
        /* The leak is the point: LeakSanitizer must report it. */
        // cppcheck-suppress memleak
        p = NULL;
    } else if (strcmp(mode, "signed-overflow") == 0) {
        int x = INT_MAX - 1 + (argc > 5);
        x += argc; /* argc >= 2: overflows */
        g_sink = x;
    } else if (strcmp(mode, "race") == 0) {
        pthread_t a, b;
        pthread_create(&a, NULL, racer, NULL);
        pthread_create(&b, NULL, racer, NULL);
        pthread_join(a, NULL);
        pthread_join(b, NULL);
        g_sink = g_shared;
    } else {
        fprintf(stderr, "usage: sanitizer_canary heap-overflow|leak|signed-overflow|race\n");
        return 2;
    }
    printf("the sanitizer did not stop '%s'\n", mode);
    return 0;
}
