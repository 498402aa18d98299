/* The Ptex export without libPtex: files read back by a minimal reader of
 * the published layout written here (header, section sizes, zipped face
 * info, constant data, level info, level 0 blocks), checked against the
 * bake (the sampler), hand-derived adjacency of a small mesh with
 * triangles, a hole and boundaries, and the documented refusals.  The
 * libPtex and OpenSubdiv comparison is ptex_check.cpp (ptex_ref.* tests).
 *
 * `test_export make VARIANT DIR` builds a scene, its bake and the export
 * into DIR for ptex_ref.* (variants: holes_half, holes_uint8,
 * holes_uint16, grid_float, grid_uniform, grid_tiled). */
#include "bake/bake_fixture.h"
#include "test_util.h"

#include <paintbake/export.h>
#include <paintbake/sampler.h>

#include <dirent.h>
#include <stdint.h>
#include <sys/wait.h>
#include <zlib.h>

typedef struct ptx {
    unsigned char *bytes;
    size_t size;
    uint32_t datatype, nlevels, nfaces, nchannels, faceinfosize, constdatasize, levelinfosize;
    int32_t alphachan;
    uint64_t leveldatasize;
    uint32_t metazip, metamem;
    unsigned char *faceinfo; /* 20 bytes per face */
    unsigned char *constdata;
    size_t pixel;
} ptx;

static uint32_t rd32(const unsigned char *p)
{
    return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
}

static uint64_t rd64(const unsigned char *p)
{
    return rd32(p) | (uint64_t)rd32(p + 4) << 32;
}

static unsigned char *inflate_all(const unsigned char *src, size_t size, size_t out_size)
{
    unsigned char *out = malloc(out_size ? out_size : 1);
    uLongf n = out_size;
    if (!out || uncompress(out, &n, src, size) != Z_OK || n != out_size) {
        free(out);
        return NULL;
    }
    return out;
}

/* Reads and checks the layout; 0 when it does not hold together. */
static int ptx_read(const char *path, ptx *p)
{
    memset(p, 0, sizeof *p);
    p->bytes = (unsigned char *)pt_read_file(path, &p->size);
    if (!p->bytes || p->size < 112 || memcmp(p->bytes, "Ptex", 4) != 0 || rd32(p->bytes + 4) != 1 ||
        rd32(p->bytes + 8) != 1) {
        fprintf(stderr, "%s: not a quad Ptex file\n", path);
        return 0;
    }
    const unsigned char *h = p->bytes;
    p->datatype = rd32(h + 12);
    p->alphachan = (int32_t)rd32(h + 16);
    p->nchannels = (uint32_t)(h[20] | h[21] << 8);
    p->nlevels = (uint32_t)(h[22] | h[23] << 8);
    p->nfaces = rd32(h + 24);
    p->faceinfosize = rd32(h + 32);
    p->constdatasize = rd32(h + 36);
    p->levelinfosize = rd32(h + 40);
    p->leveldatasize = rd64(h + 48);
    p->metazip = rd32(h + 56);
    p->metamem = rd32(h + 60);
    uint32_t ext = rd32(h + 28);
    static const size_t value_bytes[] = {1, 2, 2, 4};
    p->pixel = value_bytes[p->datatype & 3] * p->nchannels;
    uint64_t total = 64 + (uint64_t)ext + p->faceinfosize + p->constdatasize + p->levelinfosize +
                     p->leveldatasize + p->metazip + 8;
    if (ext != 40 || total != p->size || p->levelinfosize != 16 * p->nlevels) {
        fprintf(stderr, "%s: sections add up to %llu bytes, the file has %zu\n", path,
                (unsigned long long)total, p->size);
        return 0;
    }
    if (rd64(h + 64 + 32) != p->size) { /* edit data would start at the end */
        fprintf(stderr, "%s: editdatapos is not the end\n", path);
        return 0;
    }
    const unsigned char *s = h + 104;
    p->faceinfo = inflate_all(s, p->faceinfosize, (size_t)p->nfaces * 20);
    p->constdata = inflate_all(s + p->faceinfosize, p->constdatasize, p->nfaces * p->pixel);
    return p->faceinfo && p->constdata;
}

