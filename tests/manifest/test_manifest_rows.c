/* The manifest reader reads the quad rows one at a time (manifest_rows.c,
 * manifest_read.c) and falls back on the whole cJSON tree, the reading it
 * had before, for any text it cannot take apart or that fails.  The whole
 * tree is the reference here: every text below is read both ways, strictly
 * and leniently, and the two must give the same tables (every field,
 * written out as text and compared) or the same error (code, file, line,
 * JSON path, message).  The texts are the fuzzer's seeds (manifests of real
 * bakes), a bake of two subdivs written in the bake writer's layout, the
 * same documents re-serialised by cJSON (one line; one value a line) and
 * every one-byte damage of the first two. */
#include "core/json.h"
#include "manifest/manifest.h"
#include "manifest/manifest_rows.h"
#include "test_util.h"

#include <cjson/cJSON.h>
#include <stdarg.h>

typedef struct text_buf {
    char *s;
    size_t len, cap;
} text_buf;

static void put(text_buf *b, const char *format, ...)
{
    va_list args;
    va_start(args, format);
    int n = vsnprintf(NULL, 0, format, args);
    va_end(args);
    if (n < 0)
        abort();
    size_t need = b->len + (size_t)n + 1;
    if (need > b->cap) {
        b->cap = need * 2;
        b->s = realloc(b->s, b->cap);
        if (!b->s)
            abort();
    }
    va_start(args, format);
    vsnprintf(b->s + b->len, (size_t)n + 1, format, args);
    va_end(args);
    b->len += (size_t)n;
}

static const char *str(const char *s)
{
    return s ? s : "(null)";
}

static void describe_subdiv(text_buf *b, const pb_manifest *m, const pb_manifest_subdiv *sd)
{
    put(b, "subdiv %s faces %zu quads %zu mesh %s pairs %zu\n", str(sd->name), sd->face_count,
        sd->quad_count, str(sd->mesh_hash), sd->pair_count);
    for (size_t q = 0; q < sd->quad_count; q++) {
        const pb_manifest_quad *r = &sd->quads[q];
        put(b, " q %u %u %d %u %u h %llx f", r->face, r->quad, r->k, r->col, r->row,
            sd->quad_hashes ? (unsigned long long)sd->quad_hashes[q] : 0ull);
        for (size_t v = 0; v < m->variable_count; v++)
            put(b, " %u", sd->quad_files[q * m->variable_count + v]);
        put(b, "\n");
    }
    for (size_t f = 0; sd->face_first && f < sd->face_count; f++)
        put(b, " face %u %u\n", sd->face_first[f], sd->face_quads[f]);
    for (size_t k = 0; k < sd->pair_count; k++) {
        const pb_manifest_pair *pr = &sd->pairs[k];
        put(b, " pair %s %s %llx %llx tiles %d %u %u %u\n", str(pr->pose), str(pr->view),
            (unsigned long long)pr->hash, (unsigned long long)pr->geometry_hash, pr->has_tiles,
            pr->tile_size, pr->tile_cols, pr->tile_rows);
        for (size_t v = 0; pr->image_hashes && v < m->variable_count; v++)
            put(b, "  image %llx\n", (unsigned long long)pr->image_hashes[v]);
        for (size_t v = 0; pr->tiles && v < m->variable_count; v++)
            for (size_t t = 0; pr->tiles[v] && t < (size_t)pr->tile_cols * pr->tile_rows; t++)
                put(b, "  tile %zu %llx\n", v, (unsigned long long)pr->tiles[v][t]);
    }
    for (size_t v = 0; sd->coverage && v < m->variable_count; v++) {
        const pb_manifest_coverage *c = &sd->coverage[v];
        put(b, " coverage %.17g %.17g unreached", c->area, c->painted_area);
        for (size_t i = 0; i < c->unreached_count; i++)
            put(b, " %u", c->unreached[i]);
        put(b, "\n");
        for (size_t q = 0; c->quad_area && q < sd->quad_count; q++)
            put(b, "  %.17g %.17g\n", c->quad_area[q], c->quad_painted[q]);
    }
}

