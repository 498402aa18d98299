/* The control mesh: validation and a deep copy of a pb_mesh_desc.
 *
 * Validation runs in one pass per array, before anything is allocated for
 * the result, and every check is linear or hashed (meshes can have millions
 * of faces): a face repeating a vertex is found with a per-vertex stamp for
 * large faces, crease edges are looked up in an open-addressing hash of the
 * crease edges while the face edges are scanned once.  Non-manifold
 * topology (an edge shared by 3 or more faces, fans meeting at a vertex, an
 * edge used twice in the same direction) is accepted, as OpenSubdiv accepts
 * it; only what OpenSubdiv's Far factory would reject, or what would make
 * the numbers meaningless, is an error.
 *
 * Merging: a crease given twice for the same (unordered) edge, or a corner
 * given twice for the same vertex, is kept once with the later sharpness,
 * as repeated Far setBaseEdgeSharpness / setBaseVertexSharpness calls do.
 * Negative sharpness is clamped to 0, as OpenSubdiv's regression harness
 * does; NaN is an error.
 */
#include "mesh/mesh_internal.h"

#include "core/checked.h"
#include "core/names.h"

#include <math.h>
#include <stdbool.h>
#include <stdlib.h>
#include <string.h>

/* ---- a small open-addressing hash from 64-bit keys to uint32 slots ---- */

#define PB_HASH_EMPTY UINT64_MAX

typedef struct pb_key_map {
    uint64_t *keys;
    uint32_t *values;
    size_t mask;
} pb_key_map;

static bool key_map_init(pb_key_map *map, size_t count)
{
    size_t capacity = 16;
    while (capacity / 2 < count) {
        if (capacity > SIZE_MAX / 4)
            return false;
        capacity *= 2;
    }
    map->keys = pb_calloc_array(capacity, sizeof *map->keys);
    map->values = pb_calloc_array(capacity, sizeof *map->values);
    map->mask = capacity - 1;
    if (map->keys == NULL || map->values == NULL)
        return false;
    for (size_t i = 0; i < capacity; i++)
        map->keys[i] = PB_HASH_EMPTY;
    return true;
}

static void key_map_free(pb_key_map *map)
{
    free(map->keys);
    free(map->values);
    map->keys = NULL;
    map->values = NULL;
}

static size_t key_hash(uint64_t key)
{
    key ^= key >> 29;
    key *= UINT64_C(0x9E3779B97F4A7C15);
    return (size_t)(key ^ (key >> 32));
}

/* Returns the slot of `key`: found (keys[slot] == key) or the empty slot
 * where it would go. */
static size_t key_map_slot(const pb_key_map *map, uint64_t key)
{
    size_t slot = key_hash(key) & map->mask;
    while (map->keys[slot] != PB_HASH_EMPTY && map->keys[slot] != key)
        slot = (slot + 1) & map->mask;
    return slot;
}

static uint64_t edge_key(uint32_t a, uint32_t b)
{
    return a < b ? ((uint64_t)a << 32) | b : ((uint64_t)b << 32) | a;
}

static int compare_u32(const void *a, const void *b)
{
    uint32_t x = *(const uint32_t *)a, y = *(const uint32_t *)b;
    return (x > y) - (x < y);
}

/* ---- validation ---- */

static pb_result fail(pb_mesh_fault *fault, pb_mesh_fault_kind kind, size_t index, pb_result code)
{
    if (fault != NULL) {
        fault->kind = kind;
        fault->index = index;
    }
    return code;
}

/* Sharpness as stored: NaN is an error (returns false), negative clamps to 0. */
static bool clean_sharpness(float s, float *out)
{
    if (isnan(s))
        return false;
    *out = s < 0.0f ? 0.0f : s;
    return true;
}