static void ptx_free(ptx *p)
{
    free(p->bytes);
    free(p->faceinfo);
    free(p->constdata);
}

/* Level `level`'s info record; level == nlevels gives where level data starts. */
static const unsigned char *level_info(const ptx *p, uint32_t level)
{
    return p->bytes + 104 + p->faceinfosize + p->constdatasize + 16 * level;
}

static int face_adj(const ptx *p, uint32_t face, int edge)
{
    return (int32_t)rd32(p->faceinfo + 20 * face + 4 + 4 * edge);
}

static int face_adjedge(const ptx *p, uint32_t face, int edge)
{
    return (p->faceinfo[20 * face + 2] >> (2 * edge)) & 3;
}

static int export_bake(const char *bake, const char *scene, const char *out)
{
    pb_export_ptex_options o;
    memset(&o, 0, sizeof o);
    o.scene_path = scene;
    pb_error err;
    if (pb_export_ptex(bake, out, &o, NULL, &err) != PB_OK) {
        char buf[2048];
        fprintf(stderr, "export: %s\n", pb_error_format(&err, buf, sizeof buf));
        return 0;
    }
    return 1;
}

/* The holes scene baked with `data`, exported into dir/ptex. */
static int make_holes(const char *dir, pb_texture_data data)
{
    pb_scene *scene = bf_read_holes_scene(dir);
    pb_bake_options o;
    memset(&o, 0, sizeof o);
    o.data = data;
    char bake[512], out[512];
    snprintf(bake, sizeof bake, "%s/bake", dir);
    snprintf(out, sizeof out, "%s/ptex", dir);
    int ok = scene && bf_bake(scene, &o, bake, NULL) && export_bake(bake, scene->path, out);
    pb_scene_destroy(scene);
    return ok;
}

/* The two-view grid (K up to max_res) baked with `data`. */
static int make_grid(const char *dir, pb_texture_data data, int n, uint32_t close, int max_res)
{
    pb_scene *scene = pt_read_scene_file(bf_write_scene(dir, n, 128, close, 0.0, max_res));
    pb_bake_options o;
    memset(&o, 0, sizeof o);
    o.data = data;
    o.thread_count = 2;
    char bake[512], out[512];
    snprintf(bake, sizeof bake, "%s/bake", dir);
    snprintf(out, sizeof out, "%s/ptex", dir);
    int ok = scene && bf_bake(scene, &o, bake, NULL) && export_bake(bake, scene->path, out);
    pb_scene_destroy(scene);
    return ok;
}

/* The holes scene baked with `data` into a new temporary directory
 * (*out_dir), exported, and its Cs.ptx read into *p; 0 (a failed check
 * printed) when any step fails. */
static int exported_holes(pb_texture_data data, const char **out_dir, ptx *p)
{
    const char *dir = pt_temp_dir();
    char path[512];
    snprintf(path, sizeof path, "%s/ptex/m/Cs.ptx", dir);
    if (out_dir)
        *out_dir = dir;
    memset(p, 0, sizeof *p);
    int ok = make_holes(dir, data) && ptx_read(path, p);
    PB_CHECK(ok);
    return ok;
}

/* A 2 x 2 grid painted one flat colour by one view that sees all of it:
 * faces of K > 0 whose every level holds one value. */