/* Every field of the tables, one line a record. */
static char *describe(const pb_manifest *m)
{
    text_buf b = {0};
    put(&b, "vertices %d perquad %d scene %s generator %s settings %s data %d max %u probe %u\n",
        m->vertices, m->perquad, str(m->scene), str(m->generator), str(m->settings_hash),
        (int)m->data, m->max_resolution, m->probe_rate);
    for (size_t v = 0; v < m->variable_count; v++) {
        const pb_manifest_variable *var = &m->variables[v];
        put(&b, "variable %s %u %s", str(var->name), var->channels, str(var->colorspace));
        for (uint32_t c = 0; c < 4; c++)
            put(&b, " %.17g", var->default_value[c]);
        for (uint32_t c = 0; c < 5; c++)
            put(&b, " %s", str(var->channel_names[c]));
        put(&b, "\n");
    }
    for (size_t i = 0; i < m->file_count; i++) {
        const pb_manifest_file *f = &m->files[i];
        put(&b, "file %s %zu %zu %d %u %u %u %llu", str(f->path), f->subdiv, f->variable, f->k,
            f->quad_count, f->cols, f->rows, (unsigned long long)f->bytes);
        for (unsigned l = 0; l <= PB_MAX_K; l++)
            put(&b, " %ux%u", f->levels[l].width, f->levels[l].height);
        put(&b, "\n");
    }
    for (size_t s = 0; s < m->subdiv_count; s++)
        describe_subdiv(&b, m, &m->subdivs[s]);
    return b.s;
}

/* One reading: its result, and the tables or the error as text. */
static char *reading(const char *text, size_t size, unsigned flags, pb_result *code)
{
    pb_manifest *m = NULL;
    pb_error err;
    pb_error_clear(&err);
    *code = pb_manifest_parse("bake/manifest.json", text, size, flags, &m, &err);
    if (*code == PB_OK) {
        char *d = describe(m);
        pb_manifest_destroy(m);
        return d;
    }
    text_buf b = {0};
    put(&b, "error %d %s:%ld: %s: %s", (int)err.code, err.file, err.line, err.where, err.message);
    return b.s;
}

/* Both readings of `text` agree, strictly and leniently; returns how many
 * of the two readings (strict, lenient) succeeded. */
static int check_same(const char *text, size_t size, const char *what)
{
    int ok = 0;
    for (unsigned lenient = 0; lenient <= 1; lenient++) {
        pb_result by_rows = PB_OK, whole = PB_OK;
        char *a = reading(text, size, lenient, &by_rows);
        char *b = reading(text, size, lenient | PB_MANIFEST_WHOLE_TREE, &whole);
        if (by_rows != whole || strcmp(a, b) != 0) {
            fprintf(stderr, "%s (%s): row by row:\n%s\nwhole tree:\n%s\n", what,
                    lenient ? "lenient" : "strict", a, b);
            pb_test_failures++;
        }
        ok += whole == PB_OK;
        free(a);
        free(b);
    }
    return ok;
}

static char *read_corpus(const char *name, size_t *size)
{
    char path[1024];
    snprintf(path, sizeof path, "%s/%s", PB_MANIFEST_CORPUS, name);
    FILE *f = fopen(path, "rb");
    PB_CHECK(f != NULL);
    if (!f)
        return NULL;
    char *text = malloc(1 << 16);
    *size = fread(text, 1, (1 << 16) - 1, f);
    text[*size] = '\0';
    fclose(f);
    return text;
}

/* A bake of two subdivs, n quads each (one a face, the last a hole), two
 * variables with coverage and tile hashes, in the bake writer's layout. */
