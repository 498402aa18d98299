/* Instrumentation of the live shader, private to libpaintbake's own tools:
 * exported (PB_API) for `paintbake bench bake` (the floor of a bake: the
 * paint lookups alone) and the tests, not installed.  Self-contained, so a
 * tool can include it without the library's private include path.
 */
#ifndef PB_PAINT_LIVE_HOOKS_H
#define PB_PAINT_LIVE_HOOKS_H

#include "paintbake/image.h"
#include "paintbake/shader.h"

/* Called once per filtered paint lookup the live shader makes (a grid
 * point's lookup in one pose-view pair that paints it: geometric weight
 * above 0), with exactly the arguments it passes pb_mip_sample, on the
 * shading thread, before the lookup (the lookups of a pose-view pair in a
 * grid are reported together, in order, before they are made). */
typedef void (*pb_live_lookup_fn)(void *user, const pb_mip_pyramid *mip, double x, double y,
                                  const double axis_u[2], const double axis_v[2]);

/* Sets (fn NULL: clears) the lookup hook of a live shader; other shaders
 * are left alone.  Not while the shader is shading. */
PB_API void pb_shader_live_set_lookup_hook(const pb_shader *shader, pb_live_lookup_fn fn,
                                           void *user);

#endif