static int make_uniform(const char *dir)
{
    const double zero[3] = {0, 0, 0};
    static const float colour[3] = {0.25f, 0.5f, 0.75f};
    pt_write_grid_obj(dir, "grid.obj", 2, 1.0, 0.0, zero);
    pt_write_image(dir, "flat.png", 64, 64, 3, pt_const_fn, colour, 1);
    pb_scene *scene = pt_read_scene_file(pt_write_scene_json(
        dir, "{\"paintbake\": 1, \"variables\": [{\"name\": \"Cs\", \"channels\": 3}],"
             " \"subdivs\": [{\"name\": \"grid\", \"mesh\": \"grid.obj\", \"poses\": [{\"name\": "
             "\"ref\", \"views\": [{\"name\": \"f\", \"camera\": {\"eye\": [0,0,5], "
             "\"look_at\": [0,0,0], \"fov_y_deg\": 30}, \"paint\": {\"Cs\": \"flat.png\"}}]}]}],"
             " \"options\": {\"max_resolution\": 16}}"));
    char bake[512], out[512];
    snprintf(bake, sizeof bake, "%s/bake", dir);
    snprintf(out, sizeof out, "%s/ptex", dir);
    int ok = scene && bf_bake(scene, NULL, bake, NULL) && export_bake(bake, scene->path, out);
    pb_scene_destroy(scene);
    return ok;
}

static pb_sampler *open_bake(const char *dir)
{
    char bake[512];
    snprintf(bake, sizeof bake, "%s/bake", dir);
    pb_sampler *s = NULL;
    pb_error err;
    return pb_sampler_open(bake, NULL, &s, &err) == PB_OK ? s : NULL;
}

PB_TEST(layout_and_faces)
{
    const char *dir;
    ptx p;
    int ok = exported_holes(PB_TEXTURE_HALF, &dir, &p);
    pb_sampler *s = ok ? open_bake(dir) : NULL;
    PB_CHECK(s != NULL);
    if (!s) {
        ptx_free(&p);
        pb_sampler_close(s);
        return;
    }
    PB_CHECK(p.nfaces == 14); /* 2 triangles x 3 sub-quads + 8 quads */
    PB_CHECK(p.datatype == 2 && p.nchannels == 4 && p.alphachan == 3);
    uint32_t max_k = 0;
    for (uint32_t f = 0; f < p.nfaces; f++) {
        pb_sampler_quad q;
        pb_error err;
        PB_CHECK(pb_sampler_get_quad(s, 0, f, &q, &err) == PB_OK);
        const unsigned char *fi = p.faceinfo + 20 * f;
        int constant = fi[3] & 1, subface = (fi[3] >> 3) & 1;
        PB_CHECK(subface == (f < 6));
        if (q.k < 0) { /* the hole: constant, 1x1, coverage 0 */
            PB_CHECK(constant && fi[0] == 0 && fi[1] == 0);
            uint16_t cov;
            memcpy(&cov, p.constdata + f * p.pixel + 6, 2);
            PB_CHECK(cov == 0);
        } else {
            PB_CHECK(fi[0] == q.k && fi[1] == q.k);
            if (!constant && (uint32_t)q.k > max_k)
                max_k = (uint32_t)q.k;
        }
    }
    /* reductions down to 2x2: level l holds the faces of K >= l + 1 */
    PB_CHECK(p.nlevels == (max_k > 1 ? max_k : 1));
    for (uint32_t l = 0; l < p.nlevels; l++) {
        uint32_t expect = 0;
        for (uint32_t f = 0; f < p.nfaces; f++)
            expect += l == 0 || (!(p.faceinfo[20 * f + 3] & 1) && p.faceinfo[20 * f] >= l + 1);
        PB_CHECK(rd32(level_info(&p, l) + 12) == expect);
    }
    pb_sampler_close(s);
    ptx_free(&p);
}

/* The holes mesh: vertices 0..15 on a 4 x 4 lattice (index j*4 + i);
 * faces 0 (0 1 5) and 1 (0 5 4) are triangles (ptex 0-2, 3-5), faces 2..9
 * quads (ptex 6..13) in cell order, face 6 (cell 2,1: ptex 10) a hole.
 * Expected by OpenSubdiv's rule (ptex_adjacency.c), worked by hand. */
