/* A view that sees no quad of any subdiv is almost always a camera aimed
 * at nothing (a wrong up axis, a scene in other units): its paint is lost
 * without a word.  `paintbake views`, `eval` and `bake` run this check
 * (the library's pb_live_views_seen) before they write anything, so the
 * painter or TD hears of it at the first command, and --strict makes it an
 * error for a pipeline. */
#define _POSIX_C_SOURCE 200809L
#include "view_check.h"

#include "cli_util.h"

#include <paintbake/paint.h>
#include <paintbake/scene.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>

int cli_warn_blind_views(const char *scene_path, const pb_scene *scene, int strict)
{
    pb_error err;
    pb_error_clear(&err);
    uint8_t *seen = malloc(scene->asset_view_count ? scene->asset_view_count : 1);
    if (!seen || pb_live_views_seen(scene, seen, &err) != PB_OK) {
        fprintf(stderr, "paintbake: warning: %s: cannot check which views see the asset: %s\n",
                scene_path, seen ? err.message : "out of memory");
        free(seen);
        return 0;
    }
    int blind = 0;
    for (size_t a = 0; a < scene->asset_view_count; a++) {
        const pb_scene_asset_view *av = &scene->asset_views[a];
        if (seen[a])
            continue;
        blind++;
        fprintf(stderr,
                "paintbake: %s%s: view '%s' of pose '%s' sees no quad of any subdiv "
                "(check its camera: `paintbake info` prints the asset's bounds)\n",
                strict ? "" : "warning: ", scene_path, av->view_name, av->pose_name);
    }
    free(seen);
    return blind;
}
