/* `paintbake bench shade` and `bench bake` on the bakers' two-view grid scene
 * (tests/bake/bake_fixture.h): the output's format, the sanity line's
 * agreement between the baked and the live shader, the temporary bake's
 * removal, --baked / --keep, and usage and input errors. */
#define _POSIX_C_SOURCE 200809L
#include "bake/bake_fixture.h"

#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

/* Runs `paintbake ARGS`; returns its standard output (caller frees), and
 * its standard error in *err_text (caller frees) when err_text is given. */
static char *run_cli(const char *dir, const char *args, int *status, char **err_text)
{
    char err_path[600], cmd[4096];
    snprintf(err_path, sizeof err_path, "%s/stderr.txt", dir);
    snprintf(cmd, sizeof cmd, "'%s' %s 2>'%s'", PB_CLI_PATH, args, err_path);
    FILE *p = popen(cmd, "r");
    if (!p)
        return NULL;
    size_t cap = 1 << 16, n = 0, got;
    char *buf = malloc(cap);
    while (buf && (got = fread(buf + n, 1, cap - n - 1, p)) > 0) {
        n += got;
        if (cap - n < 4096)
            buf = realloc(buf, cap *= 2);
    }
    if (buf)
        buf[n] = '\0';
    int st = pclose(p);
    *status = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
    if (err_text)
        *err_text = pt_read_file(err_path, NULL);
    return buf;
}

/* The last line of `out` (without its newline) into line[size]; checks
 * that it is the only line not starting with "# " and that the output ends
 * with a newline. */
static int last_line(const char *out, char *line, size_t size)
{
    size_t n = strlen(out);
    PB_CHECK(n > 0 && out[n - 1] == '\n');
    if (n == 0 || out[n - 1] != '\n')
        return 0;
    const char *start = out;
    int ok = 1;
    for (const char *p = out; *p; p++) {
        if (p == out || p[-1] == '\n') {
            const char *end = strchr(p, '\n');
            if (end && end[1] == '\0')
                start = p;
            else if (strncmp(p, "# ", 2) != 0)
                ok = 0; /* an info line without the '#' prefix */
        }
    }
    PB_CHECK(ok);
    size_t len = (size_t)(out + n - 1 - start);
    if (len >= size)
        return 0;
    memcpy(line, start, len);
    line[len] = '\0';
    return ok;
}

/* Parses "live_ns_per_mp=X baked_ns_per_mp=Y ratio=Z" (the whole line) and
 * checks that the numbers are positive, finite and consistent. */
static void check_summary(const char *out)
{
    char line[512];
    PB_CHECK(last_line(out, line, sizeof line));
    double live = 0, baked = 0, ratio = 0;
    int used = 0;
    int fields = sscanf(line, "live_ns_per_mp=%lf baked_ns_per_mp=%lf ratio=%lf%n", &live, &baked,
                        &ratio, &used);
    PB_CHECK(fields == 3);
    PB_CHECK(used == (int)strlen(line));
    PB_CHECK(live > 0 && isfinite(live));
    PB_CHECK(baked > 0 && isfinite(baked));
    PB_CHECK(ratio > 0 && isfinite(ratio));
    /* %.4g each: the printed ratio is X / Y to about 4 digits */
    if (baked > 0)
        PB_CHECK_NEAR(ratio / (live / baked), 1.0, 2e-3);
}

/* The sanity line: max_abs_diff of the channels, and how many quads were
 * baked coarser than the level. */
static void parse_diff(const char *out, double *diff, long *coarser)
{
    *diff = -1;
    *coarser = -1;
    const char *p = strstr(out, "# max_abs_diff baked vs live: ");
    PB_CHECK(p != NULL);
    if (!p)
        return;
    double cov;
    PB_CHECK(sscanf(p, "# max_abs_diff baked vs live: %lf (channels), %lf (coverage); %ld of", diff,
                    &cov, coarser) == 3);
}

static const char *grid_scene(const char *dir)
{
    /* max_res 16: every quad gets K = 4 (the close-up view's quads) or
     * less; level 2 is at or below every quad's K */
    return bf_write_scene(dir, 4, 64, 128, 0.0, 16);
}