PB_TEST(adjacency_hand_checked)
{
    ptx p;
    if (!exported_holes(PB_TEXTURE_HALF, NULL, &p)) {
        ptx_free(&p);
        return;
    }
    static const struct {
        uint32_t face;
        int edge, adj, adjedge;
    } expect[] = {
        /* quad face 2 = cell (1,0): vertices 1 2 6 5 */
        {6, 0, -1, 0}, /* 1-2: boundary */
        {6, 1, 7, 3},  /* 2-6: face 3 (2 3 7 6), its edge 3 (6-2) */
        {6, 2, 9, 0},  /* 6-5: face 5 = cell (1,1)... is 5 6 10 9: edge 0 */
        {6, 3, 2, 3},  /* 5-1: triangle 0's edge 1 (1-5): sub-quad (1+1)%3 = 2, edge 3 */
        /* triangle 0 (0 1 5), sub-quad 0 at vertex 0 */
        {0, 0, -1, 0}, /* half of 0-1: boundary */
        {0, 1, 1, 2},  /* to sub-quad 1 */
        {0, 2, 2, 1},  /* to sub-quad 2 */
        {0, 3, 3, 0},  /* half of 5-0: triangle 1 (0 5 4) edge 0, sub-quad 0, its edge 0 */
        /* triangle 0, sub-quad 1 at vertex 1: edge 0 is half of 1-5 */
        {1, 0, 6, 3},  /* quad face 2 (1 2 6 5) has 5-1 as edge 3 */
        {1, 3, -1, 0}, /* half of 0-1: boundary */
        /* triangle 1 (0 5 4), sub-quad 0 at vertex 0: edge 3 is half of 4-0 */
        {3, 3, -1, 0},
        {3, 0, 0, 3}, /* half of 0-5: triangle 0's edge 2 (5-0), sub-quad (2+1)%3 = 0, edge 3 */
    };
    for (size_t i = 0; i < sizeof expect / sizeof expect[0]; i++) {
        int adj = face_adj(&p, expect[i].face, expect[i].edge);
        int ae = face_adjedge(&p, expect[i].face, expect[i].edge);
        if (adj != expect[i].adj || ae != expect[i].adjedge) {
            fprintf(stderr, "ptex face %u edge %d: adjacent %d edge %d, expected %d edge %d\n",
                    expect[i].face, expect[i].edge, adj, ae, expect[i].adj, expect[i].adjedge);
            PB_CHECK(0);
        }
    }
    /* every link is symmetric: my neighbour's edge points back at me */
    for (uint32_t f = 0; f < p.nfaces; f++)
        for (int e = 0; e < 4; e++) {
            int a = face_adj(&p, f, e), ae = face_adjedge(&p, f, e);
            int back_is_me =
                a < 0 || face_adj(&p, (uint32_t)a, ae) == (int)f ||
                /* a quad's edge spans two sub-quads: it names the first */
                ((p.faceinfo[20 * (uint32_t)a + 3] & 8) != (p.faceinfo[20 * f + 3] & 8));
            PB_CHECK(back_is_me);
        }
    ptx_free(&p);
}

/* Level 0 of every non-constant untiled face decoded (planar channels,
 * zlib) and compared with the bake's stored level K. */
