/* `paintbake render --view NAME` without --pose: the view is looked up in
 * every pose of the subdiv.  A view only the second pose has draws that
 * pose (the image equals the one --pose names it for); a view two poses
 * have is an error naming both, with nothing written. */
#include "scene_fixture.h"
#include "test_util.h"

#include <sys/stat.h>
#include <sys/wait.h>

static int run_cli(const char *dir, const char *args)
{
    char cmd[4096];
    snprintf(cmd, sizeof cmd, "cd '%s' && '%s' %s >out.txt 2>err.txt", dir, PB_CLI_PATH, args);
    int st = system(cmd);
    return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

#define CAMERA "\"camera\": {\"eye\": [0,0,5], \"look_at\": [0,0,0], \"fov_y_deg\": 40}"

/* Poses `ref` (views front, top) and `bent` (views front, side; the grid
 * moved by 0.5 in x, so its image differs). */
static void write_scene(const char *dir)
{
    const double zero[3] = {0, 0, 0}, moved[3] = {0.5, 0, 0};
    pt_write_grid_obj(dir, "grid.obj", 4, 1.0, 0.0, zero);
    pt_write_grid_obj(dir, "moved.obj", 4, 1.0, 0.0, moved);
    pt_write_scene_json(
        dir, "{\"paintbake\": 2, \"variables\": [{\"name\": \"m\", \"channels\": 1}],\n"
             " \"subdivs\": [{\"name\": \"grid\", \"mesh\": \"grid.obj\"}],\n"
             " \"poses\": [{\"name\": \"ref\", \"views\": [\n"
             "  {\"name\": \"front\", \"width\": 32, \"height\": 32, " CAMERA "},\n"
             "  {\"name\": \"top\", \"width\": 32, \"height\": 32, " CAMERA "}]},\n"
             " {\"name\": \"bent\", \"meshes\": {\"grid\": \"moved.obj\"}, \"views\": [\n"
             "  {\"name\": \"front\", \"width\": 32, \"height\": 32, " CAMERA "},\n"
             "  {\"name\": \"side\", \"width\": 32, \"height\": 32, " CAMERA "}]}]}\n");
}

static char *read_named(const char *dir, const char *name, size_t *size)
{
    char path[512];
    pt_path(path, sizeof path, dir, name);
    return pt_read_file(path, size);
}

PB_TEST(view_of_one_pose_is_found_without_pose)
{
    const char *dir = pt_temp_dir();
    write_scene(dir);
    PB_CHECK(run_cli(dir, "render scene.json --subdiv grid --var m --live --view side -o a.png") ==
             0);
    PB_CHECK(run_cli(dir, "render scene.json --subdiv grid --var m --live --view side --pose bent "
                          "-o b.png") == 0);
    PB_CHECK(run_cli(dir, "render scene.json --subdiv grid --var m --live --view top --pose ref "
                          "-o c.png") == 0);
    size_t na = 0, nb = 0, nc = 0;
    char *a = read_named(dir, "a.png", &na), *b = read_named(dir, "b.png", &nb),
         *c = read_named(dir, "c.png", &nc);
    PB_CHECK(a && b && c);
    PB_CHECK(na == nb && a && b && memcmp(a, b, na) == 0);    /* the bent pose */
    PB_CHECK(!(na == nc && a && c && memcmp(a, c, na) == 0)); /* which is not ref's image */
    free(a);
    free(b);
    free(c);
}

PB_TEST(view_of_several_poses_lists_them)
{
    const char *dir = pt_temp_dir();
    write_scene(dir);
    PB_CHECK(run_cli(dir, "render scene.json --subdiv grid --var m --live --view front -o a.png") ==
             1);
    char *err = read_named(dir, "err.txt", NULL);
    PB_CHECK(err != NULL);
    if (err)
        PB_CHECK_STR_CONTAINS(err, "view 'front' is in several poses of subdiv 'grid' ('ref', "
                                   "'bent'): give --pose NAME");
    free(err);
    char path[512];
    struct stat st;
    pt_path(path, sizeof path, dir, "a.png");
    PB_CHECK(stat(path, &st) != 0);
}

int main(int argc, char **argv)
{
    return pb_test_main(argc, argv);
}
