/* `paintbake eval` and `paintbake views` end to end: output format and
 * order against the dicing conventions, values against the constant paint
 * of the scene, identical output for any thread count, error and usage exit
 * codes, and the views' PNG files. */
#include "paint_fixture.h"
#include "test_util.h"

#include <sys/wait.h>

/* Runs the CLI with `args`; stdout to DIR/out.txt, stderr to DIR/err.txt. */
static int run_cli(const char *dir, const char *args)
{
    char cmd[4096];
    snprintf(cmd, sizeof cmd, "'%s' %s >'%s/out.txt' 2>'%s/err.txt'", PB_CLI_PATH, args, dir, dir);
    int st = system(cmd);
    return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

static const double zero3[3] = {0, 0, 0};

/* A 4x4 grid, frontal view painting a constant 0.6 on "m"; "k" unpainted. */
static const char *cli_scene(void)
{
    const char *dir = pt_temp_dir();
    pt_write_grid_obj(dir, "grid.obj", 4, 1.0, 0.0, zero3);
    float v = 0.6f;
    pt_write_image(dir, "m.exr", 128, 128, 1, pt_const_fn, &v, 0);
    pt_write_text(dir, "scene.json",
                  "{\"paintbake\": 1, \"variables\": [{\"name\": \"m\", \"channels\": 1}, "
                  "{\"name\": \"k\", \"channels\": 2, \"default\": [0.25, 0.5]}],\n"
                  " \"subdivs\": [{\"name\": \"grid\", \"mesh\": \"grid.obj\", \"poses\": "
                  "[{\"name\": \"ref\", \"views\": [\n"
                  "  {\"name\": \"front\", \"camera\": {\"eye\": [0,0,5], \"look_at\": [0,0,0], "
                  "\"fov_y_deg\": 30}, \"paint\": {\"m\": \"m.exr\"}}]}]}]}\n");
    return dir;
}

PB_TEST(eval_output_format)
{
    const char *dir = cli_scene();
    char args[1024];
    snprintf(args, sizeof args, "eval '%s/scene.json' --subdiv grid --var m --rate 3", dir);
    PB_CHECK(run_cli(dir, args) == 0);
    char path[512];
    snprintf(path, sizeof path, "%s/out.txt", dir);
    char *text = pt_read_file(path, NULL);
    PB_CHECK(text != NULL);
    if (!text)
        return;
    const char *header = "# paintbake paint: subdiv=grid var=m channels=1 rate=3 mode=centers\n";
    PB_CHECK(strncmp(text, header, strlen(header)) == 0);
    char *line = strchr(text, '\n') + 1;
    size_t lines = 0;
    for (uint32_t ptex = 0; ptex < 16; ptex++)
        for (size_t k = 0; k < 9; k++) {
            unsigned face;
            double u, v, value, cov;
            char extra;
            int n = sscanf(line, "%u %lf %lf %lf %lf%c", &face, &u, &v, &value, &cov, &extra);
            PB_CHECK(n == 6 && extra == '\n');
            double eu, ev;
            pb_grid_point_uv(3, PB_SAMPLE_CENTERS, k, &eu, &ev);
            PB_CHECK(face == ptex);
            PB_CHECK_NEAR(u, eu, 1e-9);
            PB_CHECK_NEAR(v, ev, 1e-9);
            PB_CHECK_NEAR(value, 0.6f, 1e-7);
            PB_CHECK_NEAR(cov, 1.0, 1e-7);
            char *next = strchr(line, '\n');
            if (!next)
                break;
            line = next + 1;
            lines++;
        }
    PB_CHECK(lines == 144 && *line == '\0');
    free(text);

    /* an unpainted 2-channel variable: its default, coverage 0, 6 fields */
    snprintf(args, sizeof args, "eval '%s/scene.json' --subdiv grid --var k --level 1 --vertices",
             dir);
    PB_CHECK(run_cli(dir, args) == 0);
    text = pt_read_file(path, NULL);
    PB_CHECK(text != NULL);
    if (!text)
        return;
    PB_CHECK_STR_CONTAINS(text, "channels=2 rate=2 mode=vertices\n");
    PB_CHECK_STR_CONTAINS(text, "\n0 0 0 0.25 0.5 0\n0 0.5 0 0.25 0.5 0\n");
    PB_CHECK_STR_CONTAINS(text, "\n15 1 1 0.25 0.5 0\n");
    size_t count = 0;
    for (char *p = text; *p; p++)
        count += *p == '\n';
    PB_CHECK(count == 1 + 16 * 9);
    free(text);
}

/* The order of `paintbake eval` is that of `paintbake dice` on the same
 * mesh: a pentagon (5 ptex faces), a hole and a quad; the (ptexface, u, v)
 * columns and the '# hole' lines must match line for line. */
PB_TEST(eval_order_matches_dice)
{
    const char *dir = pt_temp_dir();
    pt_write_text(dir, "mixed.obj",
                  "v 0 0 0\nv 1 0 0\nv 1.3 0.8 0\nv 0.5 1.3 0\nv -0.3 0.8 0\nv 1 -1 0\n"
                  "v 0 -1 0\nv 2 0 0\nv 2 -1 0\n"
                  "f 1 2 3 4 5\nf 7 6 2 1\nf 6 9 8 2\nt hole 1/0/0 1\n");
    float v = 0.5f;
    pt_write_image(dir, "p.exr", 64, 64, 1, pt_const_fn, &v, 0);
    pt_write_text(dir, "scene.json",
                  "{\"paintbake\": 1, \"variables\": [{\"name\": \"m\", \"channels\": 1}],\n"
                  " \"subdivs\": [{\"name\": \"mixed\", \"mesh\": \"mixed.obj\", \"poses\": "
                  "[{\"name\": \"ref\", \"views\": [\n"
                  "  {\"name\": \"front\", \"camera\": {\"eye\": [0.5,0,5], \"look_at\": "
                  "[0.5,0,0], \"fov_y_deg\": 40}, \"paint\": {\"m\": \"p.exr\"}}]}]}]}\n");
    char args[1024], path[512];
    snprintf(args, sizeof args, "dice '%s/mixed.obj' --rate 3 -o '%s/dice.txt'", dir, dir);
    PB_CHECK(run_cli(dir, args) == 0);
    snprintf(args, sizeof args,
             "eval '%s/scene.json' --subdiv mixed --var m --rate 3 -o '%s/eval.txt'", dir, dir);
    PB_CHECK(run_cli(dir, args) == 0);
    snprintf(path, sizeof path, "%s/dice.txt", dir);
    char *dice = pt_read_file(path, NULL);
    snprintf(path, sizeof path, "%s/eval.txt", dir);
    char *eval = pt_read_file(path, NULL);
    PB_CHECK(dice && eval);
    if (!dice || !eval)
        return;
    PB_CHECK_STR_CONTAINS(eval, "\n# hole ptexface 5 controlface 1 subquad 0\n");
    /* skip each header line, then compare line by line */
    char *a = strchr(dice, '\n'), *b = strchr(eval, '\n');
    size_t lines = 0, holes = 0;
    while (a && b && a[1] && b[1]) {
        a++;
        b++;
        char *ea = strchr(a, '\n'), *eb = strchr(b, '\n');
        if (!ea || !eb)
            break;
        *ea = *eb = '\0';
        if (a[0] == '#') {
            PB_CHECK(strcmp(a, b) == 0);
            holes++;
        } else {
            unsigned fa, fb;
            char ua[64], va[64], ub[64], vb[64];
            PB_CHECK(sscanf(a, "%u %63s %63s", &fa, ua, va) == 3);
            PB_CHECK(sscanf(b, "%u %63s %63s", &fb, ub, vb) == 3);
            PB_CHECK(fa == fb && strcmp(ua, ub) == 0 && strcmp(va, vb) == 0);
            lines++;
        }
        a = ea;
        b = eb;
    }
    PB_CHECK(a && b && a[1] == '\0' && b[1] == '\0'); /* same length */
    PB_CHECK(lines == 6 * 9 && holes == 1);
    free(dice);
    free(eval);
}

PB_TEST(eval_threads_identical)
{
    const char *dir = cli_scene();
    char args[1024], path[512], saved[512];
    snprintf(args, sizeof args,
             "eval '%s/scene.json' --subdiv grid --var m --rate 7 --threads 1 -o '%s/one.txt'", dir,
             dir);
    PB_CHECK(run_cli(dir, args) == 0);
    snprintf(args, sizeof args,
             "eval '%s/scene.json' --subdiv=grid --var=m --rate=7 --threads=2 -o '%s/two.txt'", dir,
             dir);
    PB_CHECK(run_cli(dir, args) == 0);
    snprintf(path, sizeof path, "%s/one.txt", dir);
    snprintf(saved, sizeof saved, "%s/two.txt", dir);
    char *a = pt_read_file(path, NULL), *b = pt_read_file(saved, NULL);
    PB_CHECK(a && b && strlen(a) > 1000 && strcmp(a, b) == 0);
    free(a);
    free(b);
}

PB_TEST(eval_errors_and_usage)
{
    const char *dir = cli_scene();
    char args[1024], path[512];
    snprintf(path, sizeof path, "%s/err.txt", dir);
    snprintf(args, sizeof args, "eval '%s/scene.json' --subdiv nosuch --var m --level 2", dir);
    PB_CHECK(run_cli(dir, args) == 1);
    char *err = pt_read_file(path, NULL);
    PB_CHECK_STR_CONTAINS(err, "nosuch");
    free(err);
    snprintf(args, sizeof args, "eval '%s/scene.json' --subdiv grid --var Cs --level 2", dir);
    PB_CHECK(run_cli(dir, args) == 1);
    err = pt_read_file(path, NULL);
    PB_CHECK_STR_CONTAINS(err, "Cs");
    free(err);
    snprintf(args, sizeof args, "eval '%s/missing.json' --subdiv grid --var m --level 2", dir);
    PB_CHECK(run_cli(dir, args) == 1);
    const char *usage[] = {"--subdiv grid --level 2",
                           "--var m --level 2",
                           "--subdiv grid --var m",
                           "--subdiv grid --var m --level 2 --rate 3",
                           "--subdiv grid --var m --rate 0",
                           "--subdiv grid --var m --level 13",
                           "--subdiv grid --var m --level 2 --bogus",
                           "--subdiv grid --var m --level 2 --threads 0"};
    for (size_t i = 0; i < sizeof usage / sizeof usage[0]; i++) {
        snprintf(args, sizeof args, "eval '%s/scene.json' %s", dir, usage[i]);
        int code = run_cli(dir, args);
        if (code != 2)
            fprintf(stderr, "'%s' exited %d\n", usage[i], code);
        PB_CHECK(code == 2);
        snprintf(path, sizeof path, "%s/out.txt", dir);
        char *out = pt_read_file(path, NULL);
        PB_CHECK(out && out[0] == '\0'); /* nothing written on a usage error */
        free(out);
    }
    PB_CHECK(run_cli(dir, "eval --help") == 0);
}

PB_TEST(views_write_pngs)
{
    const char *dir = cli_scene();
    char args[1024], path[512];
    snprintf(args, sizeof args, "views '%s/scene.json' -o '%s/views'", dir, dir);
    PB_CHECK(run_cli(dir, args) == 0);
    snprintf(path, sizeof path, "%s/views/ref/front.png", dir);
    pb_image *img = NULL;
    PB_CHECK(pb_image_read(path, NULL, &img, NULL) == PB_OK);
    if (!img)
        return;
    PB_CHECK(img->width == 128 && img->height == 128 && img->channels == 2);
    const float *centre = img->pixels + (64 * 128 + 64) * 2;
    PB_CHECK_NEAR(centre[1], 1.0, 1e-6);      /* covered */
    PB_CHECK(centre[0] > 0.95f);              /* facing the light at the camera */
    PB_CHECK_NEAR(img->pixels[1], 0.0, 1e-6); /* corner: background, transparent */
    pb_image_destroy(img);
    snprintf(args, sizeof args, "views '%s/scene.json'", dir);
    PB_CHECK(run_cli(dir, args) == 2);
}

int main(int argc, char **argv)
{
    return pb_test_main(argc, argv);
}