static pb_result check_faces(const pb_mesh_desc *d, uint32_t *total_out, pb_error *err,
                             pb_mesh_fault *fault)
{
    uint64_t total = 0;
    for (size_t f = 0; f < d->face_count; f++) {
        uint32_t n = d->face_sizes[f];
        if (n < 3) {
            pb_error_set(err, PB_ERR_INVALID_INPUT, NULL, 0,
                         "face %zu has %u %s; a face needs at least 3", f, n,
                         pb_plural(n, "vertex", "vertices"));
            pb_error_set_where(err, "face %zu", f);
            return fail(fault, PB_MESH_FAULT_FACE, f, PB_ERR_INVALID_INPUT);
        }
        total += n;
        if (total > UINT32_MAX) {
            pb_error_set(err, PB_ERR_LIMIT, NULL, 0,
                         "more than %lu face-vertices in all (face sizes overflow uint32)",
                         (unsigned long)UINT32_MAX);
            pb_error_set_where(err, "face %zu", f);
            return fail(fault, PB_MESH_FAULT_FACE, f, PB_ERR_LIMIT);
        }
    }

    /* Large faces check for a repeated vertex with a per-vertex stamp (face
     * index + 1), allocated only if such a face exists. */
    uint32_t *stamp = NULL;
    size_t offset = 0;
    pb_result result = PB_OK;
    for (size_t f = 0; f < d->face_count && result == PB_OK; f++) {
        uint32_t n = d->face_sizes[f];
        const uint32_t *fv = d->face_vertices + offset;
        offset += n;
        for (uint32_t k = 0; k < n; k++) {
            if (fv[k] >= d->vertex_count) {
                pb_error_set(err, PB_ERR_INVALID_INPUT, NULL, 0,
                             "face %zu: vertex index %u out of range (the mesh has %zu %s)", f,
                             fv[k], d->vertex_count,
                             pb_plural(d->vertex_count, "vertex", "vertices"));
                pb_error_set_where(err, "face %zu", f);
                result = fail(fault, PB_MESH_FAULT_FACE, f, PB_ERR_INVALID_INPUT);
                break;
            }
        }
        if (result != PB_OK)
            break;
        uint32_t repeated = UINT32_MAX;
        if (n <= 16) {
            for (uint32_t i = 1; i < n && repeated == UINT32_MAX; i++)
                for (uint32_t j = 0; j < i; j++)
                    if (fv[i] == fv[j]) {
                        repeated = fv[i];
                        break;
                    }
        } else {
            if (stamp == NULL) {
                stamp = pb_calloc_array(d->vertex_count, sizeof *stamp);
                if (stamp == NULL) {
                    result = pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0,
                                          "out of memory checking faces");
                    break;
                }
            }
            /* face_count <= UINT32_MAX - 1 was checked, so f + 1 fits. */
            uint32_t mark = (uint32_t)(f + 1);
            for (uint32_t i = 0; i < n; i++) {
                if (stamp[fv[i]] == mark) {
                    repeated = fv[i];
                    break;
                }
                stamp[fv[i]] = mark;
            }
        }
        if (repeated != UINT32_MAX) {
            pb_error_set(err, PB_ERR_INVALID_INPUT, NULL, 0,
                         "face %zu repeats vertex %u; a face may use a vertex only once", f,
                         repeated);
            pb_error_set_where(err, "face %zu", f);
            result = fail(fault, PB_MESH_FAULT_FACE, f, PB_ERR_INVALID_INPUT);
        }
    }
    free(stamp);
    *total_out = (uint32_t)total;
    return result;
}

/* Checks the creases and merges repeated edges: out_index[i] is the output
 * crease that input crease i went to; returns the output count. */
