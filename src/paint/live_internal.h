/* The live projection-paint backend's private state (live.c, live_depth.c).
 *
 * A pb_live is built once from a scene: for each subdiv, the list of its
 * pose-view pairs in file order (poses in order, views in order), the depth
 * map of each pair that paints anything, and per variable the pairs that
 * paint it.  Immutable after pb_shader_create_live returns, but for the
 * vertices-mode corners, built on first use (pb_live_corners_slot).
 */
#ifndef PB_PAINT_LIVE_INTERNAL_H
#define PB_PAINT_LIVE_INTERNAL_H

#include "paintbake/paint.h"
#include "paint/live_hooks.h"

#include <pthread.h>
#include <stdatomic.h>
#include <stddef.h>
#include <stdint.h>

typedef struct pb_live_pair {
    size_t pose;               /* index in the subdiv's poses */
    size_t view_index;         /* index in the pose's views */
    const pb_scene_view *view; /* borrowed from the scene */
    const pb_subdiv *surface;  /* the pose's surface, borrowed */
    int paints;                /* paints at least one variable: has a depth map */
    /* The world planes through the image's four edges (unit normal, offset;
     * positive inside): a point in front of the camera on the negative side
     * of one projects outside the image.  For culling (live_cull.c). */
    double edge_planes[4][4];
    size_t asset;       /* index of its asset view (pb_live.depth_maps) */
    const float *depth; /* borrowed from its asset view's map: depth_width * depth_height, row 0
                         * at the top */
    uint32_t depth_width, depth_height;
} pb_live_pair;

/* Vertices mode: the grid vertices at ptex corners.  Each corner is a
 * point of the subdivided mesh ("key": a control vertex, the middle of an
 * n-gon edge, or an n-gon's centre) that all quads around it dice; so that
 * they shade it identically, it is shaded from data of the key alone
 * (docs/live-paint.md, "Shared grid vertices"): per pose the position and
 * normal evaluated by the key's first quad, and the limit tangents of every
 * edge of the ring (dP/du and dP/dv at each quad's corner there). */
typedef struct pb_live_corners {
    uint32_t *corner_key; /* [ptex * 4 + corner] (corners (0,0) (1,0) (1,1) (0,1)); UINT32_MAX:
                           * none (a hole, or a key whose quads disagree on the position) */
    size_t key_count;
    size_t pose_count;
    double *key_geom;    /* [(pose * key_count + key) * 12]: P, N, dP/du, dP/dv, as evaluated by
                          * the key's first quad (ptex order) */
    size_t *tan_offsets; /* key_count + 1: tangents of key k are [tan_offsets[k], ..[k+1]) */
    size_t tan_total;
    double *tangents; /* [(pose * tan_total + i) * 3] */
} pb_live_corners;

/* A subdiv's corners, built by the first vertices-mode grid that needs
 * them (pb_live_corners_get): per quad they are 16 bytes of keys and, per
 * pose, about 290 bytes of tangents and key data, which a shader asked
 * only for grid centres (the bake's default) never holds. */
typedef struct pb_live_corners_slot {
    pthread_mutex_t lock; /* held while building */
    atomic_int built;     /* c is complete: read without the lock */
    pb_live_corners c;
} pb_live_corners_slot;

typedef struct pb_live_subdiv {
    const pb_scene_subdiv *scene;
    pb_live_corners_slot *corners; /* mutable behind the immutable pb_live */
    size_t pair_count;
    pb_live_pair *pairs;
    /* pairs painting variable v: var_pairs[var_pair_offsets[v] .. var_pair_offsets[v+1]) */
    size_t *var_pair_offsets;
    size_t *var_pairs;
} pb_live_subdiv;

/* The depth map of one view of the asset: every subdiv that has the pose is
 * rasterised into it, so any subdiv hides any other (scene.h,
 * pb_scene_asset_view).  Pairs of every subdiv in that view share it. */
typedef struct pb_live_depth_map {
    const pb_scene_asset_view *asset; /* borrowed from the scene */
    int paints;                       /* some member pair paints: the map is rendered */
    float *depth;
    uint32_t depth_width, depth_height;
} pb_live_depth_map;

typedef struct pb_live {
    const pb_scene *scene;
    uint32_t supersample;
    double feather_start_deg, feather_end_deg;
    double cos_start, cos_end;
    double bias;
    uint32_t filter;
    pb_composite composite;
    size_t subdiv_count;
    pb_live_subdiv *subdivs;
    const pb_live_depth_store *depth_store; /* the caller's, or NULL */
    size_t depth_map_count;                 /* scene->asset_view_count */
    pb_live_depth_map *depth_maps;
    size_t max_poses; /* over subdivs */
    size_t max_pairs;
    /* For the tests (pb_shader_live_set_culling): culling off, and a count
     * of the pairs culled while counting is on. */
    int no_cull, count_culls;
    _Atomic size_t culled;
    pb_live_lookup_fn lookup_hook; /* live_hooks.h; NULL = none */
    void *lookup_user;
} pb_live;