PB_TEST(level0_texels_equal_bake)
{
    const char *dir;
    ptx p;
    int ok = exported_holes(PB_TEXTURE_FLOAT, &dir, &p);
    pb_sampler *s = ok ? open_bake(dir) : NULL;
    if (!s) {
        PB_CHECK(0);
        ptx_free(&p);
        pb_sampler_close(s);
        return;
    }
    const unsigned char *l0 = level_info(&p, p.nlevels);
    uint32_t hsize = rd32(level_info(&p, 0) + 8);
    uint32_t *fdh = (uint32_t *)inflate_all(l0, hsize, (size_t)p.nfaces * 4);
    PB_CHECK(fdh != NULL);
    const unsigned char *block = l0 + hsize;
    size_t checked = 0;
    for (uint32_t f = 0; fdh && f < p.nfaces; f++) {
        uint32_t size = fdh[f] & 0x3fffffffu, enc = fdh[f] >> 30;
        pb_sampler_quad q;
        pb_error err;
        PB_CHECK(pb_sampler_get_quad(s, 0, f, &q, &err) == PB_OK);
        if (!(p.faceinfo[20 * f + 3] & 1)) {
            PB_CHECK(enc == 1); /* zipped float */
            uint32_t n = 1u << q.k;
            float *planar = (float *)inflate_all(block, size, (size_t)n * n * 16);
            float *grid = malloc((size_t)n * n * 16);
            PB_CHECK(planar && grid &&
                     pb_sampler_grid(s, 0, f, n, PB_SAMPLE_CENTERS, 0, grid, &err) == PB_OK);
            for (size_t t = 0; planar && grid && t < (size_t)n * n; t++)
                for (int c = 0; c < 4; c++)
                    if (memcmp(&planar[(size_t)c * n * n + t], &grid[t * 4 + c], 4) != 0) {
                        PB_CHECK(0);
                        c = 4;
                        t = (size_t)n * n;
                    }
            checked += planar != NULL;
            free(planar);
            free(grid);
        }
        block += size;
    }
    PB_CHECK(checked > 0);
    free(fdh);
    pb_sampler_close(s);
    ptx_free(&p);
}

static void check_type(pb_texture_data data, uint32_t ptex_type)
{
    ptx p;
    if (exported_holes(data, NULL, &p))
        PB_CHECK(p.datatype == ptex_type);
    ptx_free(&p);
}

PB_TEST(data_uint8)
{
    check_type(PB_TEXTURE_UINT8, 0);
}

PB_TEST(data_uint16)
{
    check_type(PB_TEXTURE_UINT16, 1);
}

PB_TEST(data_float)
{
    check_type(PB_TEXTURE_FLOAT, 3);
}

/* A face over 128 KiB a level is tiled (encoding 3) with ~64 KiB tiles. */
PB_TEST(large_faces_tiled)
{
    const char *dir = pt_temp_dir();
    PB_CHECK(make_grid(dir, PB_TEXTURE_HALF, 2, 512, 128));
    char path[512];
    snprintf(path, sizeof path, "%s/ptex/grid/Cs.ptx", dir);
    ptx p;
    if (!ptx_read(path, &p)) {
        PB_CHECK(0);
        ptx_free(&p);
        return;
    }
    uint32_t hsize = rd32(level_info(&p, 0) + 8);
    uint32_t *fdh = (uint32_t *)inflate_all(level_info(&p, p.nlevels), hsize, p.nfaces * 4);
    int tiled = 0;
    for (uint32_t f = 0; fdh && f < p.nfaces; f++) {
        int big = p.faceinfo[20 * f] == 7 && !(p.faceinfo[20 * f + 3] & 1);
        PB_CHECK((fdh[f] >> 30 == 3) == big); /* 128^2 x 8 bytes = 2 tiles; 64^2 is one block */
        tiled += big;
    }
    PB_CHECK(tiled > 0);
    free(fdh);
    ptx_free(&p);
}

/* A face whose levels all hold one value is a constant face: no blocks,
 * its value (the bake's) in the constant data. */
PB_TEST(uniform_faces_constant)
{
    const char *dir = pt_temp_dir();
    PB_CHECK(make_uniform(dir));
    char path[512];
    snprintf(path, sizeof path, "%s/ptex/grid/Cs.ptx", dir);
    ptx p;
    pb_sampler *s = open_bake(dir);
    if (!ptx_read(path, &p) || !s) {
        PB_CHECK(0);
        ptx_free(&p);
        pb_sampler_close(s);
        return;
    }
    int constant_k = 0;
    for (uint32_t f = 0; f < p.nfaces; f++) {
        pb_sampler_quad q;
        pb_error err;
        float px[4];
        PB_CHECK(pb_sampler_get_quad(s, 0, f, &q, &err) == PB_OK);
        PB_CHECK(pb_sampler_grid(s, 0, f, 1, PB_SAMPLE_CENTERS, 0, px, &err) == PB_OK);
        uint16_t h[4];
        memcpy(h, p.constdata + f * p.pixel, 8);
        for (int c = 0; c < 4; c++) /* the half bits of the bake's 1x1 level */
            PB_CHECK(fabsf(px[c] - (float)ldexp((h[c] & 0x3ff) | 0x400,
                                                ((h[c] >> 10) & 31) - 25)) == 0.0f ||
                     h[c] == 0);
        constant_k += (p.faceinfo[20 * f + 3] & 1) && q.k > 0;
    }
    PB_CHECK(constant_k > 0);
    pb_sampler_close(s);
    ptx_free(&p);
}

