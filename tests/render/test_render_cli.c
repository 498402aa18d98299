/* `paintbake render` end to end: the PNG is a valid 8-bit sRGB RGBA file of
 * the requested size (read back by the library and by OpenImageIO's iinfo)
 * holding the library's render; EXR likewise; --baked against --live; the
 * same image for any --threads; --pose and --mesh draw other poses with the
 * paint of the reference pose; and every usage and input error exits 2 or 1
 * without writing the image. */
#include "render_fixture.h"

#include <sys/wait.h>

/* Runs `paintbake ARGS` in `dir`; stdout to out.txt, stderr to err.txt. */
static int run_cli(const char *dir, const char *args)
{
    char cmd[4096];
    snprintf(cmd, sizeof cmd, "cd '%s' && '%s' %s >out.txt 2>err.txt", dir, PB_CLI_PATH, args);
    int st = system(cmd);
    return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

static char *dir_file(const char *dir, const char *name)
{
    static char path[8][600];
    static int next;
    char *p = path[next++ % 8];
    snprintf(p, sizeof path[0], "%s/%s", dir, name);
    return p;
}

static pb_image *read_image(const char *path)
{
    pb_image *img = NULL;
    pb_error err;
    if (pb_image_read(path, NULL, &img, &err) != PB_OK) {
        char buf[2048];
        fprintf(stderr, "read: %s\n", pb_error_format(&err, buf, sizeof buf));
        return NULL;
    }
    return img;
}

static int exists(const char *path)
{
    FILE *f = fopen(path, "rb");
    if (f)
        fclose(f);
    return f != NULL;
}

/* The flat scene plus a second pose "moved": the grid moved by (0.5, 0.25,
 * -0.5), with no views; moved.obj is that mesh and bad.obj has a vertex
 * fewer. */
static const char *cli_scene(void)
{
    const char *dir = pt_temp_dir();
    rf_write_flat_scene(dir);
    const double d[3] = {0.5, 0.25, -0.5};
    pt_write_grid_obj(dir, "moved.obj", 4, 1.0, 0.0, d);
    pt_write_text(dir, "bad.obj", "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n");
    char *json = pt_read_file(dir_file(dir, "scene.json"), NULL);
    PB_CHECK(json != NULL);
    if (!json)
        return dir;
    /* add the second pose after the first one's views */
    const char *anchor = "]}]}],";
    char *at = strstr(json, anchor);
    PB_CHECK(at != NULL);
    if (at) {
        char out[8192];
        snprintf(out, sizeof out,
                 "%.*s]}, {\"name\": \"moved\", \"mesh\": \"moved.obj\", "
                 "\"views\": []}]}],%s",
                 (int)(at - json), json, at + strlen(anchor));
        pt_write_text(dir, "scene.json", out);
    }
    free(json);
    return dir;
}

/* The PNG holds the library's image, sRGB-encoded and rounded to 8 bits;
 * its size and channels are as asked, for the library and for iinfo. */
PB_TEST(png_is_the_render)
{
    const char *dir = cli_scene();
    PB_CHECK(run_cli(dir, "render scene.json --subdiv grid --var Cs --live --view front "
                          "--width 100 --height 90 --unlit -o out.png") == 0);
    char *summary = pt_read_file(dir_file(dir, "out.txt"), NULL);
    PB_CHECK_STR_CONTAINS(summary, "rendered 100x90: 16 quads drawn");
    PB_CHECK_STR_CONTAINS(summary, "points shaded, rates ");
    PB_CHECK_STR_CONTAINS(summary, " s (thread-seconds)");
    free(summary);
    pb_image *png = read_image(dir_file(dir, "out.png"));
    PB_CHECK(png && png->width == 100 && png->height == 90 && png->channels == 4);

    pb_scene *scene = pt_read_scene_file(dir_file(dir, "scene.json"));
    pb_shader *live = pt_live(scene);
    pb_image *lib = NULL;
    if (live) {
        pb_render_options o;
        memset(&o, 0, sizeof o);
        o.camera = scene->subdivs[0].poses[0].views[0].camera;
        o.width = 100;
        o.height = 90;
        o.lighting = PB_RENDER_UNLIT;
        lib = rf_render(scene->subdivs[0].poses[0].subdiv, live, 0, &o, NULL);
    }
    PB_CHECK(lib != NULL);
    if (png && lib && png->width == 100 && png->height == 90 && png->channels == 4) {
        size_t bad = 0;
        for (size_t k = 0; k < (size_t)100 * 90 * 4; k++) {
            float v = lib->pixels[k];
            double want = (k % 4 == 3 ? v : pb_linear_to_srgb(v)) * 255.0;
            if (fabs(png->pixels[k] * 255.0 - want) > 0.5 + 1e-3)
                bad++;
        }
        PB_CHECK(bad == 0);
        PB_CHECK(rf_covered(lib) > 3000);
    }
    if (PB_IINFO[0]) {
        char cmd[1200];
        snprintf(cmd, sizeof cmd, "'%s' -v '%s' > '%s' 2>&1", PB_IINFO, dir_file(dir, "out.png"),
                 dir_file(dir, "iinfo.txt"));
        PB_CHECK(system(cmd) == 0);
        char *info = pt_read_file(dir_file(dir, "iinfo.txt"), NULL);
        PB_CHECK_STR_CONTAINS(info, "100 x   90, 4 channel, uint8 png");
        PB_CHECK_STR_CONTAINS(info, "R, G, B, A");
        PB_CHECK_STR_CONTAINS(info, "sRGB");
        free(info);
    } else {
        fprintf(stderr, "iinfo not found: OpenImageIO's view not checked\n");
    }
    pb_image_destroy(lib);
    pb_image_destroy(png);
    pb_shader_destroy(live);
    pb_scene_destroy(scene);
}

/* EXR: linear half RGBA of the same render. */
PB_TEST(exr_is_the_render)
{
    const char *dir = cli_scene();
    PB_CHECK(run_cli(dir, "render scene.json --subdiv grid --var Cs --live --view front -o a.png "
                          "--threads 1") == 0);
    PB_CHECK(run_cli(dir, "render scene.json --subdiv grid --var Cs --live --view front -o a.exr "
                          "--threads 2") == 0);
    pb_image *png = read_image(dir_file(dir, "a.png"));
    pb_image *exr = read_image(dir_file(dir, "a.exr"));
    PB_CHECK(png && exr && exr->width == RF_SIZE && exr->height == RF_SIZE && exr->channels == 4);
    if (png && exr && exr->channels == 4) {
        size_t bad = 0;
        for (size_t p = 0; p < (size_t)RF_SIZE * RF_SIZE; p++) {
            if (exr->pixels[4 * p + 3] != png->pixels[4 * p + 3])
                bad++;
            if (exr->pixels[4 * p + 3] != 1.0f)
                continue;
            for (int c = 0; c < 3; c++) {
                double want = pb_linear_to_srgb(exr->pixels[4 * p + c]) * 255.0;
                if (fabs(png->pixels[4 * p + c] * 255.0 - want) > 0.5 + 0.3) /* half rounding */
                    bad++;
            }
        }
        PB_CHECK(bad == 0);
    }
    pb_image_destroy(png);
    pb_image_destroy(exr);
}

static double png_psnr(const char *a_path, const char *b_path, size_t *covered)
{
    pb_image *a = read_image(a_path), *b = read_image(b_path);
    double psnr = 0.0;
    if (a && b && a->channels == 4 && b->channels == 4 && a->width == b->width &&
        a->height == b->height) {
        pb_image_srgb_to_linear(a, 3);
        pb_image_srgb_to_linear(b, 3);
        psnr = rf_psnr(a, b->pixels, 4, 2, NULL, covered);
    }
    pb_image_destroy(a);
    pb_image_destroy(b);
    return psnr;
}

/* --baked against --live through the files (see test_render.c for the
 * bound), and the same bytes for 1 and 3 threads. */
PB_TEST(baked_and_live_agree)
{
    const char *dir = cli_scene();
    PB_CHECK(run_cli(dir, "bake scene.json -o bake --quiet --threads 2") == 0);
    const char *cam = "--camera 1.5,-2,3.5,0.1,0.1,0,0,1,0,40 --width 160 --height 120";
    char args[1024];
    snprintf(args, sizeof args, "render scene.json --subdiv grid --var Cs --live %s -o live.png",
             cam);
    PB_CHECK(run_cli(dir, args) == 0);
    snprintf(args, sizeof args,
             "render scene.json --subdiv grid --var Cs --baked bake %s -o baked.png --threads 1",
             cam);
    PB_CHECK(run_cli(dir, args) == 0);
    snprintf(args, sizeof args,
             "render scene.json --subdiv grid --var Cs --baked bake %s -o baked3.png --threads 3",
             cam);
    PB_CHECK(run_cli(dir, args) == 0);
    size_t n = 0;
    double psnr = png_psnr(dir_file(dir, "live.png"), dir_file(dir, "baked.png"), &n);
    fprintf(stderr, "CLI baked vs live: %.2f dB over %zu pixels\n", psnr, n);
    PB_CHECK(n > 2000);
    PB_CHECK(psnr >= 42.0);
    char cmd[1400];
    snprintf(cmd, sizeof cmd, "cmp -s '%s' '%s'", dir_file(dir, "baked.png"),
             dir_file(dir, "baked3.png"));
    PB_CHECK(system(cmd) == 0);
}

/* --pose moved and --mesh moved.obj, each with the camera moved along,
 * draw the image of the reference pose: the paint stays on the surface. */
PB_TEST(pose_and_mesh_keep_the_paint)
{
    const char *dir = cli_scene();
    PB_CHECK(run_cli(dir,
                     "render scene.json --subdiv grid --var Cs --live --unlit "
                     "--camera 0,0,5,0,0,0,0,1,0,30 --width 128 --height 128 -o ref.png") == 0);
    PB_CHECK(run_cli(dir, "render scene.json --subdiv grid --var Cs --live --unlit --pose moved "
                          "--camera 0.5,0.25,4.5,0.5,0.25,-0.5,0,1,0,30 --width 128 --height 128 "
                          "-o pose.png") == 0);
    PB_CHECK(run_cli(dir, "render scene.json --subdiv grid --var Cs --live --unlit "
                          "--mesh moved.obj --camera 0.5,0.25,4.5,0.5,0.25,-0.5,0,1,0,30 "
                          "--width 128 --height 128 -o mesh.png") == 0);
    /* the moved pose through the reference camera: the paint moved away */
    PB_CHECK(run_cli(dir, "render scene.json --subdiv grid --var Cs --live --unlit --pose moved "
                          "--view front -o moved_front.png") == 1);
    PB_CHECK(run_cli(dir,
                     "render scene.json --subdiv grid --var Cs --live --unlit --mesh moved.obj "
                     "--view front -o moved_front.png") == 0);
    size_t n = 0;
    PB_CHECK(png_psnr(dir_file(dir, "ref.png"), dir_file(dir, "pose.png"), &n) >= 50.0);
    PB_CHECK(n > 80 * 80);
    PB_CHECK(png_psnr(dir_file(dir, "ref.png"), dir_file(dir, "mesh.png"), &n) >= 50.0);
    PB_CHECK(png_psnr(dir_file(dir, "ref.png"), dir_file(dir, "moved_front.png"), &n) < 25.0);
}

/* DIR/FROM followed by `tags`, into DIR/TO (which may be FROM). */
static void write_with_tags(const char *dir, const char *from, const char *to, const char *tags)
{
    char *obj = pt_read_file(dir_file(dir, from), NULL);
    PB_CHECK(obj != NULL);
    char text[16384];
    snprintf(text, sizeof text, "%s%s", obj ? obj : "", tags);
    pt_write_text(dir, to, text);
    free(obj);
}

/* Runs a render of the moved grid as --mesh MESH into IMAGE (exit 0 expected)
 * and returns its stderr (free it); *summary gets stdout's first line. */
static char *render_mesh(const char *dir, const char *mesh, const char *image, char *summary,
                         size_t summary_size)
{
    char args[1024];
    snprintf(args, sizeof args,
             "render scene.json --subdiv grid --var Cs --live --unlit --mesh %s "
             "--camera 0.5,0.25,4.5,0.5,0.25,-0.5,0,1,0,30 --width 64 --height 64 -o %s",
             mesh, image);
    PB_CHECK(run_cli(dir, args) == 0);
    char *out = pt_read_file(dir_file(dir, "out.txt"), NULL);
    snprintf(summary, summary_size, "%s", out ? out : "");
    free(out);
    return pt_read_file(dir_file(dir, "err.txt"), NULL);
}

/* --mesh with tags of its own (an interior crease and a hole): drawn with
 * the subdiv's tags (none), so no hole and the very image of the untagged
 * mesh, with one warning naming the file; the untagged mesh warns of
 * nothing. */
PB_TEST(mesh_tags_differ_warns)
{
    const char *dir = cli_scene();
    write_with_tags(dir, "moved.obj", "tagged.obj", "t crease 2/1/0 6 7 10\nt hole 1/0/0 5\n");
    char summary[1024];
    char *err = render_mesh(dir, "moved.obj", "plain.png", summary, sizeof summary);
    PB_CHECK(err && strcmp(err, "") == 0);
    free(err);
    err = render_mesh(dir, "tagged.obj", "tagged.png", summary, sizeof summary);
    PB_CHECK(err && strcmp(err, "paintbake: warning: tagged.obj: the subdivision tags (creases, "
                                "corners, holes, settings) differ from those of subdiv 'grid' "
                                "(grid.obj); the subdiv's tags are used\n") == 0);
    if (err && !strstr(err, "the subdiv's tags are used"))
        fprintf(stderr, "  stderr: %s", err);
    free(err);
    PB_CHECK_STR_CONTAINS(summary, "16 quads drawn");
    PB_CHECK_STR_CONTAINS(summary, " 0 holes)");
    char cmd[1400];
    snprintf(cmd, sizeof cmd, "cmp -s '%s' '%s'", dir_file(dir, "plain.png"),
             dir_file(dir, "tagged.png"));
    PB_CHECK(system(cmd) == 0);
}

/* A subdiv with tags and a --mesh with the same ones, in another order and
 * a crease given the other way round: no warning, and the subdiv's hole is
 * there; a --mesh without them warns. */
PB_TEST(mesh_same_tags_no_warning)
{
    const char *dir = pt_temp_dir();
    rf_write_flat_scene(dir);
    const double d[3] = {0.5, 0.25, -0.5};
    pt_write_grid_obj(dir, "moved.obj", 4, 1.0, 0.0, d);
    write_with_tags(dir, "grid.obj", "grid.obj",
                    "t crease 2/1/0 6 7 10\nt crease 2/1/0 12 13 2\nt hole 1/0/0 5\n");
    write_with_tags(dir, "moved.obj", "same.obj",
                    "t hole 1/0/0 5\nt crease 2/1/0 13 12 2\nt crease 2/1/0 7 6 10\n");
    char summary[1024];
    char *err = render_mesh(dir, "same.obj", "same.png", summary, sizeof summary);
    PB_CHECK(err && strcmp(err, "") == 0);
    if (err && err[0])
        fprintf(stderr, "  stderr: %s", err);
    free(err);
    PB_CHECK_STR_CONTAINS(summary, "15 quads drawn");
    PB_CHECK_STR_CONTAINS(summary, " 1 hole)");
    err = render_mesh(dir, "moved.obj", "moved.png", summary, sizeof summary);
    PB_CHECK_STR_CONTAINS(err, "paintbake: warning: moved.obj: the subdivision tags");
    free(err);
    PB_CHECK_STR_CONTAINS(summary, " 1 hole)");
}

typedef struct bad_case {
    const char *args;
    int exit_code;
    const char *message;
} bad_case;

/* Usage errors exit 2, bad input 1; neither writes the image. */
PB_TEST(errors_write_nothing)
{
    const char *dir = cli_scene();
    PB_CHECK(run_cli(dir, "bake scene.json -o bake --quiet --threads 2") == 0);
    const bad_case cases[] = {
        {"--subdiv nope --var Cs --live --view front", 1, "no subdiv named 'nope'"},
        {"--subdiv grid --var Kd --live --view front", 1, "no variable named 'Kd'"},
        {"--subdiv grid --var Kd --baked bake --view front", 1, "no variable named 'Kd'"},
        {"--subdiv grid --var Cs --live --pose nope --view front", 1, "no pose named 'nope'"},
        {"--subdiv grid --var Cs --live --view back", 1, "has a view named 'back'"},
        {"--subdiv grid --var Cs --live --view front --mesh bad.obj", 1,
         "bad.obj: --mesh does not have the topology of subdiv 'grid'"},
        {"--subdiv grid --var Cs --live --view front --mesh missing.obj", 1, "missing.obj"},
        {"--subdiv grid --var Cs --baked nobake --view front", 1, "nobake"},
        {"--subdiv grid --var Cs --live --camera 0,0,5,0,0,5,0,1,0,30 --width 8 --height 8", 2,
         "--camera"},
        {"--subdiv grid --var Cs --live --camera 0,0,5,0,0,0,0,1,0 --width 8 --height 8", 2,
         "--camera: 9 numbers"},
        {"--subdiv grid --var Cs --live --camera 0,0,5,0,0,0,0,1,0,180 --width 8 --height 8", 2,
         "--camera"},
        {"--subdiv grid --var Cs --live --camera 0,0,5,0,0,0,0,1,0,x --width 8 --height 8", 2,
         "'x' is not a number"},
        {"--subdiv grid --var Cs --live --camera 0,0,5,0,0,0,0,1,0,30", 2, "--width"},
        {"--subdiv grid --var Cs --live --baked bake --view front", 2, "--live or --baked"},
        {"--subdiv grid --var Cs --view front", 2, "--live or --baked"},
        {"--subdiv grid --var Cs --live", 2, "--view NAME or --camera"},
        {"--subdiv grid --var Cs --live --view front --pose ref --mesh moved.obj", 2,
         "--pose or --mesh"},
        {"--subdiv grid --var Cs --live --view front --threads 0", 2, "--threads"},
        {"--subdiv grid --var Cs --live --view front --mp-size 0", 2, "--mp-size"},
        {"--var Cs --live --view front", 2, "--subdiv NAME is required"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        char args[1024];
        snprintf(args, sizeof args, "render scene.json %s -o img.png", cases[i].args);
        int code = run_cli(dir, args);
        char *err = pt_read_file(dir_file(dir, "err.txt"), NULL);
        if (code != cases[i].exit_code || !err || !strstr(err, cases[i].message))
            fprintf(stderr, "case %zu (%s): exit %d, stderr: %s", i, cases[i].args, code,
                    err ? err : "");
        PB_CHECK(code == cases[i].exit_code);
        PB_CHECK_STR_CONTAINS(err, cases[i].message);
        free(err);
        PB_CHECK(!exists(dir_file(dir, "img.png")));
    }
    /* no -o, and an output name that is neither .png nor .exr */
    PB_CHECK(run_cli(dir, "render scene.json --subdiv grid --var Cs --live --view front") == 2);
    PB_CHECK(run_cli(dir, "render scene.json --subdiv grid --var Cs --live --view front "
                          "-o img.tif") == 2);
    PB_CHECK(!exists(dir_file(dir, "img.tif")));
    /* an existing image survives a failed render */
    pt_write_text(dir, "img.png", "keep");
    PB_CHECK(run_cli(dir, "render scene.json --subdiv grid --var Cs --live --view back "
                          "-o img.png") == 1);
    char *kept = pt_read_file(dir_file(dir, "img.png"), NULL);
    PB_CHECK(kept && strcmp(kept, "keep") == 0);
    free(kept);
    /* --help */
    PB_CHECK(run_cli(dir, "render --help") == 0);
    char *help = pt_read_file(dir_file(dir, "out.txt"), NULL);
    PB_CHECK_STR_CONTAINS(help, "usage: paintbake render SCENE.json");
    free(help);
}

int main(int argc, char **argv)
{
    return pb_test_main(argc, argv);
}
