/* paintbake: projection paint on Catmull-Clark surfaces, baked into per-quad
 * mipmapped texture files.  The umbrella header: one header per pipeline stage. */
#ifndef PAINTBAKE_H
#define PAINTBAKE_H

#include "paintbake/core.h"
#include "paintbake/mesh.h"
#include "paintbake/subdiv.h"
#include "paintbake/image.h"
#include "paintbake/camera.h"
#include "paintbake/scene.h"
#include "paintbake/paint.h"
#include "paintbake/shader.h"
#include "paintbake/texture.h"
#include "paintbake/bake.h"
#include "paintbake/sampler.h"
#include "paintbake/raster.h"
#include "paintbake/render.h"
#include "paintbake/export.h"

#endif