static pb_result check_creases(const pb_mesh_desc *d, uint32_t *out_index, size_t *out_count,
                               pb_error *err, pb_mesh_fault *fault)
{
    *out_count = 0;
    if (d->crease_count == 0)
        return PB_OK;
    for (size_t i = 0; i < d->crease_count; i++) {
        uint32_t a = d->crease_vertices[2 * i], b = d->crease_vertices[2 * i + 1];
        uint32_t bad = a >= d->vertex_count ? a : b >= d->vertex_count ? b : UINT32_MAX;
        float s;
        if (bad != UINT32_MAX) {
            pb_error_set(err, PB_ERR_INVALID_INPUT, NULL, 0,
                         "crease vertex %u out of range (the mesh has %zu %s)", bad,
                         d->vertex_count, pb_plural(d->vertex_count, "vertex", "vertices"));
        } else if (a == b) {
            pb_error_set(err, PB_ERR_INVALID_INPUT, NULL, 0,
                         "crease joins vertex %u to itself; %u-%u is not an edge of any face", a, a,
                         b);
        } else if (!clean_sharpness(d->crease_sharpness[i], &s)) {
            pb_error_set(err, PB_ERR_INVALID_INPUT, NULL, 0, "crease sharpness is NaN");
        } else {
            continue;
        }
        pb_error_set_where(err, "crease %zu (vertices %u-%u)", i, a, b);
        return fail(fault, PB_MESH_FAULT_CREASE, i, PB_ERR_INVALID_INPUT);
    }

    pb_key_map map;
    if (!key_map_init(&map, d->crease_count)) {
        key_map_free(&map);
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "out of memory for %zu creases",
                            d->crease_count);
    }
    uint8_t *found = NULL;
    size_t count = 0;
    for (size_t i = 0; i < d->crease_count; i++) {
        uint64_t key = edge_key(d->crease_vertices[2 * i], d->crease_vertices[2 * i + 1]);
        size_t slot = key_map_slot(&map, key);
        if (map.keys[slot] != key) {
            map.keys[slot] = key;
            map.values[slot] = (uint32_t)count++;
        }
        out_index[i] = map.values[slot];
    }
    found = pb_calloc_array(count, 1);
    if (found == NULL) {
        key_map_free(&map);
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "out of memory for %zu creases",
                            d->crease_count);
    }
    size_t offset = 0;
    for (size_t f = 0; f < d->face_count; f++) {
        uint32_t n = d->face_sizes[f];
        const uint32_t *fv = d->face_vertices + offset;
        offset += n;
        for (uint32_t k = 0; k < n; k++) {
            uint64_t key = edge_key(fv[k], fv[k + 1 < n ? k + 1 : 0]);
            size_t slot = key_map_slot(&map, key);
            if (map.keys[slot] == key)
                found[map.values[slot]] = 1;
        }
    }
    pb_result result = PB_OK;
    for (size_t i = 0; i < d->crease_count; i++) {
        if (!found[out_index[i]]) {
            uint32_t a = d->crease_vertices[2 * i], b = d->crease_vertices[2 * i + 1];
            pb_error_set(err, PB_ERR_INVALID_INPUT, NULL, 0,
                         "crease on %u-%u, which is not an edge of any face", a, b);
            pb_error_set_where(err, "crease %zu (vertices %u-%u)", i, a, b);
            result = fail(fault, PB_MESH_FAULT_CREASE, i, PB_ERR_INVALID_INPUT);
            break;
        }
    }
    free(found);
    key_map_free(&map);
    *out_count = count;
    return result;
}

static pb_result check_corners(const pb_mesh_desc *d, uint32_t *out_index, size_t *out_count,
                               pb_error *err, pb_mesh_fault *fault)
{
    *out_count = 0;
    if (d->corner_count == 0)
        return PB_OK;
    for (size_t i = 0; i < d->corner_count; i++) {
        uint32_t v = d->corner_vertices[i];
        float s;
        if (v >= d->vertex_count) {
            pb_error_set(err, PB_ERR_INVALID_INPUT, NULL, 0,
                         "corner vertex %u out of range (the mesh has %zu %s)", v, d->vertex_count,
                         pb_plural(d->vertex_count, "vertex", "vertices"));
        } else if (!clean_sharpness(d->corner_sharpness[i], &s)) {
            pb_error_set(err, PB_ERR_INVALID_INPUT, NULL, 0, "corner sharpness is NaN");
        } else {
            continue;
        }
        pb_error_set_where(err, "corner %zu (vertex %u)", i, v);
        return fail(fault, PB_MESH_FAULT_CORNER, i, PB_ERR_INVALID_INPUT);
    }
    pb_key_map map;
    if (!key_map_init(&map, d->corner_count)) {
        key_map_free(&map);
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "out of memory for %zu corners",
                            d->corner_count);
    }
    size_t count = 0;
    for (size_t i = 0; i < d->corner_count; i++) {
        uint64_t key = d->corner_vertices[i];
        size_t slot = key_map_slot(&map, key);
        if (map.keys[slot] != key) {
            map.keys[slot] = key;
            map.values[slot] = (uint32_t)count++;
        }
        out_index[i] = map.values[slot];
    }
    key_map_free(&map);
    *out_count = count;
    return PB_OK;
}