/* A run that bakes into a temporary directory: the summary line, the
 * baked values within half precision of the live ones (level 2 is baked
 * for every quad, so they are stored texels), and the temporary directory
 * gone afterwards. */
PB_TEST(shade_temporary_bake)
{
    const char *dir = pt_temp_dir();
    char args[2048];
    snprintf(args, sizeof args,
             "bench shade '%s' --subdiv grid --var Cs --level 2 --repeat 1 --threads 2",
             grid_scene(dir));
    int status = -1;
    char *out = run_cli(dir, args, &status, NULL);
    PB_CHECK(status == 0);
    PB_CHECK(out != NULL);
    if (!out)
        return;
    check_summary(out);
    double diff;
    long coarser;
    parse_diff(out, &diff, &coarser);
    PB_CHECK(coarser == 0);
    /* half: 11 significant bits; the paint is below 2.5 */
    PB_CHECK(diff >= 0 && diff <= 2.5 * 0x1p-11);
    PB_CHECK_STR_CONTAINS(out, "# warm-up: one untimed pass");
    PB_CHECK_STR_CONTAINS(out, "16 quads (0 holes left out)");
    const char *tmp = strstr(out, "/tmp/paintbake-bench-");
    PB_CHECK(tmp != NULL);
    if (tmp) {
        char path[256];
        size_t n = strcspn(tmp, " \n");
        snprintf(path, sizeof path, "%.*s", (int)n, tmp);
        struct stat st;
        PB_CHECK(stat(path, &st) != 0); /* removed at the end */
    }
    free(out);
}

/* --keep DIR leaves a readable bake; --baked DIR then uses it without
 * baking, in the vertices mode too. */
PB_TEST(shade_keep_then_baked)
{
    const char *dir = pt_temp_dir();
    const char *scene = grid_scene(dir);
    char keep[600], args[2048], manifest[700];
    snprintf(keep, sizeof keep, "%s/kept", dir);
    snprintf(args, sizeof args,
             "bench shade '%s' --subdiv grid --var m --level 1 --repeat 2 --threads 1 --median "
             "--vertices --keep '%s'",
             scene, keep);
    int status = -1;
    char *out = run_cli(dir, args, &status, NULL);
    PB_CHECK(status == 0);
    if (out)
        check_summary(out);
    free(out);
    snprintf(manifest, sizeof manifest, "%s/manifest.json", keep);
    struct stat st;
    PB_CHECK(stat(manifest, &st) == 0);

    snprintf(args, sizeof args,
             "bench shade '%s' --subdiv grid --var m --level 1 --repeat 1 --vertices --baked '%s'",
             scene, keep);
    out = run_cli(dir, args, &status, NULL);
    PB_CHECK(status == 0);
    if (!out)
        return;
    check_summary(out);
    PB_CHECK_STR_CONTAINS(out, "(given with --baked)");
    PB_CHECK(strstr(out, "# baked 16 quads") == NULL); /* nothing baked this time */
    double diff;
    long coarser;
    parse_diff(out, &diff, &coarser);
    PB_CHECK(coarser == 0);
    PB_CHECK(diff >= 0 && diff <= 2.5 * 0x1p-11);
    free(out);

    /* a rate between two levels: interpolated, said so; the values stay
     * within the paint's range of the live ones */
    snprintf(args, sizeof args,
             "bench shade '%s' --subdiv grid --var Cs --rate 3 --repeat 1 --baked '%s'", scene,
             keep);
    out = run_cli(dir, args, &status, NULL);
    PB_CHECK(status == 0);
    if (!out)
        return;
    check_summary(out);
    PB_CHECK_STR_CONTAINS(out, "rate 3 (between two levels");
    PB_CHECK_STR_CONTAINS(out, "interpolated everywhere");
    parse_diff(out, &diff, &coarser);
    PB_CHECK(diff >= 0 && diff < 0.5);
    free(out);
}

/* Usage errors exit 2 and bad input exits 1, both before any output line
 * a script could mistake for a result. */
