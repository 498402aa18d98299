/* Private to src/scene: the figures of the paint memory budget
 * (scene_budget.c).  Every sum saturates at SIZE_MAX. */
#ifndef PB_SCENE_BUDGET_H
#define PB_SCENE_BUDGET_H

#include <stddef.h>
#include <stdint.h>

/* A paint image as loaded: its float pixels and its mip pyramid. */
size_t pb_scene_paint_image_bytes(uint32_t width, uint32_t height, uint32_t channels);

/* A view's depth map of float depths at `supersample` times its size. */
size_t pb_scene_depth_map_bytes(uint32_t width, uint32_t height, uint32_t supersample);

/* Half the physical memory (SIZE_MAX when the system does not say). */
size_t pb_scene_default_paint_memory(void);

/* "9.4 GB", "120.0 MB", "33.0 kB" (decimal units) into buf; returns buf. */
const char *pb_scene_format_bytes(size_t bytes, char *buf, size_t size);

#endif