static pb_result check_settings(const pb_mesh_settings *in, pb_mesh_settings *out, pb_error *err)
{
    const char *bad = NULL;
    if ((unsigned)in->boundary > PB_BOUNDARY_EDGE_ONLY)
        bad = "boundary interpolation is not a pb_boundary_interp value";
    else if ((unsigned)in->crease_method > PB_CREASE_CHAIKIN)
        bad = "crease method is not a pb_crease_method value";
    else if ((unsigned)in->triangles > PB_TRIANGLES_SMOOTH)
        bad = "triangle rule is not a pb_triangle_rule value";
    if (bad != NULL) {
        pb_error_set(err, PB_ERR_INVALID_INPUT, NULL, 0, "%s", bad);
        pb_error_set_where(err, "settings");
        return PB_ERR_INVALID_INPUT;
    }
    *out = *in;
    return PB_OK;
}

static pb_result check_counts(const pb_mesh_desc *d, pb_error *err)
{
    if (d->face_count == 0)
        return pb_error_set(err, PB_ERR_INVALID_INPUT, NULL, 0, "empty mesh: no faces");
    if (d->vertex_count == 0)
        return pb_error_set(err, PB_ERR_INVALID_INPUT, NULL, 0, "empty mesh: no vertices");
    const char *null_array = NULL;
    if (d->positions == NULL)
        null_array = "positions";
    else if (d->face_sizes == NULL)
        null_array = "face_sizes";
    else if (d->face_vertices == NULL)
        null_array = "face_vertices";
    else if (d->crease_count && (d->crease_vertices == NULL || d->crease_sharpness == NULL))
        null_array = "crease_vertices or crease_sharpness";
    else if (d->corner_count && (d->corner_vertices == NULL || d->corner_sharpness == NULL))
        null_array = "corner_vertices or corner_sharpness";
    else if (d->hole_count && d->hole_faces == NULL)
        null_array = "hole_faces";
    if (null_array != NULL)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0,
                            "pb_mesh_desc.%s is NULL with a non-zero count", null_array);
    size_t bytes;
    /* Indices are uint32: every count must leave room for them, and the
     * face offsets (face_count + 1 of them) must fit too. */
    if (d->vertex_count > UINT32_MAX || !pb_mul_size(d->vertex_count, 3 * sizeof(double), &bytes))
        return pb_error_set(err, PB_ERR_LIMIT, NULL, 0,
                            "%zu vertices: more than a uint32 index can address", d->vertex_count);
    if (d->face_count >= UINT32_MAX)
        return pb_error_set(err, PB_ERR_LIMIT, NULL, 0,
                            "%zu faces: more than a uint32 index can address", d->face_count);
    if (!pb_mul_size(d->crease_count, 2 * sizeof(uint32_t), &bytes) || d->crease_count > UINT32_MAX)
        return pb_error_set(err, PB_ERR_LIMIT, NULL, 0, "%zu creases: too many", d->crease_count);
    if (d->corner_count > UINT32_MAX)
        return pb_error_set(err, PB_ERR_LIMIT, NULL, 0, "%zu corners: too many", d->corner_count);
    if (d->hole_count > UINT32_MAX)
        return pb_error_set(err, PB_ERR_LIMIT, NULL, 0, "%zu holes: too many", d->hole_count);
    return PB_OK;
}