PB_TEST(shade_errors)
{
    const char *dir = pt_temp_dir();
    char scene[512]; /* bf_write_scene's buffer is reused below */
    snprintf(scene, sizeof scene, "%s", grid_scene(dir));
    static const char *const usage[] = {
        "bench",
        "bench frobnicate",
        "bench shade",
        "bench shade '%s' --var Cs --level 2",
        "bench shade '%s' --subdiv grid --level 2",
        "bench shade '%s' --subdiv grid --var Cs",
        "bench shade '%s' --subdiv grid --var Cs --level 13",
        "bench shade '%s' --subdiv grid --var Cs --level 2 --repeat 0",
        "bench shade '%s' --subdiv grid --var Cs --level 2 --baked a --keep b",
        "bench shade '%s' --subdiv grid --var Cs --level 2 --bogus",
        "bench shade '%s' --subdiv grid --var Cs --level 2 --rate 3",
        "bench shade '%s' --subdiv grid --var Cs --rate 0",
    };
    for (size_t i = 0; i < sizeof usage / sizeof usage[0]; i++) {
        char args[2048];
        snprintf(args, sizeof args, usage[i], scene);
        int status = -1;
        char *err = NULL;
        char *out = run_cli(dir, args, &status, &err);
        if (status != 2)
            fprintf(stderr, "'%s': exit %d\n", args, status);
        PB_CHECK(status == 2);
        PB_CHECK(out && strstr(out, "ratio=") == NULL);
        PB_CHECK_STR_CONTAINS(err, "paintbake bench");
        free(out);
        free(err);
    }

    char args[2048];
    int status = -1;
    char *err = NULL;
    snprintf(args, sizeof args, "bench shade '%s' --subdiv nope --var Cs --level 1", scene);
    char *out = run_cli(dir, args, &status, &err);
    PB_CHECK(status == 1);
    PB_CHECK_STR_CONTAINS(err, "nope");
    free(out);
    free(err);

    /* a bake of another scene (a 3 x 3 grid): refused, naming the bake */
    const char *other = pt_temp_dir();
    pb_scene *small = pt_read_scene_file(bf_write_scene(other, 3, 64, 128, 0.0, 16));
    PB_CHECK(small != NULL);
    char bake[600];
    snprintf(bake, sizeof bake, "%s/out", other);
    pb_bake_stats st;
    PB_CHECK(small && bf_bake(small, NULL, bake, &st));
    pb_scene_destroy(small);
    snprintf(args, sizeof args, "bench shade '%s' --subdiv grid --var Cs --level 1 --baked '%s'",
             scene, bake);
    out = run_cli(dir, args, &status, &err);
    PB_CHECK(status == 1);
    PB_CHECK_STR_CONTAINS(err, "the bake is not of this scene");
    PB_CHECK(out && strstr(out, "ratio=") == NULL);
    free(out);
    free(err);
}

/* --help: on standard output, every option and the summary line's format
 * named, exit 0, even after a scene that does not exist. */
PB_TEST(shade_help)
{
    const char *dir = pt_temp_dir();
    static const char *const forms[] = {"bench --help", "bench shade --help",
                                        "bench shade /nonexistent.json --level 2 --help"};
    for (size_t i = 0; i < sizeof forms / sizeof forms[0]; i++) {
        int status = -1;
        char *err = NULL;
        char *out = run_cli(dir, forms[i], &status, &err);
        PB_CHECK(status == 0);
        PB_CHECK(err && err[0] == '\0');
        static const char *const words[] = {"usage: paintbake bench shade",
                                            "--subdiv",
                                            "--var",
                                            "--level",
                                            "--rate",
                                            "--baked",
                                            "--keep",
                                            "--vertices",
                                            "--threads",
                                            "--repeat",
                                            "--median",
                                            "--cache-mb",
                                            "live_ns_per_mp=X baked_ns_per_mp=Y ratio=Z"};
        for (size_t w = 0; w < sizeof words / sizeof words[0]; w++)
            PB_CHECK_STR_CONTAINS(out, words[w]);
        free(out);
        free(err);
    }
    int status = -1;
    char *out = run_cli(dir, "--help", &status, NULL);
    PB_CHECK(status == 0);
    PB_CHECK_STR_CONTAINS(out, "bench");
    free(out);
}

