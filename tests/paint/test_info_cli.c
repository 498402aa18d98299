/* `paintbake info` on a mesh and on a scene: the counts, bounds, centre and
 * up-axis guess of a mesh whose numbers are known, and per view of the asset
 * the quads it sees, including a view aimed away from everything, which
 * `paintbake views` warns of (and refuses with --strict). */
#include "paint_fixture.h"
#include "test_util.h"

#include <sys/wait.h>

/* Runs `paintbake COMMAND DIR/FILE EXTRA`; returns its output (stdout and
 * stderr) and its exit status. */
static char *run_cli(const char *command, const char *dir, const char *file, const char *extra,
                     int *status)
{
    char out[512], cmd[2048];
    pt_path(out, sizeof out, dir, "cli.txt");
    snprintf(cmd, sizeof cmd, "cd '%s' && '%s' %s '%s' %s > '%s' 2>&1", dir, PB_CLI_PATH, command,
             file, extra, out);
    int rc = system(cmd);
    *status = WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
    size_t size = 0;
    return pt_read_file(out, &size);
}

PB_TEST(mesh_counts_bounds_and_up_axis)
{
    const char *dir = pt_temp_dir();
    const double offset[3] = {1, 2, 3};
    /* a 4x4 grid over x, y in [-1, 1] + offset, z = 3: taller in Y than Z */
    pt_write_grid_obj(dir, "grid.obj", 4, 1.0, 0.0, offset);
    int status = -1;
    char *text = run_cli("info", dir, "grid.obj", "", &status);
    PB_CHECK(status == 0 && text != NULL);
    if (!text)
        return;
    PB_CHECK_STR_CONTAINS(text, "vertices: 25  faces: 16  quads (ptex faces): 16");
    PB_CHECK_STR_CONTAINS(text, "bounds: [0, 1, 3] .. [2, 3, 3]");
    PB_CHECK_STR_CONTAINS(text, "centre: [1, 2, 3]");
    PB_CHECK_STR_CONTAINS(text, "+Y (as Maya, USD)");
    free(text);
}

PB_TEST(scene_views_see_quads)
{
    const char *dir = pt_temp_dir();
    const double zero[3] = {0, 0, 0};
    pt_write_grid_obj(dir, "grid.obj", 4, 1.0, 0.0, zero);
    char json[2048];
    snprintf(json, sizeof json,
             "{\"paintbake\": 2, \"variables\": [{\"name\": \"m\", \"channels\": 1}],\n"
             " \"subdivs\": [{\"name\": \"grid\", \"mesh\": \"grid.obj\"}],\n"
             " \"poses\": [{\"name\": \"ref\", \"views\": [\n"
             "  {\"name\": \"front\", \"width\": 64, \"height\": 64, \"camera\": {\"eye\": "
             "[0,0,5], \"look_at\": [0,0,0], \"fov_y_deg\": 40}},\n"
             "  {\"name\": \"away\", \"width\": 64, \"height\": 64, \"camera\": {\"eye\": "
             "[0,0,5], \"look_at\": [0,0,10], \"fov_y_deg\": 40}}]}]}\n");
    pt_write_scene_json(dir, json);
    int status = -1;
    char *text = run_cli("info", dir, "scene.json", "", &status);
    PB_CHECK(status == 0 && text != NULL);
    if (!text)
        return;
    PB_CHECK_STR_CONTAINS(text, "(version 2)");
    PB_CHECK_STR_CONTAINS(text, "view front of pose ref (64x64): grid 16/16 quads in the image\n");
    PB_CHECK_STR_CONTAINS(text, "view away of pose ref (64x64): grid 0/16 quads in the image (it "
                                "sees nothing: check its camera)");
    free(text);

    /* `views`: a warning naming the view and the pose; with --strict an
     * error, and nothing written */
    text = run_cli("views", dir, "scene.json", "-o out", &status);
    PB_CHECK(status == 0 && text != NULL);
    PB_CHECK_STR_CONTAINS(text, "paintbake: warning: scene.json: view 'away' of pose 'ref' sees "
                                "no quad of any subdiv");
    free(text);
    text = run_cli("views", dir, "scene.json", "-o strict_out --strict", &status);
    PB_CHECK(status == 1 && text != NULL);
    PB_CHECK_STR_CONTAINS(text, "paintbake: scene.json: view 'away' of pose 'ref' sees no quad");
    char out_dir[512];
    struct stat st;
    pt_path(out_dir, sizeof out_dir, dir, "strict_out");
    PB_CHECK(stat(out_dir, &st) != 0);
    free(text);
}

int main(int argc, char **argv)
{
    return pb_test_main(argc, argv);
}
