/* Resource limits: a file whose header or counts claim absurd
 * sizes gets an error before anything that size is allocated.  ctest runs
 * every case under `ulimit -v` (2 GiB) in the plain build, so an allocation
 * taken from an unchecked header would fail or be killed there; in the ASan
 * build (where ulimit -v cannot be used) ASan's allocator aborts on any
 * request over its own limit instead.
 *
 * Each case writes its file with tests/errors/hostile.c (or a sparse file
 * with ftruncate, which costs no disk) into a scratch directory, reads it
 * with the library and checks the code and the message. */
#define _POSIX_C_SOURCE 200809L
#include "hostile.h"
#include "test_util.h"

#include <paintbake/image.h>
#include <paintbake/mesh.h>
#include <paintbake/scene.h>

#include <fcntl.h>
#include <sys/resource.h>
#include <unistd.h>

/* Peak resident memory of this process so far, in MiB. */
static long peak_rss_mib(void)
{
    struct rusage u;
    getrusage(RUSAGE_SELF, &u);
    return u.ru_maxrss / 1024;
}

static char g_dir[256];
static char g_path[512];

static const char *scratch(const char *name)
{
    if (!g_dir[0]) {
        const char *tmp = getenv("TMPDIR");
        snprintf(g_dir, sizeof g_dir, "%s/pb-limits.XXXXXX", tmp && *tmp ? tmp : "/tmp");
        if (!mkdtemp(g_dir)) {
            perror("mkdtemp");
            exit(1);
        }
    }
    snprintf(g_path, sizeof g_path, "%s/%s", g_dir, name);
    return g_path;
}

static void cleanup(void)
{
    if (g_dir[0]) {
        static const char *const names[] = {"a.png", "a.tif", "a.exr", "a.obj", "a.json"};
        char p[600];
        for (size_t i = 0; i < sizeof names / sizeof names[0]; i++) {
            snprintf(p, sizeof p, "%s/%s", g_dir, names[i]);
            unlink(p);
        }
        rmdir(g_dir);
    }
}

/* Reads an image and expects failure `code` with a message containing `text`. */
static void expect_image_error(const char *path, pb_result code, const char *text)
{
    pb_image *img = (pb_image *)1;
    pb_error err;
    pb_result r = pb_image_read(path, NULL, &img, &err);
    if (r != code)
        fprintf(stderr, "got %s: %s\n", pb_result_string(r), r ? err.message : "");
    PB_CHECK(r == code);
    PB_CHECK(img == NULL);
    if (r != PB_OK)
        PB_CHECK_STR_CONTAINS(err.message, text);
    pb_image_destroy(r == PB_OK ? img : NULL);
}

PB_TEST(png_2p31_square)
{
    const char *p = scratch("a.png");
    PB_CHECK(pb_hostile_png(p, 0x7fffffffu, 0x7fffffffu) == 0);
    expect_image_error(p, PB_ERR_LIMIT, "");
}

PB_TEST(png_one_pixel_over_limit)
{
    /* 2^14 x (2^14 + 1) is one row over the default 2^28 pixels. */
    const char *p = scratch("a.png");
    PB_CHECK(pb_hostile_png(p, 16384, 16385) == 0);
    expect_image_error(p, PB_ERR_LIMIT, "");
}

PB_TEST(png_limit_option)
{
    /* The caller's limit is honoured: 64 x 64 over max_pixels 1000. */
    const char *p = scratch("a.png");
    PB_CHECK(pb_hostile_png(p, 64, 64) == 0);
    pb_image_read_options o = {0};
    o.max_pixels = 1000;
    pb_image *img = NULL;
    pb_error err;
    PB_CHECK(pb_image_read(p, &o, &img, &err) == PB_ERR_LIMIT);
    PB_CHECK(img == NULL);
}

PB_TEST(png_text_chunk_claims_600mib)
{
    /* Found by fuzz_image (a timeout: a 336-byte PNG whose tEXt chunk claims
     * 1.8 GB made pb_image_read allocate and clear 1.8 GB for a minute).  A
     * size claimed by an ancillary chunk must not become an allocation:
     * the read fails (the chunk is truncated) without the peak resident
     * memory growing by anything like 600 MiB.  600 MiB, not more, so the
     * allocation fits under the 2 GiB ulimit and would show in the RSS. */
    const char *p = scratch("a.png");
    PB_CHECK(pb_hostile_png_text(p, 600u << 20) == 0);
    long before = peak_rss_mib();
    pb_image *img = NULL;
    pb_error err;
    PB_CHECK(pb_image_read(p, NULL, &img, &err) != PB_OK);
    PB_CHECK(img == NULL);
    long grown = peak_rss_mib() - before;
    if (grown >= 64)
        fprintf(stderr, "peak RSS grew by %ld MiB reading a 57-byte PNG\n", grown);
    PB_CHECK(grown < 64);
}