pb_result pb_mesh_create_checked(const pb_mesh_desc *d, pb_mesh **out_mesh, pb_error *err,
                                 pb_mesh_fault *fault, pb_mesh_adopt *adopt)
{
    if (fault != NULL) {
        fault->kind = PB_MESH_FAULT_NONE;
        fault->index = 0;
    }
    if (out_mesh == NULL || d == NULL)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0,
                            "pb_mesh_create: desc and out_mesh must not be NULL");
    *out_mesh = NULL;
    pb_result r = check_counts(d, err);
    if (r != PB_OK)
        return r;

    for (size_t i = 0; i < d->vertex_count * 3; i++) {
        if (!isfinite(d->positions[i])) {
            size_t v = i / 3;
            pb_error_set(err, PB_ERR_INVALID_INPUT, NULL, 0,
                         "vertex %zu has a non-finite coordinate (%c = %g)", v, "xyz"[i % 3],
                         d -> positions[i]);
            pb_error_set_where(err, "vertex %zu", v);
            return fail(fault, PB_MESH_FAULT_VERTEX, v, PB_ERR_INVALID_INPUT);
        }
        if (fabs(d->positions[i]) > PB_MESH_MAX_COORDINATE) {
            size_t v = i / 3;
            pb_error_set(err, PB_ERR_INVALID_INPUT, NULL, 0,
                         "vertex %zu has a coordinate too large for the limit surface (%c = %g; "
                         "up to %g is accepted)",
                         v, "xyz"[i % 3], d -> positions[i], PB_MESH_MAX_COORDINATE);
            pb_error_set_where(err, "vertex %zu", v);
            return fail(fault, PB_MESH_FAULT_VERTEX, v, PB_ERR_INVALID_INPUT);
        }
    }
    pb_mesh_settings settings;
    const pb_mesh_settings defaults = pb_mesh_settings_default();
    r = check_settings(d->settings ? d->settings : &defaults, &settings, err);
    if (r != PB_OK)
        return r;
    uint32_t total = 0;
    r = check_faces(d, &total, err, fault);
    if (r != PB_OK)
        return r;
    for (size_t i = 0; i < d->hole_count; i++) {
        if (d->hole_faces[i] >= d->face_count) {
            pb_error_set(err, PB_ERR_INVALID_INPUT, NULL, 0,
                         "hole face index %u out of range (the mesh has %zu %s)", d->hole_faces[i],
                         d->face_count, pb_plural(d->face_count, "face", "faces"));
            pb_error_set_where(err, "hole %zu (face %u)", i, d->hole_faces[i]);
            return fail(fault, PB_MESH_FAULT_HOLE, i, PB_ERR_INVALID_INPUT);
        }
    }

    uint32_t *crease_map = pb_calloc_array(d->crease_count, sizeof *crease_map);
    uint32_t *corner_map = pb_calloc_array(d->corner_count, sizeof *corner_map);
    pb_mesh *m = calloc(1, sizeof *m);
    if (crease_map == NULL || corner_map == NULL || m == NULL) {
        r = pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "out of memory creating a mesh");
        goto done;
    }
    size_t crease_count = 0, corner_count = 0;
    r = check_creases(d, crease_map, &crease_count, err, fault);
    if (r == PB_OK)
        r = check_corners(d, corner_map, &corner_count, err, fault);
    if (r != PB_OK)
        goto done;

    m->vertex_count = d->vertex_count;
    m->face_count = d->face_count;
    m->settings = settings;
    bool adopt_positions = adopt && adopt->positions && adopt->positions == d->positions;
    bool adopt_face_vertices =
        adopt && adopt->face_vertices && adopt->face_vertices == d->face_vertices;
    if (adopt_positions) {
        /* Shrinking never fails in practice; if it does the block stays as it was. */
        double *shrunk = realloc(adopt->positions, d->vertex_count * 3 * sizeof(double));
        m->positions = shrunk ? shrunk : adopt->positions;
        adopt->positions = NULL;
    } else {
        m->positions = pb_calloc_array(d->vertex_count * 3, sizeof *m->positions);
        if (m->positions)
            memcpy(m->positions, d->positions, d->vertex_count * 3 * sizeof *m->positions);
    }
    if (adopt_face_vertices) {
        uint32_t *shrunk = realloc(adopt->face_vertices, (size_t)total * sizeof(uint32_t));
        m->face_vertices = shrunk ? shrunk : adopt->face_vertices;
        adopt->face_vertices = NULL;
    } else {
        m->face_vertices = pb_calloc_array(total, sizeof *m->face_vertices);
        if (m->face_vertices)
            memcpy(m->face_vertices, d->face_vertices, (size_t)total * sizeof *m->face_vertices);
    }
    m->face_offsets = pb_calloc_array(d->face_count + 1, sizeof *m->face_offsets);
    m->crease_vertices = pb_calloc_array(crease_count * 2, sizeof *m->crease_vertices);
    m->crease_sharpness = pb_calloc_array(crease_count, sizeof *m->crease_sharpness);
    m->corner_vertices = pb_calloc_array(corner_count, sizeof *m->corner_vertices);
    m->corner_sharpness = pb_calloc_array(corner_count, sizeof *m->corner_sharpness);
    m->hole_faces = pb_calloc_array(d->hole_count, sizeof *m->hole_faces);
    if (!m->positions || !m->face_offsets || !m->face_vertices || !m->crease_vertices ||
        !m->crease_sharpness || !m->corner_vertices || !m->corner_sharpness || !m->hole_faces) {
        r = pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "out of memory creating a mesh");
        goto done;
    }
    m->face_offsets[0] = 0;
    for (size_t f = 0; f < d->face_count; f++)
        m->face_offsets[f + 1] = m->face_offsets[f] + d->face_sizes[f];

    /* Merged creases keep the vertex order of their first mention and the
     * sharpness of their last. */
    m->crease_count = crease_count;
    for (size_t i = d->crease_count; i-- > 0;) {
        uint32_t o = crease_map[i];
        m->crease_vertices[2 * o] = d->crease_vertices[2 * i];
        m->crease_vertices[2 * o + 1] = d->crease_vertices[2 * i + 1];
    }
    for (size_t i = 0; i < d->crease_count; i++)
        clean_sharpness(d->crease_sharpness[i], &m->crease_sharpness[crease_map[i]]);
    m->corner_count = corner_count;
    for (size_t i = 0; i < d->corner_count; i++) {
        m->corner_vertices[corner_map[i]] = d->corner_vertices[i];
        clean_sharpness(d->corner_sharpness[i], &m->corner_sharpness[corner_map[i]]);
    }
    if (d->hole_count > 0) {
        memcpy(m->hole_faces, d->hole_faces, d->hole_count * sizeof *m->hole_faces);
        qsort(m->hole_faces, d->hole_count, sizeof *m->hole_faces, compare_u32);
        size_t unique = 1;
        for (size_t i = 1; i < d->hole_count; i++)
            if (m->hole_faces[i] != m->hole_faces[unique - 1])
                m->hole_faces[unique++] = m->hole_faces[i];
        m->hole_count = unique;
    }

done:
    free(crease_map);
    free(corner_map);
    if (r != PB_OK) {
        pb_mesh_destroy(m);
        return r;
    }
    *out_mesh = m;
    return PB_OK;
}

pb_result pb_mesh_create(const pb_mesh_desc *desc, pb_mesh **out_mesh, pb_error *err)
{
    return pb_mesh_create_checked(desc, out_mesh, err, NULL, NULL);
}

void pb_mesh_destroy(pb_mesh *mesh)
{
    if (mesh == NULL)
        return;
    free(mesh->positions);
    free(mesh->face_offsets);
    free(mesh->face_vertices);
    free(mesh->crease_vertices);
    free(mesh->crease_sharpness);
    free(mesh->corner_vertices);
    free(mesh->corner_sharpness);
    free(mesh->hole_faces);
    free(mesh);
}
