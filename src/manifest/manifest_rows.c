/* Finding a manifest's quad rows in its text (manifest_rows.h), so that the
 * reader never holds them all as one cJSON tree: at ~16 values a quad, that
 * tree is ~1.2 KB a quad, most of the memory an incremental bake or a
 * sampler needs to read a large bake's manifest.
 *
 * The scan knows only strings (with their escapes), brackets and the two
 * keys that place a row: the array of the root's key "subdivs" (at depth
 * 2) and, in its i-th element, the array of the key "quads" (at depth 4).
 * Each element of such an array must be a bracketed array for the rows to
 * be taken out; anything else leaves that array in the skeleton, where the
 * tree reading sees it as before.  The scan is not a validator: the
 * skeleton and each row are parsed by cJSON afterwards, and removing
 * comma-separated complete values from inside an array's brackets keeps a
 * valid document valid and an invalid one invalid. */
#include "manifest/manifest_rows.h"

#include <stdlib.h>
#include <string.h>

static int is_space(char c)
{
    return c == ' ' || c == '\t' || c == '\n' || c == '\r';
}

static size_t skip_space(const char *t, size_t size, size_t i)
{
    while (i < size && is_space(t[i]))
        i++;
    return i;
}

/* One past the quote closing the string that opens at t[i]; 0 if none. */
static size_t string_end(const char *t, size_t size, size_t i)
{
    for (i++; i < size; i++) {
        if (t[i] == '\\')
            i++;
        else if (t[i] == '"')
            return i + 1;
    }
    return 0;
}

/* One past the bracket closing the array or object that opens at t[i]; 0
 * if it does not close. */
static size_t value_end(const char *t, size_t size, size_t i)
{
    size_t depth = 0;
    while (i < size) {
        char c = t[i];
        if (c == '"') {
            if ((i = string_end(t, size, i)) == 0)
                return 0;
            continue;
        }
        if (c == '[' || c == '{')
            depth++;
        else if ((c == ']' || c == '}') && --depth == 0)
            return i + 1;
        i++;
    }
    return 0;
}

/* The elements of the array whose contents start at t[i]: their count
 * (the closing bracket at *close), or 0 when the array is empty, does not
 * close or has an element that is not a bracketed array. */
static size_t scan_rows(const char *t, size_t size, size_t i, size_t *close)
{
    size_t count = 0;
    for (i = skip_space(t, size, i); i < size && t[i] == '[';) {
        if ((i = value_end(t, size, i)) == 0)
            return 0;
        count++;
        i = skip_space(t, size, i);
        if (i < size && t[i] == ']') {
            *close = i;
            return count;
        }
        if (i >= size || t[i] != ',')
            return 0;
        i = skip_space(t, size, i + 1);
    }
    return 0;
}

static int push_block(pb_manifest_rows *out, size_t *cap, pb_manifest_row_block b)
{
    if (out->block_count == *cap) {
        size_t n = *cap ? *cap * 2 : 4;
        pb_manifest_row_block *grown = realloc(out->blocks, n * sizeof *grown);
        if (!grown)
            return 0;
        out->blocks = grown;
        *cap = n;
    }
    out->blocks[out->block_count++] = b;
    return 1;
}

typedef enum { KEY_OTHER, KEY_SUBDIVS, KEY_QUADS } row_key;

static row_key key_of(const char *t, size_t n)
{
    if (n == 9 && memcmp(t, "\"subdivs\"", 9) == 0)
        return KEY_SUBDIVS;
    if (n == 7 && memcmp(t, "\"quads\"", 7) == 0)
        return KEY_QUADS;
    return KEY_OTHER;
}

/* The blocks of the root value (what follows it is left to the parse). */
static int find_blocks(const char *t, size_t size, pb_manifest_rows *out)
{
    size_t depth = 0, subdiv = 0, cap = 0;
    int in_subdivs = 0, seen_subdivs = 0;
    row_key key = KEY_OTHER, keyed = KEY_OTHER; /* keyed: a key and its ':' just read */
    for (size_t i = 0; i < size;) {
        char c = t[i];
        if (is_space(c)) {
            i++;
            continue;
        }
        if (c == '"') {
            size_t e = string_end(t, size, i);
            if (e == 0)
                return 1;
            key = key_of(t + i, e - i);
            keyed = KEY_OTHER;
            i = e;
            continue;
        }
        row_key k = keyed;
        keyed = c == ':' ? key : KEY_OTHER;
        key = KEY_OTHER;
        if (c == '[' || c == '{') {
            depth++;
            if (c == '[' && k == KEY_SUBDIVS && depth == 2) {
                if (seen_subdivs) /* the tree reading takes the first */
                    return 0;
                seen_subdivs = in_subdivs = 1;
            } else if (c == '[' && k == KEY_QUADS && depth == 4 && in_subdivs) {
                size_t close = 0, n = scan_rows(t, size, i + 1, &close);
                if (n && out->block_count && out->blocks[out->block_count - 1].subdiv == subdiv)
                    return 0; /* a second "quads" of the subdiv */
                if (n) {
                    pb_manifest_row_block b = {subdiv, i + 1, close, n};
                    if (!push_block(out, &cap, b))
                        return 0;
                    i = close;
                    continue;
                }
            }
        } else if (c == ']' || c == '}') {
            if (depth == 0)
                return 1;
            if (depth == 2)
                in_subdivs = 0;
            if (--depth == 0)
                return 1;
        } else if (c == ',' && depth == 2 && in_subdivs) {
            subdiv++;
        }
        i++;
    }
    return 1;
}

int pb_manifest_rows_split(const char *text, size_t size, pb_manifest_rows *out)
{
    memset(out, 0, sizeof *out);
    out->text = text;
    size_t removed = 0;
    int ok = find_blocks(text, size, out) && out->block_count > 0;
    for (size_t b = 0; ok && b < out->block_count; b++)
        removed += out->blocks[b].end - out->blocks[b].begin;
    if (ok && (out->skeleton = malloc(size - removed + 1)) == NULL)
        ok = 0;
    if (!ok) {
        pb_manifest_rows_free(out);
        return 0;
    }
    size_t from = 0, to = 0;
    for (size_t b = 0; b < out->block_count; b++) {
        memcpy(out->skeleton + to, text + from, out->blocks[b].begin - from);
        to += out->blocks[b].begin - from;
        from = out->blocks[b].end;
    }
    memcpy(out->skeleton + to, text + from, size - from);
    to += size - from;
    out->skeleton[to] = '\0';
    out->skeleton_size = to;
    return 1;
}

void pb_manifest_rows_free(pb_manifest_rows *rows)
{
    free(rows->skeleton);
    free(rows->blocks);
    memset(rows, 0, sizeof *rows);
}

const pb_manifest_row_block *pb_manifest_rows_block(const pb_manifest_rows *rows, size_t subdiv)
{
    for (size_t b = 0; b < rows->block_count; b++)
        if (rows->blocks[b].subdiv == subdiv)
            return &rows->blocks[b];
    return NULL;
}

void pb_manifest_rows_next(const pb_manifest_rows *rows, const pb_manifest_row_block *b,
                           size_t *pos, const char **row, size_t *row_size)
{
    const char *t = rows->text;
    size_t i = skip_space(t, b->end, *pos);
    size_t e = value_end(t, b->end, i); /* the split found every row's end */
    *row = t + i;
    *row_size = e - i;
    i = skip_space(t, b->end, e);
    *pos = i < b->end && t[i] == ',' ? i + 1 : i;
}
