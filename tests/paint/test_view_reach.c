/* Views that see no quad of any subdiv receiving paint: the library's
 * check (pb_live_views_seen, the per-quad culling probe asked of whole
 * quads) on views aimed behind, beside and at the back of a plane, and at
 * an occluder only; and the warning `paintbake views`, `eval` and `bake`
 * print for them, an error with --strict that writes nothing. */
#include "paint_fixture.h"
#include "test_util.h"

#include <sys/stat.h>
#include <sys/wait.h>

#define CAMERA(eye, at) "\"camera\": {\"eye\": " eye ", \"look_at\": " at ", \"fov_y_deg\": 40}"
#define VIEW(name, eye, at)                                                                        \
    "{\"name\": \"" name "\", \"width\": 32, \"height\": 32, " CAMERA(eye, at) "}"

/* The plane `grid` (z = 0, facing +z, [-1,1]^2) and an occluder `hand`
 * (the same plane moved to x = 10); five views of pose `ref`. */
static const char *write_scene(const char *dir)
{
    const double zero[3] = {0, 0, 0}, far_x[3] = {10, 0, 0};
    pt_write_grid_obj(dir, "grid.obj", 4, 1.0, 0.0, zero);
    pt_write_grid_obj(dir, "hand.obj", 2, 1.0, 0.0, far_x);
    return pt_write_scene_json(
        dir,
        "{\"paintbake\": 2, \"variables\": [{\"name\": \"m\", \"channels\": 1}],\n"
        " \"subdivs\": [{\"name\": \"grid\", \"mesh\": \"grid.obj\"},\n"
        "  {\"name\": \"hand\", \"mesh\": \"hand.obj\", \"occluder_only\": true}],\n"
        " \"poses\": [{\"name\": \"ref\", \"views\": [\n"
        "  " VIEW(
            "front", "[0,0,5]",
            "[0,0,0]") ",\n"
                       "  " VIEW(
                           "away", "[0,0,5]",
                           "[0,0,10]") ",\n"
                                       "  " VIEW(
                                           "aside", "[0,0,5]",
                                           "[10,0,5]") ",\n"
                                                       "  " VIEW(
                                                           "back", "[0,0,-5]",
                                                           "[0,0,0]") ",\n"
                                                                      "  " VIEW(
                                                                          "hand_only", "[10,0,5]",
                                                                          "[10,0,0]") "]}]}\n");
}

PB_TEST(library_finds_the_blind_views)
{
    const char *dir = pt_temp_dir();
    pb_scene *scene = pt_read_scene_file(write_scene(dir));
    PB_CHECK(scene != NULL);
    if (!scene)
        return;
    PB_CHECK(scene->asset_view_count == 5);
    uint8_t seen[5] = {9, 9, 9, 9, 9};
    pb_error err;
    PB_CHECK(pb_live_views_seen(scene, seen, &err) == PB_OK);
    PB_CHECK(seen[0] == 1); /* front */
    PB_CHECK(seen[1] == 0); /* behind the camera */
    PB_CHECK(seen[2] == 0); /* outside the image */
    PB_CHECK(seen[3] == 0); /* the plane's back */
    PB_CHECK(seen[4] == 0); /* only the occluder, which receives no paint */
    pb_scene_destroy(scene);
}

/* A plane seen almost edge-on, past the feather's end angle (85 degrees by
 * default), paints nothing; a little inside it, it does. */
PB_TEST(library_counts_the_feather_end)
{
    const char *dir = pt_temp_dir();
    const double zero[3] = {0, 0, 0};
    pt_write_grid_obj(dir, "grid.obj", 4, 1.0, 0.0, zero);
    /* eyes at 88 and 80 degrees from the normal, 20 units away */
    pb_scene *scene = pt_read_scene(
        dir, "{\"paintbake\": 2, \"variables\": [{\"name\": \"m\", \"channels\": 1}],\n"
             " \"subdivs\": [{\"name\": \"grid\", \"mesh\": \"grid.obj\"}],\n"
             " \"poses\": [{\"name\": \"ref\", \"views\": [\n"
             "  " VIEW("grazing", "[19.98782, 0, 0.69799]",
                       "[0,0,0]") ",\n"
                                  "  " VIEW("steep", "[19.69616, 0, 3.47296]", "[0,0,0]") "]}]}\n");
    PB_CHECK(scene != NULL);
    if (!scene)
        return;
    uint8_t seen[2] = {9, 9};
    PB_CHECK(pb_live_views_seen(scene, seen, NULL) == PB_OK);
    PB_CHECK(seen[0] == 0);
    PB_CHECK(seen[1] == 1);
    pb_scene_destroy(scene);
}

