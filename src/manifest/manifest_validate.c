/* The bake manifest reader, second pass (manifest.h): the relations
 * between the records manifest.c parsed, checked on the tables (no JSON
 * left), so that a lookup may index them without further checks: names
 * unique, each file's subdiv listed and its level sizes those of its K and
 * slot grid in the bake's sample mode, each subdiv's faces in order, and
 * each quad's files holding its subdiv, variable and K with its slot inside
 * their grid, and no two quads in one slot.  Errors name the JSON path of the value at fault, as
 * the first pass does.  The lenient reading needs none of it: the one relation it relies on, quad
 * -> file index, the first pass has already checked. */
#include "manifest/manifest.h"

#include "core/checked.h"
#include "core/json.h"

#include <stdlib.h>
#include <string.h>

static pb_result unique_names(pb_json *j, const char *key, const char *what, const void *base,
                              size_t count, size_t stride)
{
    for (size_t i = 0; i < count; i++) {
        const char *name = *(char *const *)((const char *)base + i * stride);
        for (size_t u = 0; u < i; u++)
            if (strcmp(*(char *const *)((const char *)base + u * stride), name) == 0) {
                size_t mark = pb_json_push_key(j, key);
                pb_json_push_index(j, i);
                pb_result r =
                    pb_json_fail(j, PB_ERR_INVALID_INPUT, "%s '%s' listed twice", what, name);
                pb_json_pop(j, mark);
                return r;
            }
    }
    return PB_OK;
}

/* The size of per-quad level l of file f: its slot grid of blocks of
 * 2^(k - l) texels (+ 1 in vertices mode, where blocks share no edge). */
static pb_result check_levels(pb_json *j, const pb_manifest *m, const pb_manifest_file *f)
{
    for (int32_t l = 0; l <= f->k; l++) {
        uint64_t b = ((uint64_t)1 << (f->k - l)) + (m->vertices ? 1 : 0);
        uint64_t ew = f->cols * b, eh = f->rows * b;
        if (f->levels[l].width == ew && f->levels[l].height == eh)
            continue;
        size_t mark = pb_json_push_key(j, "levels");
        pb_json_push_index(j, (size_t)l);
        pb_result r = pb_json_fail(
            j, PB_ERR_INVALID_INPUT,
            "level is %lld x %lld; K = %d with %u x %u slots in %s mode needs %llu x %llu",
            (long long)f->levels[l].width, (long long)f->levels[l].height, (int)f->k,
            (unsigned)f->cols, (unsigned)f->rows, m->vertices ? "vertices" : "centers",
            (unsigned long long)ew, (unsigned long long)eh);
        pb_json_pop(j, mark);
        return r;
    }
    return PB_OK;
}

static pb_result check_files(pb_json *j, const pb_manifest *m)
{
    pb_result r = PB_OK;
    size_t mark = pb_json_push_key(j, "files");
    for (size_t i = 0; i < m->file_count && r == PB_OK; i++) {
        size_t old = pb_json_push_index(j, i);
        r = check_levels(j, m, &m->files[i]);
        pb_json_pop(j, old);
    }
    for (size_t i = 0; i < m->file_count && r == PB_OK; i++)
        if (m->files[i].subdiv >= m->subdiv_count) {
            size_t old = pb_json_push_index(j, i);
            pb_json_push_key(j, "subdiv");
            r = pb_json_fail(j, PB_ERR_INVALID_INPUT, "subdiv %zu of %zu", m->files[i].subdiv,
                             m->subdiv_count);
            pb_json_pop(j, old);
        }
    pb_json_pop(j, mark);
    return r;
}

/* Quad q's files (the path is at the quad's row). */
static pb_result check_quad_files(pb_json *j, const pb_manifest *m, size_t si, size_t q)
{
    const pb_manifest_subdiv *sd = &m->subdivs[si];
    const pb_manifest_quad *rec = &sd->quads[q];
    const size_t nv = m->variable_count;
    for (size_t var = 0; var < nv; var++) {
        const size_t fi = sd->quad_files[q * nv + var];
        const pb_manifest_file *f = &m->files[fi];
        if (f->subdiv != si || f->variable != var || f->k != rec->k) {
            size_t mark = pb_json_push_index(j, 7);
            pb_json_push_index(j, var);
            pb_result r = pb_json_fail(j, PB_ERR_INVALID_INPUT,
                                       "file %zu holds subdiv %zu, variable %zu, K %d; the quad "
                                       "needs subdiv %zu, variable %zu, K %d",
                                       fi, f->subdiv, f->variable, (int)f->k, si, var, (int)rec->k);
            pb_json_pop(j, mark);
            return r;
        }
        if (rec->col >= f->cols || rec->row >= f->rows ||
            (uint64_t)rec->row * f->cols + rec->col >= f->quad_count)
            return pb_json_fail(j, PB_ERR_INVALID_INPUT,
                                "slot (%u, %u) outside file %zu's %u x %u grid of %u quads",
                                (unsigned)rec->col, (unsigned)rec->row, fi, (unsigned)f->cols,
                                (unsigned)f->rows, (unsigned)f->quad_count);
    }
    return PB_OK;
}