/* Test hooks (exported for tests/paint, not public API): turn per-quad
 * culling on or off (on by default; results must not change), and count
 * the pairs culled from now on (returns the count so far). */
PB_API void pb_shader_live_set_culling(const pb_shader *shader, int enabled);
PB_API size_t pb_shader_live_culled_count(const pb_shader *shader);

/* ls->corners (unbuilt), and its release with whatever was built. */
pb_result pb_live_corners_init(pb_live_subdiv *ls, pb_error *err);
void pb_live_corners_destroy(pb_live_subdiv *ls);
/* The corners of ls, built from the subdiv's topology and every pose's
 * limit surface on the first call (any thread; the others wait); a
 * failure leaves them unbuilt, for the next call to try again. */
pb_result pb_live_corners_get(const pb_live_subdiv *ls, const pb_live_corners **out, pb_error *err);

/* Per-quad culling (live_cull.c).  A grid's bound: a sphere holding every
 * point shaded and a cone holding every normal. */
typedef struct pb_live_bound {
    double centre[3], radius;
    double axis[3], half_angle; /* radians; >= PI: no bound on the normals */
} pb_live_bound;

/* Fills pair->edge_planes from its view's camera and image size
 * (pb_live_view_edge_planes of its view). */
void pb_live_pair_edge_planes(pb_live_pair *pair);
void pb_live_view_edge_planes(const pb_scene_view *view, double planes[4][4]);

/* The bound of `count` points (P and N blocks of `stride` * 3 doubles) and
 * of `extra` more (P, N, 12-double records as pb_live_corners keeps them). */
void pb_live_bound_points(const double *P, const double *N, size_t count,
                          const double *const *extra, size_t extra_count, pb_live_bound *out);

/* 1 when the pair provably gives weight 0 to every point inside `bound`:
 * the sphere is wholly behind the camera (or outside its clipping range),
 * wholly outside one edge of the image, or every normal of the cone turns
 * away from the camera beyond the feather's end angle at every point of the
 * sphere.  Margins cover rounding, so a culled pair is one whose weight
 * compute_point would make exactly 0 at each point. */
int pb_live_pair_culled(const pb_live *live, const pb_live_pair *pair, const pb_live_bound *bound);
/* The same probe for any view: its edge planes (pb_live_view_edge_planes)
 * and the cosine of the feather's end angle.  pb_live_views_seen (view_reach.c)
 * asks it of whole quads. */
int pb_live_view_culled(const pb_scene_view *view, const double (*edge_planes)[4], double cos_end,
                        const pb_live_bound *bound);

/* Bump when a change of the depth-map rasterisation changes the maps it
 * renders: stores of finished maps (pb_live_depth_store) key their maps by
 * it, so a map rendered by an earlier build is never taken. */
#define PB_LIVE_DEPTH_VERSION 1u

/* Renders map->depth (allocating it) from the pose's surface of every
 * subdiv of the scene that has the pose, through the view's camera at
 * (width*s) x (height*s). */
pb_result pb_live_render_depth(const pb_scene *scene, pb_live_depth_map *map, uint32_t supersample,
                               pb_error *err);

/* Renders the depth maps of every asset view some pair paints in, on
 * options->thread_count threads (the maps do not depend on the count),
 * reporting to options->progress, and points each pair at its map. */
pb_result pb_live_render_depth_maps(pb_live *live, const pb_live_options *options, pb_error *err);

/* Percentage-closer visibility (0..1) of a point projecting to view pixel
 * position (x, y) at view depth `depth`, whose tangent plane's depth changes
 * by (gx, gy) per view pixel: the box of filter x filter depth-map pixels
 * centred on the point, each depth-map texel weighted by its overlap with
 * the box, counting as visible where the tangent plane's depth at the
 * texel centre is <= the texel's depth + bias. */
double pb_live_visibility(const pb_live_pair *pair, uint32_t supersample, double x, double y,
                          double depth, double gx, double gy, double bias, uint32_t filter);

/* Feather weight for cos(angle between the normal and the direction to the
 * camera): 1 at angle <= start, 0 at angle >= end (and for back-facing
 * points, cos <= 0), 1 - smoothstep in between (see docs/live-paint.md). */
double pb_live_feather(const pb_live *live, double cos_angle);

#endif