/* `paintbake bench bake` on the grid scene (2 views): the summary line in
 * its documented format, the floor's lookup count (at most one per texel
 * per view: the grid has 2) and the temporary bake removed; no timing is
 * asserted. */
PB_TEST(bake_floor)
{
    const char *dir = pt_temp_dir();
    char args[2048];
    snprintf(args, sizeof args, "bench bake '%s' --threads 2", grid_scene(dir));
    int status = -1;
    char *out = run_cli(dir, args, &status, NULL);
    PB_CHECK(status == 0);
    PB_CHECK(out != NULL);
    if (!out)
        return;
    char line[512];
    PB_CHECK(last_line(out, line, sizeof line));
    double bake = 0, bake_cpu = 0, floor_cpu = 0, ratio = 0, wall_ratio = 0, eff = 0, share = -1,
           rss = 0;
    int used = 0;
    PB_CHECK(sscanf(line,
                    "bake_s=%lf bake_cpu_s=%lf floor_cpu_s=%lf ratio=%lf wall_ratio=%lf "
                    "parallel_efficiency=%lf depth_share=%lf peak_rss_mb=%lf%n",
                    &bake, &bake_cpu, &floor_cpu, &ratio, &wall_ratio, &eff, &share, &rss,
                    &used) == 8);
    PB_CHECK(used == (int)strlen(line));
    PB_CHECK(bake > 0 && bake_cpu > 0 && floor_cpu > 0 && eff > 0 && rss > 0);
    PB_CHECK(share >= 0 && share < 1);
    if (floor_cpu > 0)
        PB_CHECK_NEAR(ratio / (bake_cpu / floor_cpu), 1.0, 2e-3);
    unsigned long long lookups = 0, texels = 0;
    const char *f = strstr(out, "# floor: ");
    PB_CHECK(f && sscanf(f, "# floor: %llu paint lookups for %llu texels", &lookups, &texels) == 2);
    PB_CHECK(lookups > 0 && lookups <= 2 * texels);
    PB_CHECK_STR_CONTAINS(out, "# memory: peak RSS");
    PB_CHECK_STR_CONTAINS(out, "# parallel efficiency (CPU time)");
    const char *tmp = strstr(out, "/tmp/paintbake-bench-");
    PB_CHECK(tmp == NULL); /* the temporary bake is not named, and removed */
    free(out);

    /* --keep, then --baked on that bake: the floor alone, the same lookups
     * (the shading is deterministic) */
    char keep[600];
    snprintf(keep, sizeof keep, "%s/kept", dir);
    snprintf(args, sizeof args, "bench bake '%s' --threads 2 --no-serial --keep '%s'",
             grid_scene(dir), keep);
    out = run_cli(dir, args, &status, NULL);
    PB_CHECK(status == 0);
    unsigned long long kept_lookups = 0, kept_texels = 0;
    f = out ? strstr(out, "# floor: ") : NULL;
    PB_CHECK(f && sscanf(f, "# floor: %llu paint lookups for %llu texels", &kept_lookups,
                         &kept_texels) == 2);
    PB_CHECK(kept_lookups == lookups && kept_texels == texels);
    free(out);
    snprintf(args, sizeof args, "bench bake '%s' --threads 1 --baked '%s'", grid_scene(dir), keep);
    out = run_cli(dir, args, &status, NULL);
    PB_CHECK(status == 0);
    double floor_only = 0;
    unsigned long long baked_lookups = 0, baked_texels = 0;
    PB_CHECK(out && last_line(out, line, sizeof line));
    PB_CHECK(sscanf(line, "floor_cpu_s=%lf lookups=%llu texels=%llu", &floor_only, &baked_lookups,
                    &baked_texels) == 3);
    PB_CHECK(floor_only > 0 && baked_lookups == lookups && baked_texels == texels);
    free(out);
}

int main(int argc, char **argv)
{
    (void)bf_check_values; /* the fixture's baker check, not needed here */
    return pb_test_main(argc, argv);
}
