/* An occluder_only subdiv in a bake: it hides what is behind it but is not
 * baked.  Three bakes of one orthographic view looking down -Z at a plane
 * `grid` (z = 0, 4 x 4 quads over [-1,1]^2) and a smaller plane `hand` at
 * z = 1 over the grid's first quad: with the hand an occluder, with the
 * hand a painted subdiv, and without it.  The occluder bake writes exactly
 * the grid's files of the painted-hand bake, byte for byte (the depth map
 * holds every subdiv either way), none for the hand, and no manifest entry
 * for it; behind it the grid's coverage is 0, and elsewhere 1, as the live
 * shader gives.  Asked for the hand, the sampler and its shader say the
 * bake has only the grid. */
#include "bake_fixture.h"

#include <paintbake/sampler.h>

#define VIEW_JSON                                                                                  \
    "{\"name\": \"top\", \"camera\": {\"projection\": \"orthographic\", \"eye\": [0,0,5], "        \
    "\"look_at\": [0,0,0], \"ortho_height\": 4}, \"paint\": {\"m\": \"one.exr\"}}"

/* hand: "" (none), "occluder" or "painted" */
static pb_scene *write_scene(const char *dir, const char *hand)
{
    const double zero[3] = {0, 0, 0}, over_first[3] = {-0.75, -0.75, 1.0};
    pt_write_grid_obj(dir, "grid.obj", 4, 1.0, 0.0, zero);
    /* [-1.05, -0.45]^2: the first quad ([-1, -0.5]^2) and a margin */
    pt_write_grid_obj(dir, "hand.obj", 1, 0.3, 0.0, over_first);
    float one = 1.0f;
    pt_write_image(dir, "one.exr", 128, 128, 1, pt_const_fn, &one, 0);
    char json[4096];
    snprintf(json, sizeof json,
             "{\"paintbake\": 2, \"variables\": [{\"name\": \"m\", \"channels\": 1}],\n"
             " \"subdivs\": [{\"name\": \"grid\", \"mesh\": \"grid.obj\"}%s%s%s],\n"
             " \"poses\": [{\"name\": \"ref\", \"views\": [" VIEW_JSON "]}]}\n",
             hand[0] ? ", {\"name\": \"hand\", \"mesh\": \"hand.obj\"" : "",
             strcmp(hand, "occluder") == 0 ? ", \"occluder_only\": true" : "", hand[0] ? "}" : "");
    return pt_read_scene(dir, json);
}

static int bake(const char *dir, const char *hand, const char *out, pb_bake_stats *stats)
{
    pb_scene *scene = write_scene(dir, hand);
    pb_bake_options o;
    memset(&o, 0, sizeof o);
    o.max_resolution = 4;
    int ok = scene && bf_bake(scene, &o, out, stats);
    pb_scene_destroy(scene);
    return ok;
}

/* The manifest's file paths and subdiv names, each joined by spaces. */
static void manifest_names(const char *out, char *files, char *subdivs, size_t size)
{
    files[0] = subdivs[0] = '\0';
    cJSON *root = bf_manifest(out);
    const cJSON *it;
    cJSON_ArrayForEach(it, cJSON_GetObjectItem(root, "files"))
    {
        const cJSON *sd = cJSON_GetObjectItem(it, "subdiv");
        snprintf(files + strlen(files), size - strlen(files), "%s:%d ",
                 cJSON_GetStringValue(cJSON_GetObjectItem(it, "path")), sd ? sd->valueint : -1);
    }
    cJSON_ArrayForEach(it, cJSON_GetObjectItem(root, "subdivs"))
        snprintf(subdivs + strlen(subdivs), size - strlen(subdivs), "%s ",
                 cJSON_GetStringValue(cJSON_GetObjectItem(it, "name")));
    cJSON_Delete(root);
}

PB_TEST(occluder_is_not_baked_and_still_hides)
{
    const char *dir = pt_temp_dir();
    char occ[512], painted[512], none[512];
    pt_path(occ, sizeof occ, dir, "occ");
    pt_path(painted, sizeof painted, dir, "painted");
    pt_path(none, sizeof none, dir, "none");
    pb_bake_stats s_occ, s_painted, s_none;
    PB_CHECK(bake(dir, "occluder", occ, &s_occ));
    PB_CHECK(bake(dir, "painted", painted, &s_painted));
    PB_CHECK(bake(dir, "", none, &s_none));

    /* the grid's 16 quads only; the files of a bake without the hand */
    PB_CHECK(s_occ.quad_count == 16 && s_painted.quad_count == 17);
    PB_CHECK(s_occ.file_count == s_none.file_count);
    char files[4096], subdivs[256], files_none[4096], subdivs_none[256];
    manifest_names(occ, files, subdivs, sizeof files);
    manifest_names(none, files_none, subdivs_none, sizeof files_none);
    PB_CHECK(strcmp(subdivs, "grid ") == 0);
    PB_CHECK(strcmp(files, files_none) == 0);
    PB_CHECK(strstr(files, "hand") == NULL);
    char hand_dir[600];
    struct stat st;
    snprintf(hand_dir, sizeof hand_dir, "%s/hand", occ);
    PB_CHECK(stat(hand_dir, &st) != 0);

    /* the grid's files equal those of the bake where the hand is painted:
     * it hides the grid the same either way */
    const char *p = files;
    size_t compared = 0;
    while (*p) {
        char name[256], a[800], b[800];
        size_t n = strcspn(p, ":");
        snprintf(name, sizeof name, "%.*s", (int)n, p);
        snprintf(a, sizeof a, "%s/%s", occ, name);
        snprintf(b, sizeof b, "%s/%s", painted, name);
        PB_CHECK(files_equal(a, b));
        compared++;
        p = strchr(p, ' ') + 1;
    }
    PB_CHECK(compared == s_occ.file_count && compared > 0);

    /* coverage 0 behind the hand (the first quad), 1 on the others */
    pb_sampler *sampler = NULL;
    PB_CHECK(pb_sampler_open(occ, NULL, &sampler, NULL) == PB_OK);
    if (!sampler)
        return;
    PB_CHECK(pb_sampler_subdiv_count(sampler) == 1);
    size_t index = 9;
    pb_error err;
    PB_CHECK(pb_sampler_find_subdiv(sampler, "hand", &index, &err) == PB_ERR_NOT_FOUND);
    PB_CHECK_STR_CONTAINS(err.message, "no subdiv named 'hand' (the bake has: grid)");
    /* the baked shader (`paintbake render --baked`) says the same */
    pb_shader *shader = NULL;
    PB_CHECK(pb_sampler_create_shader(sampler, &shader, NULL) == PB_OK);
    PB_CHECK(pb_shader_find_subdiv(shader, "hand", &index, &err) == PB_ERR_NOT_FOUND);
    PB_CHECK_STR_CONTAINS(err.message, "no subdiv named 'hand' (the bake has: grid)");
    pb_shader_destroy(shader);
    for (uint32_t ptex = 0; ptex < 16; ptex++) {
        float out[2] = {-1, -1};
        PB_CHECK(pb_sampler_grid(sampler, 0, ptex, 1, pb_sampler_sample_mode(sampler), 0, out,
                                 NULL) == PB_OK);
        PB_CHECK_NEAR(out[1], ptex == 0 ? 0.0 : 1.0, 1e-6);
        PB_CHECK_NEAR(out[0], ptex == 0 ? 0.0 : 1.0, 1e-6);
    }
    pb_sampler_close(sampler);
}

int main(int argc, char **argv)
{
    return pb_test_main(argc, argv);
}