PB_TEST(tiff_2p31_square)
{
    const char *p = scratch("a.tif");
    PB_CHECK(pb_hostile_tiff(p, 0x80000000u, 0x80000000u) == 0);
    expect_image_error(p, PB_ERR_LIMIT, "");
}

PB_TEST(tiff_2p32_wide)
{
    const char *p = scratch("a.tif");
    PB_CHECK(pb_hostile_tiff(p, 0xffffffffu, 1) == 0);
    expect_image_error(p, PB_ERR_LIMIT, "");
}

PB_TEST(exr_2p31_square)
{
    const char *p = scratch("a.exr");
    PB_CHECK(pb_hostile_exr(p, 0, 0, 0x7ffffffe, 0x7ffffffe) == 0);
    pb_image *img = NULL;
    pb_error err;
    pb_result r = pb_image_read(p, NULL, &img, &err);
    /* OpenEXRCore may reject the window itself (parse) before our limit
     * check does; either is an error without the allocation. */
    PB_CHECK(r == PB_ERR_LIMIT || r == PB_ERR_PARSE);
    PB_CHECK(img == NULL);
}

PB_TEST(exr_window_overflows_int32)
{
    const char *p = scratch("a.exr");
    PB_CHECK(pb_hostile_exr(p, INT32_MIN + 1, 0, INT32_MAX - 1, 0) == 0);
    pb_image *img = NULL;
    pb_error err;
    pb_result r = pb_image_read(p, NULL, &img, &err);
    PB_CHECK(r == PB_ERR_LIMIT || r == PB_ERR_PARSE);
    PB_CHECK(img == NULL);
}

static pb_result parse_obj(const char *text, pb_error *err)
{
    pb_mesh *m = NULL;
    pb_result r = pb_mesh_parse_obj(text, strlen(text), "a.obj", NULL, &m, err);
    PB_CHECK((r == PB_OK) == (m != NULL));
    pb_mesh_destroy(m);
    return r;
}

PB_TEST(obj_face_index_2p40)
{
    pb_error err;
    pb_result r = parse_obj("v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 1099511627776\n", &err);
    PB_CHECK(r == PB_ERR_INVALID_INPUT || r == PB_ERR_LIMIT || r == PB_ERR_PARSE);
    PB_CHECK(err.line == 4);
}

PB_TEST(obj_negative_index_2p40)
{
    pb_error err;
    pb_result r = parse_obj("v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 -1099511627776\n", &err);
    PB_CHECK(r != PB_OK);
    PB_CHECK(err.line == 4);
}

PB_TEST(obj_tag_claims_2p32_ints)
{
    /* A tag announcing 4 billion ints must not reserve room for them. */
    pb_error err;
    pb_result r = parse_obj("v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 3\n"
                            "t crease 4294967294/1/0 0 1 1.0\n",
                            &err);
    PB_CHECK(r == PB_ERR_PARSE || r == PB_ERR_LIMIT);
    PB_CHECK(err.line == 5);
}

PB_TEST(obj_tag_claims_2p62_floats)
{
    pb_error err;
    pb_result r = parse_obj("v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 3\n"
                            "t corner 1/4611686018427387904/0 0 1.0\n",
                            &err);
    PB_CHECK(r == PB_ERR_PARSE || r == PB_ERR_LIMIT);
    PB_CHECK(err.line == 5);
}

PB_TEST(obj_vertex_limit)
{
    pb_mesh_read_options o = {0};
    o.limits.max_vertices = 2;
    pb_mesh *m = NULL;
    pb_error err;
    const char *text = "v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 3\n";
    PB_CHECK(pb_mesh_parse_obj(text, strlen(text), "a.obj", &o, &m, &err) == PB_ERR_LIMIT);
    PB_CHECK(m == NULL);
    PB_CHECK(err.line == 3);
}

/* A sparse file of `bytes` (no disk used). */
static const char *sparse(const char *name, off_t bytes, const char *head)
{
    const char *p = scratch(name);
    int fd = open(p, O_WRONLY | O_CREAT | O_TRUNC, 0644);
    PB_CHECK(fd >= 0);
    if (fd >= 0) {
        PB_CHECK(write(fd, head, strlen(head)) == (ssize_t)strlen(head));
        PB_CHECK(ftruncate(fd, bytes) == 0);
        close(fd);
    }
    return p;
}

