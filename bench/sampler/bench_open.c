/* bench_open: pb_sampler_open of per-quad bakes of 10k, 100k and 1M quads
 * (two variables, so twice the files), to show the open is linear in the
 * bake: the manifest reader, its validation (the slot check sorts) and the
 * sampler's file records.  The manifests are synthetic, in the form
 * `paintbake bake --layout perquad` writes (K = 0, one 1 x 1 file per quad
 * and variable); the texture files are not written, as the open reads
 * none (they open on a quad's first lookup).
 *   bench_open [QUADS...]   (default 10000 100000 1000000) */
#define _POSIX_C_SOURCE 200809L
#include <paintbake/sampler.h>

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static int write_manifest(const char *dir, size_t quads)
{
    char path[512];
    snprintf(path, sizeof path, "%s/manifest.json", dir);
    FILE *f = fopen(path, "w");
    if (!f)
        return 0;
    fprintf(f, "{\n\"paintbake_bake\": 1,\n\"generator\": \"paintbake 0.1.0\",\n"
               "\"scene\": \"scene.json\",\n\"sample\": \"centers\",\n\"layout\": \"perquad\",\n"
               "\"format\": \"tiff\",\n\"data\": \"half\",\n\"max_resolution\": 1,\n"
               "\"probe_rate\": 8,\n\"pattern\": \"{subdiv}/{var}/{face}_{quad}.{ext}\",\n"
               "\"hash_algorithm\": \"fnv1a64\",\n\"settings_hash\": \"323d319c69a7e6ae\",\n"
               "\"variables\": [\n"
               "  {\"name\": \"Cs\", \"channels\": 3, \"channel_names\": [\"Cs.r\", \"Cs.g\", "
               "\"Cs.b\", \"Cs.cov\"], \"default\": [0, 0, 0], \"colorspace\": \"srgb\"},\n"
               "  {\"name\": \"Ks\", \"channels\": 1, \"channel_names\": [\"Ks\", \"Ks.cov\"], "
               "\"default\": [0], \"colorspace\": \"linear\"}\n],\n\"files\": [\n");
    for (size_t q = 0; q < quads; q++)
        for (int v = 0; v < 2; v++)
            fprintf(f,
                    "  {\"path\": \"m/%s/%zu_0.tx\", \"subdiv\": 0, \"variable\": %d, \"K\": 0, "
                    "\"quad_count\": 1, \"cols\": 1, \"rows\": 1, \"bytes\": 1000, \"levels\": "
                    "[[1, 1]]}%s\n",
                    v ? "Ks" : "Cs", q, v, q + 1 == quads && v ? "" : ",");
    fprintf(f,
            "],\n\"subdivs\": [\n {\"name\": \"m\", \"face_count\": %zu, \"quad_count\": %zu, "
            "\"mesh_hash\": \"d4820f2552c857bd\",\n"
            "  \"quad_columns\": [\"ptex\", \"face\", \"quad\", \"K\", \"col\", \"row\", "
            "\"hash\", \"files\"],\n  \"quads\": [\n",
            quads, quads);
    for (size_t q = 0; q < quads; q++)
        fprintf(f, "   [%zu, %zu, 0, 0, 0, 0, \"%016zx\", [%zu, %zu]]%s\n", q, q, q, 2 * q,
                2 * q + 1, q + 1 == quads ? "" : ",");
    fprintf(f, "  ]}\n]\n}\n");
    return fclose(f) == 0;
}

int main(int argc, char **argv)
{
    size_t sizes[16] = {10000, 100000, 1000000};
    size_t count = 3;
    if (argc > 1) {
        count = 0;
        for (int i = 1; i < argc && count < 16; i++)
            sizes[count++] = (size_t)strtoull(argv[i], NULL, 10);
    }
    char dir[] = "/tmp/pb_bench_open_XXXXXX";
    if (!mkdtemp(dir))
        return 1;
    printf("%10s %12s %12s %14s\n", "quads", "manifest MB", "open s", "us per quad");
    for (size_t i = 0; i < count; i++) {
        if (!write_manifest(dir, sizes[i]))
            return 1;
        char path[512];
        snprintf(path, sizeof path, "%s/manifest.json", dir);
        struct stat st;
        stat(path, &st);
        double best = 1e30;
        for (int rep = 0; rep < 3; rep++) {
            pb_sampler *s = NULL;
            pb_error err;
            double t0 = now();
            if (pb_sampler_open(dir, NULL, &s, &err) != PB_OK) {
                char buf[2048];
                fprintf(stderr, "bench_open: %s\n", pb_error_format(&err, buf, sizeof buf));
                return 1;
            }
            double t = now() - t0;
            pb_sampler_close(s);
            best = t < best ? t : best;
        }
        printf("%10zu %12.1f %12.3f %14.2f\n", sizes[i], (double)st.st_size / 1e6, best,
               1e6 * best / (double)sizes[i]);
        fflush(stdout);
        unlink(path);
    }
    rmdir(dir);
    return 0;
}