static char *two_subdivs(size_t n)
{
    text_buf b = {0};
    put(&b, "{\n\"paintbake_bake\": 1,\n\"generator\": \"paintbake 0.1.0\",\n\"scene\": "
            "\"s.json\",\n\"sample\": \"centers\",\n\"layout\": \"atlas\",\n\"format\": "
            "\"tiff\",\n\"data\": \"half\",\n\"max_resolution\": 4,\n\"probe_rate\": 8,\n"
            "\"hash_algorithm\": \"fnv1a64\",\n\"settings_hash\": \"323d319c69a7e6ae\",\n");
    put(&b, "\"variables\": [\n  {\"name\": \"Cs\", \"channels\": 3, \"channel_names\": "
            "[\"Cs.r\", \"Cs.g\", \"Cs.b\", \"Cs.cov\"], \"default\": [0.25, 0, 1], "
            "\"colorspace\": \"srgb\"},\n  {\"name\": \"Ks\", \"channels\": 1, "
            "\"channel_names\": [\"Ks\", \"Ks.cov\"], \"default\": [0.5], \"colorspace\": "
            "\"linear\"}\n],\n\"files\": [");
    for (size_t f = 0; f < 4; f++)
        put(&b,
            "%s\n  {\"path\": \"s%zu/%s.k2.tx\", \"subdiv\": %zu, \"variable\": %zu, \"K\": 2, "
            "\"quad_count\": %zu, \"cols\": %zu, \"rows\": 1, \"bytes\": 1588, \"levels\": "
            "[[%zu, 4], [%zu, 2], [%zu, 1]]}",
            f ? "," : "", f / 2, f % 2 ? "Ks" : "Cs", f / 2, f % 2, n - 1, n - 1, 4 * (n - 1),
            2 * (n - 1), n - 1);
    put(&b, "\n],\n\"subdivs\": [");
    for (size_t s = 0; s < 2; s++) {
        put(&b,
            "%s\n {\"name\": \"s%zu\", \"face_count\": %zu, \"quad_count\": %zu, \"mesh_hash\": "
            "\"d4820f2552c857bd\",\n  \"pairs\": [\n   {\"pose\": \"ref\", \"view\": \"front\", "
            "\"hash\": \"75830e58525cf411\", \"image_hashes\": [\"95b98326081c3968\", null], "
            "\"geometry_hash\": \"0123456789abcdef\", \"tiles\": {\"size\": 64, \"columns\": 2, "
            "\"rows\": 1, \"hashes\": [\"00000000000000010000000000000002\", null]}}],\n"
            "  \"quad_columns\": [\"ptex\", \"face\", \"quad\", \"K\", \"col\", \"row\", "
            "\"hash\", \"files\"],\n  \"quads\": [",
            s ? "," : "", s, n, n);
        for (size_t q = 0; q + 1 < n; q++)
            put(&b, "%s\n   [%zu, %zu, 0, 2, %zu, 0, \"%016llx\", [%zu, %zu]]", q ? "," : "", q, q,
                q, 0x1000ull * (q + 1) + s, 2 * s, 2 * s + 1);
        put(&b, ",\n   [%zu, %zu, 0, -1, -1, -1, null, []]\n  ],\n  \"coverage\": [", n - 1, n - 1);
        for (size_t v = 0; v < 2; v++) {
            put(&b,
                "%s\n   {\"variable\": \"%s\", \"area\": %zu, \"painted_area\": 1.5, "
                "\"unreached\": [%zu],\n    \"quad_area\": [",
                v ? "," : "", v ? "Ks" : "Cs", n, n - 1);
            for (size_t q = 0; q < n; q++)
                put(&b, "%s1", q ? ", " : "");
            put(&b, "],\n    \"quad_painted\": [");
            for (size_t q = 0; q < n; q++)
                put(&b, "%s%s", q ? ", " : "", q == 0 ? "1.5" : q + 1 < n ? "0" : "-1");
            put(&b, "]}");
        }
        put(&b, "]}");
    }
    put(&b, "\n]\n}\n");
    return b.s;
}

