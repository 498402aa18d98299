/* Private to src/bake: the tiles of an incremental bake's atlas files that
 * are copied from the old bake's files instead of encoded (copy.c). */
#ifndef PB_BAKE_COPY_H
#define PB_BAKE_COPY_H

#include "bake/run.h"

#include <stdint.h>

/* What a tile of a level of an old file gives the new file: its stored
 * bytes (BAKE_TILE_COPY: its texels are the new file's), its texels
 * decoded into its band when the band is first used (BAKE_TILE_DECODE:
 * a fresh slot shares the tile, or a quad's coverage is measured from its
 * old texels there), or nothing (the tile is neither copied nor read). */
enum { BAKE_TILE_COPY = 1u, BAKE_TILE_DECODE = 2u };

typedef struct bake_copy_file {
    pb_texture *old;              /* the old file, open until the new one is written */
    char *old_path;               /* its path, for a hard link when nothing changed */
    uint8_t *tiles[PB_MAX_K + 1]; /* per file level, row-major: BAKE_TILE_* bits; NULL:
                                     every tile decoded, none copied (other storage) */
    int unchanged;                /* every tile of every level is copied */
} bake_copy_file;

/* Per file of the plan; files[i].old is NULL for one without an old file. */
typedef struct bake_copies {
    size_t count;
    bake_copy_file *files;
} bake_copies;

pb_result pb_bake_copies_create(const bake_plan *plan, bake_copies **out, pb_error *err);
void pb_bake_copies_destroy(bake_copies *c);

/* What pb_bake_copy_prepare's slots[slot] says of a slot's quad in the
 * file's variable: bit j (j <= PB_MAX_K) when it is shaded anew at level j
 * (rate 2^j), BAKE_SLOT_READ when its finest level is read back from the
 * store (a quad shaded in part, whose coverage is measured there); 0 for a
 * quad the old bake gives whole. */
enum { BAKE_SLOT_READ = 1u << 15 };
_Static_assert(PB_MAX_K < 15, "a slot's level bits are below BAKE_SLOT_READ");

/* Atlas file `file` (of group `gr`) from the old bake's file at
 * `old_path`, whose slots hold the same quads: slots[slot] (cols * rows
 * entries, BAKE_SLOT_READ above) says which are shaded anew at which
 * levels of the file's variable.  Opens the old file and marks its tiles
 * (BAKE_TILE_*): copied, every tile that no slot shaded at its level
 * meets; decoded, those of level j that a slot shaded at j shares and
 * those of the finest level that a BAKE_SLOT_READ slot meets.  An old file
 * that does not store tiles as this bake would but has the same channels
 * and level sizes is decoded whole (tiles NULL).  Nothing is decoded here
 * (the bands decode a tile when its band is first used, bands.h).  1 when
 * done; 0 when the old file cannot be read or has other sizes, with
 * nothing kept. */
int pb_bake_copy_prepare(bake_copies *c, const bake_plan *plan, const pb_bake_file *file,
                         size_t file_index, const char *old_path, const bake_group *gr,
                         const uint16_t *slots);

/* Decodes into `rows` (`count` rows of level `level` of `old` from row
 * y0, the level's width each, in the file's channels) the old tiles that
 * meet them: those marked BAKE_TILE_DECODE in `tiles` (row-major), or
 * every one when `tiles` is NULL.  Errors name the old file and tile. */
pb_result pb_bake_copy_decode_rows(pb_texture *old, size_t level, const uint8_t *tiles, uint32_t y0,
                                   uint32_t count, float *rows, pb_error *err);

/* Whether the old file stores tiles as this bake writes file f (format,
 * data type, compression, zip level, channels and their names, tile and
 * level sizes, tile checksums). */
int pb_bake_copy_stored_alike(const bake_plan *plan, const pb_bake_file *f, const pb_texture *old);

/* Per-quad layout: quad (s, ptex), reused, has every variable's file
 * linked from the old bake in `out_dir` into `tmp_dir` (files.c), when
 * the old file is the one this bake would write (stored alike, the same
 * metadata: so the same K, slot and quad).  1 when every file is linked;
 * 0 leaves the quad to be read and written (a write replaces any link
 * made). */
int pb_bake_link_old_quad(const bake_plan *plan, const char *tmp_dir, const char *out_dir,
                          const pb_manifest *old, const pb_manifest_subdiv *os, size_t s,
                          uint32_t ptex);

/* Forgets file i's copies (its group is read another way after all). */
void pb_bake_copy_cancel(bake_copies *c, size_t i);

#endif