/* Runs `paintbake ARGS` in `dir`; returns stdout + stderr and the status. */
static char *run_cli(const char *dir, const char *args, int *status)
{
    char out[512], cmd[2048];
    pt_path(out, sizeof out, dir, "cli.txt");
    snprintf(cmd, sizeof cmd, "cd '%s' && '%s' %s > '%s' 2>&1", dir, PB_CLI_PATH, args, out);
    int rc = system(cmd);
    *status = WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
    return pt_read_file(out, NULL);
}

static int exists(const char *dir, const char *name)
{
    char path[512];
    struct stat st;
    pt_path(path, sizeof path, dir, name);
    return stat(path, &st) == 0;
}

/* Each blind view is named with its pose, once; `front` is not. */
static void check_warnings(const char *text, const char *prefix)
{
    char line[256];
    const char *blind[] = {"away", "aside", "back", "hand_only"};
    for (size_t i = 0; i < 4; i++) {
        snprintf(line, sizeof line,
                 "paintbake: %sscene.json: view '%s' of pose 'ref' sees no quad of any subdiv",
                 prefix, blind[i]);
        PB_CHECK_STR_CONTAINS(text, line);
    }
    PB_CHECK(strstr(text, "'front'") == NULL);
}

static void check_command(const char *args, const char *strict_args, const char *output)
{
    const char *dir = pt_temp_dir();
    write_scene(dir);
    int status = -1;
    char *text = run_cli(dir, args, &status);
    PB_CHECK(status == 0 && text != NULL);
    if (text)
        check_warnings(text, "warning: ");
    free(text);
    text = run_cli(dir, strict_args, &status);
    PB_CHECK(status == 1 && text != NULL);
    if (text)
        check_warnings(text, "");
    free(text);
    PB_CHECK(!exists(dir, output)); /* nothing written */
}

PB_TEST(views_warns_and_strict_fails)
{
    check_command("views scene.json -o out", "views scene.json -o strict_out --strict",
                  "strict_out");
}

PB_TEST(eval_warns_and_strict_fails)
{
    check_command("eval scene.json --subdiv grid --var m --rate 1 -o out.txt",
                  "eval scene.json --subdiv grid --var m --rate 1 -o strict.txt --strict",
                  "strict.txt");
}

PB_TEST(bake_warns_and_strict_fails)
{
    check_command("bake -q scene.json -o out --max-res 1",
                  "bake -q scene.json -o strict_out "
                  "--max-res 1 --strict",
                  "strict_out");
}

/* eval on an occluder: it receives no paint, and says so. */
PB_TEST(eval_on_an_occluder_is_refused)
{
    const char *dir = pt_temp_dir();
    write_scene(dir);
    int status = -1;
    char *text =
        run_cli(dir, "eval scene.json --subdiv hand --var m --rate 1 -o hand.txt", &status);
    PB_CHECK(status == 1 && text != NULL);
    if (text)
        PB_CHECK_STR_CONTAINS(text, "paintbake: scene.json: subdiv 'hand' is occluder_only: it "
                                    "hides the other subdivs but receives no paint");
    free(text);
    PB_CHECK(!exists(dir, "hand.txt"));
}

/* sample of an occluder through a bake, given the scene: the bake has no
 * such subdiv because the scene marks it occluder_only, and the message
 * says that rather than only that the name is missing. */
PB_TEST(sample_on_an_occluder_says_so)
{
    const char *dir = pt_temp_dir();
    write_scene(dir);
    int status = -1;
    free(run_cli(dir, "bake -q scene.json -o out --max-res 1", &status));
    PB_CHECK(status == 0);
    char *text = run_cli(dir,
                         "sample out --subdiv hand --var m --level 0 --scene scene.json "
                         "-o hand.txt",
                         &status);
    PB_CHECK(status == 1 && text != NULL);
    if (text)
        PB_CHECK_STR_CONTAINS(text, "paintbake: scene.json: subdiv 'hand' is occluder_only: it "
                                    "hides the other subdivs but receives no paint, so no bake "
                                    "has textures for it");
    free(text);
    PB_CHECK(!exists(dir, "hand.txt"));
    /* without the scene the bake's own message stands */
    text = run_cli(dir, "sample out --subdiv hand --var m --level 0 -o hand.txt", &status);
    PB_CHECK(status == 1 && text != NULL);
    if (text)
        PB_CHECK_STR_CONTAINS(text, "no subdiv named 'hand'");
    free(text);
}

int main(int argc, char **argv)
{
    return pb_test_main(argc, argv);
}