/* The rows are taken apart: one block a subdiv, every row in it; `empty`
 * (if not NULL) is what the skeleton keeps of a quads array. */
static void check_split(const char *text, size_t subdivs, size_t rows_each, const char *empty)
{
    pb_manifest_rows rows;
    PB_CHECK(pb_manifest_rows_split(text, strlen(text), &rows) == 1);
    PB_CHECK(rows.block_count == subdivs);
    for (size_t b = 0; b < rows.block_count; b++) {
        PB_CHECK(rows.blocks[b].subdiv == b);
        PB_CHECK(rows.blocks[b].count == rows_each);
    }
    PB_CHECK(rows.skeleton_size < strlen(text));
    PB_CHECK(!empty || strstr(rows.skeleton, empty) != NULL);
    pb_manifest_rows_free(&rows);
}

/* The row-by-row reading alone, no whole tree to fall back on: the tables
 * as text, or NULL when it fails. */
static char *rows_only(const char *text, unsigned flags)
{
    pb_manifest_rows rows;
    if (!pb_manifest_rows_split(text, strlen(text), &rows))
        return NULL;
    pb_json j;
    pb_error err;
    pb_json_init(&j, "bake/manifest.json", PB_JSON_EXPECTED, &err);
    cJSON *root = NULL;
    pb_manifest *m = NULL;
    pb_result r =
        pb_json_parse(&j, rows.skeleton, rows.skeleton_size, !(flags & PB_MANIFEST_LENIENT), &root);
    if (r == PB_OK)
        r = pb_manifest_tables("bake/manifest.json", root, &rows, flags, &m, &err);
    pb_manifest_rows_free(&rows);
    char *d = r == PB_OK ? describe(m) : NULL;
    pb_manifest_destroy(m);
    return d;
}

/* The row-by-row reading succeeds on its own and gives the whole tree's
 * tables. */
static void check_rows_only(const char *text)
{
    for (unsigned lenient = 0; lenient <= 1; lenient++) {
        pb_result code = PB_OK;
        char *expected = reading(text, strlen(text), lenient | PB_MANIFEST_WHOLE_TREE, &code);
        char *got = rows_only(text, lenient);
        PB_CHECK(code == PB_OK && got != NULL && strcmp(got, expected) == 0);
        free(got);
        free(expected);
    }
}

/* One reading of cJSON's output for text (formatted: a value a line). */
static char *reserialised(const char *text, int formatted)
{
    cJSON *root = cJSON_Parse(text);
    PB_CHECK(root != NULL);
    char *out = formatted ? cJSON_Print(root) : cJSON_PrintUnformatted(root);
    cJSON_Delete(root);
    return out;
}

/* Every one-byte damage of text: deleted, or replaced by a character that
 * matters to JSON or to the split. */
static void check_damage(const char *text, const char *what)
{
    static const char swaps[] = "[]{},:\" -1x\\";
    size_t size = strlen(text);
    char *damaged = malloc(size + 1);
    for (size_t i = 0; i < size; i++)
        for (size_t s = 0; s <= sizeof swaps - 1; s++) {
            size_t n = size;
            if (s == sizeof swaps - 1) { /* deleted */
                memcpy(damaged, text, i);
                memcpy(damaged + i, text + i + 1, size - i - 1);
                n = size - 1;
            } else {
                if (text[i] == swaps[s])
                    continue;
                memcpy(damaged, text, size);
                damaged[i] = swaps[s];
            }
            damaged[n] = '\0';
            char where[64];
            snprintf(where, sizeof where, "%s, byte %zu %s", what, i,
                     s == sizeof swaps - 1 ? "deleted" : "replaced");
            check_same(damaged, n, where);
        }
    free(damaged);
}