static int count_entries(const char *dir, int *dot_files)
{
    DIR *d = opendir(dir);
    int n = 0;
    *dot_files = 0;
    struct dirent *e;
    while (d && (e = readdir(d)) != NULL) {
        if (strcmp(e->d_name, ".") == 0 || strcmp(e->d_name, "..") == 0)
            continue;
        n++;
        *dot_files += e->d_name[0] == '.';
    }
    if (d)
        closedir(d);
    return n;
}

PB_TEST(no_temporaries_left)
{
    const char *dir = pt_temp_dir();
    PB_CHECK(make_holes(dir, PB_TEXTURE_HALF));
    char sub[512];
    snprintf(sub, sizeof sub, "%s/ptex/m", dir);
    int dots;
    PB_CHECK(count_entries(sub, &dots) == 1 && dots == 0);
}

/* An export that fails (cancelled at its first face) removes its
 * temporary and leaves the earlier file byte for byte. */
PB_TEST(failed_export_keeps_old_file)
{
    const char *dir;
    ptx before;
    if (!exported_holes(PB_TEXTURE_HALF, &dir, &before)) {
        ptx_free(&before);
        return;
    }
    char bake[512], out[512], sub[512], path[512];
    snprintf(bake, sizeof bake, "%s/bake", dir);
    snprintf(out, sizeof out, "%s/ptex", dir);
    snprintf(sub, sizeof sub, "%s/ptex/m", dir);
    snprintf(path, sizeof path, "%s/ptex/m/Cs.ptx", dir);
    static volatile sig_atomic_t stop = 1;
    pb_export_ptex_options o;
    memset(&o, 0, sizeof o);
    char scene[512];
    snprintf(scene, sizeof scene, "%s/scene.json", dir);
    o.scene_path = scene;
    o.abort_flag = &stop;
    pb_error err;
    PB_CHECK(pb_export_ptex(bake, out, &o, NULL, &err) == PB_ERR_CANCELLED);
    size_t size = 0;
    char *after = pt_read_file(path, &size);
    PB_CHECK(after && size == before.size && memcmp(after, before.bytes, size) == 0);
    int dots;
    PB_CHECK(count_entries(sub, &dots) == 1 && dots == 0);
    free(after);
    ptx_free(&before);
}

PB_TEST(vertices_bake_refused)
{
    const char *dir = pt_temp_dir();
    pb_scene *scene = bf_read_holes_scene(dir);
    pb_bake_options o;
    memset(&o, 0, sizeof o);
    o.sample = PB_SAMPLE_VERTICES;
    char bake[512], out[512];
    snprintf(bake, sizeof bake, "%s/bake", dir);
    snprintf(out, sizeof out, "%s/ptex", dir);
    PB_CHECK(scene && bf_bake(scene, &o, bake, NULL));
    pb_error err;
    PB_CHECK(pb_export_ptex(bake, out, NULL, NULL, &err) == PB_ERR_UNSUPPORTED);
    PB_CHECK_STR_CONTAINS(err.message, "cell-centred");
    struct stat st;
    PB_CHECK(stat(out, &st) != 0); /* nothing written */
    pb_scene_destroy(scene);
}

