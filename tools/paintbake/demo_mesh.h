/* The demo's character: a control mesh built in code by box modelling, and
 * its poses (the same vertices moved by a tiny skinning rig).
 *
 * The mesh is what a modeller would hand over: a torso box with a head, two
 * arms and two legs extruded from its faces, so it has valence-3 and
 * valence-5 extraordinary vertices where the extrusions start and end; a
 * poked nose (triangles) one of whose triangles is merged with the quad
 * above it into a pentagon; a semi-sharp crease around the waist and
 * infinitely sharp creases around the soles.  It is closed (no boundary).
 * Facing +Z, Y up, feet on y = 0, about 2 units tall, arms out along X. */
#ifndef CLI_DEMO_MESH_H
#define CLI_DEMO_MESH_H

#include <paintbake/mesh.h>
#include <stddef.h>

/* Joint angles in degrees; all zero is the rest pose (arms out, a T). */
typedef struct demo_pose {
    double shoulder_deg[2]; /* [0] the character's right arm (-X), [1] its left (+X): raises */
    double elbow_deg[2];    /* bends the forearm forward */
    double hip_deg[2];      /* swings the leg forward */
    double knee_deg[2];     /* bends the shin backward */
    double spread_deg[2];   /* swings the leg outward */
    double head_turn_deg;   /* turns the head toward +X */
    double twist_deg;       /* turns the upper body toward +X */
} demo_pose;

typedef struct demo_character {
    pb_mesh *mesh; /* rest pose, with the crease tags */
    size_t triangles, quads, pentagons;
    size_t valence3, valence5, valence_other; /* vertices by valence (4 is regular) */
} demo_character;

/* Builds the character.  Fails only on memory (or a bug the mesh validation
 * catches: PB_ERR_INVALID_INPUT). */
pb_result demo_character_create(demo_character *out, pb_error *err);
void demo_character_free(demo_character *character);

/* Writes mesh->vertex_count * 3 doubles: the rest positions moved by `pose`. */
void demo_character_pose(const pb_mesh *mesh, const demo_pose *pose, double *out_positions);

/* Writes an OBJ of `mesh`'s faces at `positions` (NULL: the mesh's own),
 * with its crease tags when `with_tags`; `comment` goes on the first line. */
pb_result demo_write_obj(const char *path, const pb_mesh *mesh, const double *positions,
                         int with_tags, const char *comment, pb_error *err);

#endif