/* Faces in order, their quads numbered 0, 1, ...; fills the face tables. */
static pb_result check_subdiv(pb_json *j, const pb_manifest *m, size_t si)
{
    pb_manifest_subdiv *sd = &m->subdivs[si];
    size_t n = sd->face_count ? sd->face_count : 1;
    if (!(sd->face_first = pb_calloc_array(n, sizeof *sd->face_first)) ||
        !(sd->face_quads = pb_calloc_array(n, sizeof *sd->face_quads)))
        return pb_error_set(j->err, PB_ERR_NO_MEMORY, NULL, 0, "manifest: out of memory");
    int64_t prev_face = -1;
    pb_result r = PB_OK;
    size_t mark = pb_json_push_key(j, "quads");
    for (size_t q = 0; q < sd->quad_count && r == PB_OK; q++) {
        const pb_manifest_quad *rec = &sd->quads[q];
        const int64_t face = rec->face;
        size_t old = pb_json_push_index(j, q);
        if (face >= (int64_t)sd->face_count || face < prev_face ||
            (face == prev_face && rec->quad != sd->face_quads[face]) ||
            (face != prev_face && rec->quad != 0)) {
            pb_json_push_index(j, 1);
            r = pb_json_fail(j, PB_ERR_INVALID_INPUT,
                             "face %lld quad %lld out of order (faces must be ascending, below "
                             "face_count %lld, quads numbered from 0)",
                             (long long)face, (long long)rec->quad, (long long)sd->face_count);
        } else {
            if (face != prev_face)
                sd->face_first[face] = (uint32_t)q;
            sd->face_quads[face]++;
            prev_face = face;
            if (rec->k >= 0)
                r = check_quad_files(j, m, si, q);
        }
        pb_json_pop(j, old);
    }
    pb_json_pop(j, mark);
    return r;
}

/* One quad's slot in one of its files, for the duplicate search. */
typedef struct slot_use {
    uint32_t file, slot, subdiv, ptex;
} slot_use;

static int compare_slot_use(const void *a, const void *b)
{
    const slot_use *x = a, *y = b;
    if (x->file != y->file)
        return x->file < y->file ? -1 : 1;
    if (x->slot != y->slot)
        return x->slot < y->slot ? -1 : 1;
    if (x->subdiv != y->subdiv)
        return x->subdiv < y->subdiv ? -1 : 1;
    return x->ptex < y->ptex ? -1 : x->ptex > y->ptex;
}

/* No two quads in one slot (file, column, row): the second would read the
 * first's texels.  Sorted rather than marked in a per-file table, so the
 * memory is that of the quads listed, not of the grids a file claims. */
static pb_result unique_slots(pb_json *j, const pb_manifest *m)
{
    size_t n = 0;
    for (size_t si = 0; si < m->subdiv_count; si++)
        n += m->subdivs[si].quad_count * m->variable_count;
    slot_use *uses = pb_calloc_array(n ? n : 1, sizeof *uses);
    if (!uses)
        return pb_error_set(j->err, PB_ERR_NO_MEMORY, NULL, 0, "manifest: out of memory");
    size_t used = 0;
    for (size_t si = 0; si < m->subdiv_count; si++) {
        const pb_manifest_subdiv *sd = &m->subdivs[si];
        for (size_t q = 0; q < sd->quad_count; q++) {
            if (sd->quads[q].k < 0)
                continue;
            for (size_t var = 0; var < m->variable_count; var++) {
                uint32_t fi = sd->quad_files[q * m->variable_count + var];
                uses[used++] =
                    (slot_use){fi, sd->quads[q].row * m->files[fi].cols + sd->quads[q].col,
                               (uint32_t)si, (uint32_t)q};
            }
        }
    }
    qsort(uses, used, sizeof *uses, compare_slot_use);
    pb_result r = PB_OK;
    for (size_t i = 1; i < used && r == PB_OK; i++) {
        const slot_use *a = &uses[i - 1], *b = &uses[i];
        if (a->file != b->file || a->slot != b->slot)
            continue;
        const pb_manifest_file *f = &m->files[b->file];
        size_t mark = pb_json_push_key(j, "subdivs");
        pb_json_push_index(j, b->subdiv);
        pb_json_push_key(j, "quads");
        pb_json_push_index(j, b->ptex);
        r = pb_json_fail(j, PB_ERR_INVALID_INPUT,
                         "quad %u has the slot (%u, %u) of file %u ('%s') that quad %u of subdiv "
                         "'%s' has: two quads cannot share a slot",
                         (unsigned)b->ptex, (unsigned)(b->slot % f->cols),
                         (unsigned)(b->slot / f->cols), (unsigned)b->file, f->path,
                         (unsigned)a->ptex, m->subdivs[a->subdiv].name);
        pb_json_pop(j, mark);
    }
    free(uses);
    return r;
}

pb_result pb_manifest_validate(pb_manifest *m, const char *file, unsigned flags, pb_error *err)
{
    if (flags & PB_MANIFEST_LENIENT)
        return PB_OK;
    pb_json j;
    pb_json_init(&j, file, PB_JSON_EXPECTED, err);
    pb_result r = unique_names(&j, "variables", "variable", m->variables, m->variable_count,
                               sizeof *m->variables);
    if (r == PB_OK)
        r = check_files(&j, m);
    if (r == PB_OK)
        r = unique_names(&j, "subdivs", "subdiv", m->subdivs, m->subdiv_count, sizeof *m->subdivs);
    for (size_t si = 0; si < m->subdiv_count && r == PB_OK; si++) {
        size_t mark = pb_json_push_key(&j, "subdivs");
        pb_json_push_index(&j, si);
        r = check_subdiv(&j, m, si);
        pb_json_pop(&j, mark);
    }
    if (r == PB_OK)
        r = unique_slots(&j, m);
    return r;
}
