/* A streaming writer of Ptex files (quad meshes), from the published file
 * format (Ptex 2.4: header, extended header, zipped face info and constant
 * data, level info, per-level face data, metadata), without libPtex.
 *
 * Faces arrive one at a time with every level of their mipmap, finest
 * first, down to 1x1, in the file's data type and not premultiplied; the
 * writer compresses them into a spill file at once, so memory holds one
 * face's levels plus a few bytes per face and level (their block offsets
 * and headers), whatever the face count.  pb_ptex_writer_finish assembles
 * the file: level 0 in face order, then the reduction levels in Ptex's
 * reduction order (faces sorted by resolution, largest first, stably).
 *
 * Format conventions the writer applies so that callers need not know them:
 *  - with an alpha channel, reduction levels (level 1 and coarser) are
 *    stored premultiplied by alpha, level 0 and the constant data are not
 *    (what libPtex's own writer stores and its reader expects);
 *  - a face whose levels all hold one value is stored as a constant face;
 *    1x1 faces always are; a face's 1x1 level is its constant-data entry;
 *  - face levels of 128 KiB or more are split into tiles (libPtex's
 *    rule: about 64 KiB of texels per tile), constant tiles stored as one
 *    pixel; uint8 and uint16 blocks are delta-encoded before zlib.
 * Reduction levels go down to 2x2 (libPtex's writer stops at 4x4 and its
 * reader box-filters below; a stored level is read instead).
 */
#ifndef PB_EXPORT_PTEX_WRITER_H
#define PB_EXPORT_PTEX_WRITER_H

#include "paintbake/core.h"
#include "paintbake/texture.h"

#include <stddef.h>
#include <stdint.h>

typedef struct pb_ptex_writer pb_ptex_writer;

/* Ptex's data type numbers (Ptex::DataType). */
enum { PB_PTEX_DT_UINT8 = 0, PB_PTEX_DT_UINT16 = 1, PB_PTEX_DT_HALF = 2, PB_PTEX_DT_FLOAT = 3 };
/* Ptex::FaceInfo flags. */
enum { PB_PTEX_FLAG_CONSTANT = 1, PB_PTEX_FLAG_SUBFACE = 8 };
/* Ptex::MetaDataType. */
enum {
    PB_PTEX_META_STRING = 0,
    PB_PTEX_META_INT8 = 1,
    PB_PTEX_META_INT16 = 2,
    PB_PTEX_META_INT32 = 3,
    PB_PTEX_META_FLOAT = 4,
    PB_PTEX_META_DOUBLE = 5
};

/* A face's place in the mesh: Ptex::FaceInfo without the data flags. */
typedef struct pb_ptex_face_links {
    int32_t adjfaces[4]; /* edges bottom, right, top, left; -1: none */
    uint8_t adjedges[4]; /* the edge id (0..3) in that neighbour; 0 where none */
    int subface;         /* a sub-quad of an n-gon */
} pb_ptex_face_links;

/* The Ptex data type of a bake's data type. */
uint32_t pb_ptex_data_type(pb_texture_data data);
/* Bytes per value of a Ptex data type. */
size_t pb_ptex_value_bytes(uint32_t ptex_data_type);

/* Starts a file of `face_count` quad faces of `channels` channels
 * (1..255), `alpha_channel` (-1 none) the alpha.  `spill_dir` is where the
 * spill file goes (unlinked at once: nothing stays behind).  zip_level
 * 1..9.  Errors: PB_ERR_INVALID_ARGUMENT, PB_ERR_IO, PB_ERR_NO_MEMORY. */
pb_result pb_ptex_writer_open(const char *spill_dir, pb_texture_data data, uint32_t channels,
                              int32_t alpha_channel, uint32_t face_count, int zip_level,
                              pb_ptex_writer **out, pb_error *err);

/* Face `face` (each face exactly once, any order) of resolution 2^k x 2^k:
 * levels[j] holds level j (2^(k-j) square, pixels interleaved, rows of
 * increasing v), j = 0..k.  A face never given is constant zero. */
pb_result pb_ptex_writer_face(pb_ptex_writer *w, uint32_t face, uint32_t k,
                              const pb_ptex_face_links *links, const void *const *levels,
                              pb_error *err);

/* A constant face (one pixel), e.g. a hole; its resolution is 1x1. */
pb_result pb_ptex_writer_constant_face(pb_ptex_writer *w, uint32_t face,
                                       const pb_ptex_face_links *links, const void *pixel,
                                       pb_error *err);

/* Metadata entries: `count` values of the type (a string: its bytes with
 * the NUL).  Keys up to 255 bytes, each once. */
pb_result pb_ptex_writer_meta(pb_ptex_writer *w, const char *key, uint32_t meta_type,
                              const void *values, size_t count, pb_error *err);

/* Writes the whole file to `fd` (from its current position); `name` names
 * it in errors.  The writer can only be closed afterwards. */
pb_result pb_ptex_writer_finish(pb_ptex_writer *w, int fd, const char *name, uint64_t *out_bytes,
                                pb_error *err);

/* Faces stored as constant so far (holes, 1x1 faces, uniform faces). */
size_t pb_ptex_writer_constant_faces(const pb_ptex_writer *w);

/* Frees everything (and the spill file).  Accepts NULL. */
void pb_ptex_writer_close(pb_ptex_writer *w);

#endif