PB_TEST(other_scene_refused)
{
    const char *dir = pt_temp_dir(), *other = pt_temp_dir();
    PB_CHECK(make_holes(dir, PB_TEXTURE_HALF));
    /* a scene with a subdiv of the same name and another mesh */
    const double zero[3] = {0, 0, 0};
    pt_write_grid_obj(other, "mesh.obj", 3, 1.0, 0.0, zero);
    pt_write_image(other, "a.png", 16, 16, 3, bf_paint_r, NULL, 1);
    const char *scene = pt_write_scene_json(
        other, "{\"paintbake\": 1, \"variables\": [{\"name\": \"Cs\", \"channels\": 3}],"
               " \"subdivs\": [{\"name\": \"m\", \"mesh\": \"mesh.obj\", \"poses\": [{\"name\": "
               "\"ref\", \"views\": [{\"name\": \"f\", \"camera\": {\"eye\": [0,0,5], "
               "\"look_at\": [0,0,0], \"fov_y_deg\": 30}, \"paint\": {\"Cs\": \"a.png\"}}]}]}]}");
    char bake[512], out[512];
    snprintf(bake, sizeof bake, "%s/bake", dir);
    snprintf(out, sizeof out, "%s/ptex2", dir);
    pb_export_ptex_options o;
    memset(&o, 0, sizeof o);
    o.scene_path = scene;
    pb_error err;
    PB_CHECK(pb_export_ptex(bake, out, &o, NULL, &err) == PB_ERR_INVALID_INPUT);
    PB_CHECK_STR_CONTAINS(err.message, "--scene");
}

PB_TEST(cli_export)
{
    const char *dir = pt_temp_dir();
    pb_scene *scene = bf_read_holes_scene(dir);
    char bake[512], cmd[2048];
    snprintf(bake, sizeof bake, "%s/bake", dir);
    PB_CHECK(scene && bf_bake(scene, NULL, bake, NULL));
    snprintf(cmd, sizeof cmd, "'%s' export ptex '%s' -o '%s/out' --scene '%s' --quiet > '%s/log'",
             PB_CLI_PATH, bake, dir, scene->path, dir);
    PB_CHECK(system(cmd) == 0);
    char log[512];
    snprintf(log, sizeof log, "%s/log", dir);
    char *text = pt_read_file(log, NULL);
    PB_CHECK(text != NULL);
    if (text)
        PB_CHECK_STR_CONTAINS(text, "exported 14 faces");
    free(text);
    snprintf(cmd, sizeof cmd, "'%s' export ptex '%s' 2>/dev/null", PB_CLI_PATH, bake);
    int status = system(cmd);
    PB_CHECK(WIFEXITED(status) && WEXITSTATUS(status) == 2); /* no -o */
    snprintf(cmd, sizeof cmd, "'%s' export png '%s' -o x 2>/dev/null", PB_CLI_PATH, bake);
    status = system(cmd);
    PB_CHECK(WIFEXITED(status) && WEXITSTATUS(status) == 2);
    pb_scene_destroy(scene);
}

static int make_variant(const char *variant, const char *dir)
{
    if (strcmp(variant, "holes_half") == 0)
        return make_holes(dir, PB_TEXTURE_HALF);
    if (strcmp(variant, "holes_uint8") == 0)
        return make_holes(dir, PB_TEXTURE_UINT8);
    if (strcmp(variant, "holes_uint16") == 0)
        return make_holes(dir, PB_TEXTURE_UINT16);
    if (strcmp(variant, "grid_float") == 0)
        return make_grid(dir, PB_TEXTURE_FLOAT, 3, 256, 32);
    if (strcmp(variant, "grid_uniform") == 0)
        return make_uniform(dir);
    if (strcmp(variant, "grid_tiled") == 0)
        return make_grid(dir, PB_TEXTURE_HALF, 2, 512, 128);
    fprintf(stderr, "unknown variant '%s'\n", variant);
    return 0;
}

int main(int argc, char **argv)
{
    (void)bf_check_values; /* the shared fixture's, for the bake tests */
    if (argc == 4 && strcmp(argv[1], "make") == 0) {
        mkdir(argv[3], 0777);
        return make_variant(argv[2], argv[3]) ? 0 : 1;
    }
    return pb_test_main(argc, argv);
}