PB_TEST(obj_file_3gib)
{
    /* Over the 2^31-byte default: refused from its size, never read in. */
    const char *p = sparse("a.obj", (off_t)3 << 30, "v 0 0 0\n");
    pb_mesh *m = NULL;
    pb_error err;
    PB_CHECK(pb_mesh_read_obj(p, NULL, &m, &err) == PB_ERR_LIMIT);
    PB_CHECK(m == NULL);
    PB_CHECK_STR_CONTAINS(err.message, "too large");
}

PB_TEST(scene_file_100mib)
{
    const char *p = sparse("a.json", (off_t)100 << 20, "{\"paintbake\": 1, ");
    pb_scene *s = NULL;
    pb_error err;
    PB_CHECK(pb_scene_read(p, NULL, &s, &err) == PB_ERR_LIMIT);
    PB_CHECK(s == NULL);
}

PB_TEST(scene_300k_names_duplicate_check)
{
    /* Each name was compared with every earlier one: 300,000 views or
     * variables took minutes.  Hashed, this case takes a fraction of a
     * second; ctest's TIMEOUT (tests/errors/CMakeLists.txt) fails the
     * quadratic check. */
    enum { COUNT = 300000 };
    const char *p = scratch("a.json");
    FILE *f = fopen(p, "wb");
    PB_CHECK(f != NULL);
    if (!f)
        return;
    fputs("{\"paintbake\": 1, \"variables\": [", f);
    for (int i = 0; i < COUNT; i++)
        fprintf(f, "{\"name\": \"v%d\", \"channels\": 1},", i);
    fputs("{\"name\": \"v7\", \"channels\": 1}], \"subdivs\": []}", f);
    fclose(f);
    pb_scene *s = NULL;
    pb_error err;
    PB_CHECK(pb_scene_read(p, NULL, &s, &err) == PB_ERR_INVALID_INPUT);
    PB_CHECK_STR_CONTAINS(err.message, "duplicate variable name 'v7'");
    PB_CHECK_STR_CONTAINS(err.message, "also variables[7]");
    PB_CHECK(s == NULL);
}

PB_TEST(scene_deep_nesting)
{
    /* 100000 nested arrays: cJSON's nesting limit, not the stack, stops it. */
    const char *p = scratch("a.json");
    FILE *f = fopen(p, "wb");
    PB_CHECK(f != NULL);
    if (!f)
        return;
    fputs("{\"paintbake\": 1, \"variables\": ", f);
    for (int i = 0; i < 100000; i++)
        fputc('[', f);
    for (int i = 0; i < 100000; i++)
        fputc(']', f);
    fputs("}", f);
    fclose(f);
    pb_scene *s = NULL;
    pb_error err;
    PB_CHECK(pb_scene_read(p, NULL, &s, &err) == PB_ERR_PARSE);
    PB_CHECK(s == NULL);
}

PB_TEST(mip_sample_huge_footprint)
{
    /* A projected derivative near the camera plane can be enormous; the
     * lookup must still be the filtered image (the 1x1 level: its average),
     * not NaN (found by fuzz_image: UBSan "-nan is outside the range of
     * representable values of type 'unsigned int'" in mip.c clamp_index). */
    pb_image *img = NULL;
    pb_error err;
    PB_CHECK(pb_image_create(4, 4, 3, &img, &err) == PB_OK);
    if (!img)
        return;
    for (size_t i = 0; i < 4 * 4 * 3; i++)
        img->pixels[i] = 0.5f;
    pb_mip_pyramid *mip = NULL;
    PB_CHECK(pb_mip_create(img, NULL, &mip, &err) == PB_OK);
    pb_image_destroy(img);
    if (!mip)
        return;
    const double huge[2] = {1e300, 0.0}, other[2] = {-2.0, 9.0}, both[2] = {1e160, 1e160};
    float out[3] = {0, 0, 0};
    pb_mip_sample(mip, 1.0, 1.0, huge, other, out);
    for (int c = 0; c < 3; c++)
        PB_CHECK_NEAR(out[c], 0.5, 1e-6);
    pb_mip_sample(mip, 1.0, 1.0, both, both, out);
    for (int c = 0; c < 3; c++)
        PB_CHECK_NEAR(out[c], 0.5, 1e-6);
    pb_mip_destroy(mip);
}

int main(int argc, char **argv)
{
    int r = pb_test_main(argc, argv);
    cleanup();
    return r;
}