PB_TEST(corpus_both_readings_agree)
{
    static const char *const names[] = {"good.json",   "bad_levels.json", "huge_count.json",
                                        "syntax.json", "version.json",    "empty_object.json"};
    for (size_t i = 0; i < sizeof names / sizeof names[0]; i++) {
        size_t size = 0;
        char *text = read_corpus(names[i], &size);
        if (!text)
            continue;
        int ok = check_same(text, size, names[i]);
        PB_CHECK(strcmp(names[i], "good.json") != 0 || ok == 2);
        free(text);
    }
}

PB_TEST(writer_layout_is_read_row_by_row)
{
    size_t size = 0;
    char *good = read_corpus("good.json", &size);
    if (good) {
        check_split(good, 1, 2, "\"quads\": []");
        check_rows_only(good);
    }
    free(good);
    char *text = two_subdivs(40);
    check_split(text, 2, 40, "\"quads\": []");
    check_rows_only(text);
    PB_CHECK(check_same(text, strlen(text), "two subdivs") == 2);
    free(text);
}

PB_TEST(reserialised_layouts_give_the_same_tables)
{
    char *text = two_subdivs(12);
    pb_result code = PB_OK;
    char *expected = reading(text, strlen(text), PB_MANIFEST_WHOLE_TREE, &code);
    PB_CHECK(code == PB_OK);
    for (int formatted = 0; formatted <= 1; formatted++) {
        char *other = reserialised(text, formatted);
        PB_CHECK(check_same(other, strlen(other), formatted ? "cJSON_Print" : "one line") == 2);
        char *got = reading(other, strlen(other), 0, &code);
        PB_CHECK(code == PB_OK && strcmp(got, expected) == 0);
        check_split(other, 2, 12, NULL);
        check_rows_only(other);
        free(got);
        free(other);
    }
    free(expected);
    free(text);
}

/* Texts the split leaves to the whole tree, or whose rows it takes apart
 * while the tree reading reads another array: the same tables or error. */
PB_TEST(texts_the_split_cannot_take_apart)
{
    char *text = two_subdivs(6);
    static const struct {
        const char *from, *to;
    } edits[] = {
        {"\"quads\": [\n   [0,", "\"quads\": [\n   7, [0,"},     /* an element not an array */
        {"\"quads\": [", "\"qu\\u0061ds\": ["},                  /* the key escaped */
        {"\"quad_columns\"", "\"quads\": [], \"quad_columns\""}, /* a second quads, first */
        {"\n  ],\n  \"coverage\"", "\n  ], \"quads\": [[1]],\n  \"coverage\""}, /* and after */
        {"\"subdivs\": [", "\"subdivs\": [], \"subdivs\": ["},                  /* two subdivs */
        {"\"subdivs\": [", "\"subdivs\": [5,"}, /* the subdivs shifted by one */
        {"\"variables\"", "\"x\": {\"quads\": [[1]]}, \"variables\""}, /* elsewhere */
        {"\n}\n", "\n}\n{\"quads\": [[1]]}"},                          /* after the root */
    };
    for (size_t e = 0; e < sizeof edits / sizeof edits[0]; e++) {
        const char *at = strstr(text, edits[e].from);
        PB_CHECK(at != NULL);
        if (!at)
            continue;
        text_buf b = {0};
        put(&b, "%.*s", (int)(at - text), text);
        put(&b, "%s", edits[e].to);
        put(&b, "%s", at + strlen(edits[e].from));
        char what[32];
        snprintf(what, sizeof what, "edit %zu", e);
        check_same(b.s, b.len, what);
        free(b.s);
    }
    free(text);
}

PB_TEST(every_damaged_byte_gives_the_same_error)
{
    size_t size = 0;
    char *good = read_corpus("good.json", &size);
    if (good)
        check_damage(good, "good.json");
    free(good);
    char *text = two_subdivs(3);
    check_damage(text, "two subdivs");
    free(text);
}

int main(int argc, char **argv)
{
    return pb_test_main(argc, argv);
}
