/* Reading a manifest's text into its tables (manifest.h): two readings of
 * one text, the first tried first.
 *
 * Row by row: the text is split (manifest_rows.c) into its skeleton, small
 * and parsed as one cJSON tree, and its quad rows, each parsed on its own
 * and its tree freed before the next; what the reader holds is the text and
 * the tables, never a tree of every row (~1.2 KB a quad, where the text is
 * ~160 B).  The whole tree: today's cJSON parse of the document.  Any
 * failure of the first reading, out of memory included, is set aside and
 * the text read the second way, so that a damaged manifest's message (the
 * file, the line of a syntax error, the JSON path) is always the whole
 * tree's and the same whichever layout the text has: a manifest edited by
 * hand or re-serialised by a tool is read the same, only with more memory
 * when its rows cannot be taken apart. */
#include "manifest/manifest.h"

#include "core/json.h"
#include "manifest/manifest_rows.h"

#include <stdlib.h>
#include <string.h>

enum { MAX_MANIFEST_BYTES = 1 << 30 };

/* The document's tree, parsed from `text` (which the tree does not point
 * into: cJSON copies every string). */
static pb_result parse_text(const char *file, const char *text, size_t text_size, unsigned flags,
                            cJSON **root, pb_error *err)
{
    pb_json j;
    pb_json_init(&j, file, PB_JSON_EXPECTED, err);
    if (memchr(text, '\0', text_size))
        return pb_error_set(err, PB_ERR_PARSE, file, 0, "the manifest contains a NUL byte");
    /* strict: nothing may follow the document (the scene reader's rule) */
    pb_result r = pb_json_parse(&j, text, text_size, (flags & PB_MANIFEST_LENIENT) == 0, root);
    if (r == PB_ERR_NO_MEMORY) /* cJSON failed to allocate, the text may be fine */
        return pb_error_set(err, PB_ERR_NO_MEMORY, file, 0, "out of memory reading the manifest");
    return r;
}

/* The row-by-row reading; its failures carry no message worth showing. */
static pb_result parse_by_rows(const char *file, const char *text, size_t text_size, unsigned flags,
                               pb_manifest **out)
{
    pb_manifest_rows rows;
    if ((flags & PB_MANIFEST_WHOLE_TREE) || memchr(text, '\0', text_size) ||
        !pb_manifest_rows_split(text, text_size, &rows))
        return PB_ERR_PARSE;
    pb_error scratch;
    cJSON *root = NULL;
    pb_result r = parse_text(file, rows.skeleton, rows.skeleton_size, flags, &root, &scratch);
    free(rows.skeleton); /* the tree holds copies of its strings; the rows are in text */
    rows.skeleton = NULL;
    if (r == PB_OK)
        r = pb_manifest_tables(file, root, &rows, flags, out, &scratch);
    pb_manifest_rows_free(&rows);
    return r;
}

/* The row-by-row reading, else the whole tree.  `owned`, when not NULL, is
 * `text` and is the caller's to give up: it is freed as soon as the whole
 * tree is built, before the tables are filled from it. */
static pb_result parse_either(const char *file, char *owned, const char *text, size_t text_size,
                              unsigned flags, pb_manifest **out, pb_error *err)
{
    *out = NULL;
    pb_result r = parse_by_rows(file, text, text_size, flags, out);
    if (r != PB_OK) {
        cJSON *root = NULL;
        r = parse_text(file, text, text_size, flags, &root, err);
        free(owned);
        owned = NULL;
        if (r == PB_OK)
            r = pb_manifest_tables(file, root, NULL, flags, out, err);
    }
    free(owned);
    return r;
}

pb_result pb_manifest_parse(const char *file, const char *text, size_t text_size, unsigned flags,
                            pb_manifest **out, pb_error *err)
{
    return parse_either(file, NULL, text, text_size, flags, out, err);
}

pb_result pb_manifest_read(const char *path, unsigned flags, pb_manifest **out, pb_error *err)
{
    *out = NULL;
    char *text = NULL;
    size_t size = 0;
    pb_result r = pb_json_read_file(path, "the manifest", MAX_MANIFEST_BYTES, &text, &size, err);
    return r == PB_OK ? parse_either(path, text, text, size, flags, out, err) : r;
}

/* Every row of the split is one complete JSON value (the whole text's
 * lenient parse would fail otherwise). */
static int rows_parse(const pb_manifest_rows *rows)
{
    for (size_t b = 0; b < rows->block_count; b++) {
        size_t pos = rows->blocks[b].begin;
        for (size_t q = 0; q < rows->blocks[b].count; q++) {
            const char *row = NULL, *end = NULL;
            size_t size = 0;
            pb_manifest_rows_next(rows, &rows->blocks[b], &pos, &row, &size);
            cJSON *tree = cJSON_ParseWithLengthOpts(row, size, &end, 0);
            cJSON_Delete(tree);
            if (!tree || end != row + size)
                return 0;
        }
    }
    return 1;
}

int pb_manifest_is_bake(const char *path)
{
    char *text = NULL;
    size_t size = 0;
    if (pb_json_read_file(path, "the manifest", MAX_MANIFEST_BYTES, &text, &size, NULL) != PB_OK)
        return 0;
    pb_manifest_rows rows;
    int split = !memchr(text, '\0', size) && pb_manifest_rows_split(text, size, &rows);
    if (split && !rows_parse(&rows)) {
        pb_manifest_rows_free(&rows);
        free(text);
        return 0;
    }
    pb_json j;
    pb_json_init(&j, path, PB_JSON_EXPECTED, NULL);
    cJSON *root = NULL;
    if (split)
        (void)pb_json_parse(&j, rows.skeleton, rows.skeleton_size, 0, &root);
    else
        (void)pb_json_parse(&j, text, size, 0, &root);
    if (split)
        pb_manifest_rows_free(&rows);
    free(text);
    int ok = cJSON_IsObject(root) &&
             cJSON_IsNumber(cJSON_GetObjectItemCaseSensitive(root, "paintbake_bake"));
    cJSON_Delete(root);
    return ok;
}
