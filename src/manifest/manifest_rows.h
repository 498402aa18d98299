/* The manifest's quad rows apart from the rest of its text (private to
 * src/manifest): the rest, the skeleton, is small and parsed into a cJSON
 * tree as a whole; the rows, one per quad, are parsed one at a time from
 * the text, each small tree freed before the next is made. */
#ifndef PB_MANIFEST_MANIFEST_ROWS_H
#define PB_MANIFEST_MANIFEST_ROWS_H

#include "manifest/manifest.h"

#include <cjson/cJSON.h>
#include <stddef.h>

/* The rows of one `quads` array: subdivs[subdiv].quads, `count` rows in
 * text[begin, end) (the array's contents, without its brackets). */
typedef struct pb_manifest_row_block {
    size_t subdiv, begin, end, count;
} pb_manifest_row_block;

typedef struct pb_manifest_rows {
    const char *text; /* borrowed: the rows are read from it */
    char *skeleton; /* the text without the rows (their arrays left empty); may be freed once parsed
                     */
    size_t skeleton_size;
    pb_manifest_row_block *blocks; /* in document order, one subdiv each */
    size_t block_count;
} pb_manifest_rows;

/* Splits text (size bytes, NUL after them) into *out: 1 when it found the
 * rows of at least one subdivs[i].quads array whose elements are all
 * bracketed arrays, 0 when not (nothing to free) or out of memory.  The
 * split is by brackets, strings and commas, not lines, and checks no more
 * of the grammar than it needs: a text that is not valid JSON may split,
 * and then its skeleton or one of its rows fails to parse. */
int pb_manifest_rows_split(const char *text, size_t size, pb_manifest_rows *out);
void pb_manifest_rows_free(pb_manifest_rows *rows);

/* The block of subdivs[subdiv], or NULL. */
const pb_manifest_row_block *pb_manifest_rows_block(const pb_manifest_rows *rows, size_t subdiv);

/* The next row of block b from *pos (b->begin at the first call): its text
 * in *row, *row_size bytes, *pos moved past it and its comma. */
void pb_manifest_rows_next(const pb_manifest_rows *rows, const pb_manifest_row_block *b,
                           size_t *pos, const char **row, size_t *row_size);

/* The tables of the tree `root` (deleted here), validated (manifest.c):
 * rows NULL, the quad rows are in the tree; otherwise root is the
 * skeleton's and the rows of each of its blocks are read from the text.
 * With rows, a failure's message may be the splitter's own: the caller
 * reads the whole tree for the message (manifest_read.c). */
pb_result pb_manifest_tables(const char *file, cJSON *root, const pb_manifest_rows *rows,
                             unsigned flags, pb_manifest **out, pb_error *err);

#endif
