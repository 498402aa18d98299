// OpenImageIO reads the texture files we write (docs/texture-files.md, "the
// acceptance test for every file we write").  For every format x data type
// x channel count: write a mipmap with pb_texture_write, then
//  - ImageInput reads every level back equal to the values written (the
//    reference quantisation below for the levels we supplied; for OpenEXR
//    levels the writer filtered, equal to what pb_texture_read_level gives);
//  - a TextureSystem with accept_unmipped=0 and accept_untiled=0 (so a file
//    OpenImageIO does not take as a tiled mipmap fails) returns our texels
//    at every texel centre of levels 0..k with a one-texel footprint, both
//    with closest-texel and with bilinear interpolation.
// And the subimage layout: ImageInput sees N subimages of the right sizes
// and values.
//
//   oiio_texture mipmaps|tiny|subimages DIR
#include "paintbake/texture.h"

#include <OpenImageIO/imageio.h>
#include <OpenImageIO/texture.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

using namespace OIIO;

static int failures = 0;

#define CHECK(cond)                                                                                \
    do {                                                                                           \
        if (!(cond)) {                                                                             \
            std::fprintf(stderr, "%s:%d: check failed: %s\n", __FILE__, __LINE__, #cond);          \
            failures++;                                                                            \
        }                                                                                          \
    } while (0)

static float ref_half(float v)
{
    if (v == 0.0f)
        return v;
    double a = std::fabs((double)v), ulp;
    int e;
    std::frexp(a, &e);
    ulp = e - 1 >= -14 ? std::ldexp(1.0, e - 11) : std::ldexp(1.0, -24);
    double r = std::rint(a / ulp) * ulp;
    return (float)(v < 0 ? -r : r);
}

static float ref_value(float v, pb_texture_data data)
{
    double c = v < 0 ? 0 : v > 1 ? 1 : v;
    switch (data) {
    case PB_TEXTURE_HALF:
        return ref_half(v);
    case PB_TEXTURE_FLOAT:
        return v;
    case PB_TEXTURE_UINT8:
        return (float)(std::lround(c * 255.0) / 255.0);
    case PB_TEXTURE_UINT16:
        return (float)(std::lround(c * 65535.0) / 65535.0);
    }
    return NAN;
}

// OpenImageIO turns integer codes into floats by multiplying with 1/max,
// which can differ from code/max by an ulp: integers are compared by code
// (a quarter step apart at most), floats exactly.
static double code_tolerance(pb_texture_data data)
{
    return data == PB_TEXTURE_UINT8    ? 0.25 / 255.0
           : data == PB_TEXTURE_UINT16 ? 0.25 / 65535.0
                                       : 0.0;
}

static std::vector<float> make_level(uint32_t w, uint32_t h, uint32_t nc, uint32_t seed,
                                     pb_texture_data data)
{
    std::vector<float> p((size_t)w * h * nc);
    uint32_t x = seed * 2654435761u + 977u;
    for (float &v : p) {
        x = x * 1664525u + 1013904223u;
        double u = (x >> 8) / 16777216.0;
        v = data == PB_TEXTURE_UINT8 || data == PB_TEXTURE_UINT16 ? (float)u
                                                                  : (float)((u - 0.4) * 8.0);
    }
    return p;
}

static const char *data_name(pb_texture_data d)
{
    static const char *const names[] = {"half", "float", "uint8", "uint16"};
    return names[d];
}

// OIIO's channel index for each of ours: by name for OpenEXR (OpenImageIO
// reorders EXR channels), by position for TIFF (which stores no names).
static std::vector<int> channel_map(const ImageSpec &spec, pb_texture_format format,
                                    const char *const *names, uint32_t nc)
{
    std::vector<int> map(nc, -1);
    for (uint32_t c = 0; c < nc; c++) {
        if (format == PB_TEXTURE_TIFF) {
            map[c] = (int)c;
            continue;
        }
        for (int i = 0; i < spec.nchannels; i++)
            if (spec.channelnames[(size_t)i] == names[c])
                map[c] = i;
    }
    return map;
}

static void mipmap_case(TextureSystem *ts, const std::string &dir, pb_texture_format format,
                        pb_texture_data data, uint32_t nc)
{
    static const char *const names[5][4] = {
        {}, {"Y"}, {"Y", "A"}, {"R", "G", "B"}, {"Cs.r", "Cs.g", "Cs.b", "coverage"}};
    const uint32_t w = 72, h = 40; // 72x40 36x20 18x10 9x5 4x2 2x1 1x1, 16-texel tiles
    const size_t supplied = 4;
    std::vector<std::vector<float>> levels;
    std::vector<const float *> ptrs;
    for (size_t j = 0; j < supplied; j++) {
        pb_texture_size s = pb_texture_level_size(w, h, j);
        levels.push_back(make_level(s.width, s.height, nc, (uint32_t)(j + 10 * nc), data));
    }
    for (auto &l : levels)
        ptrs.push_back(l.data());
    pb_texture_desc d;
    std::memset(&d, 0, sizeof d);
    d.format = format;
    d.data = data;
    d.channel_count = nc;
    d.channel_names = names[nc];
    d.tile_width = d.tile_height = 16;
    d.width = w;
    d.height = h;
    d.level_count = supplied;
    std::string path = dir + "/oiio_" + data_name(data) + "_" + std::to_string(nc) +
                       (format == PB_TEXTURE_TIFF ? ".tx" : ".exr");
    pb_error err;
    if (pb_texture_write(path.c_str(), &d, ptrs.data(), &err) != PB_OK) {
        char buf[2048];
        std::fprintf(stderr, "write %s: %s\n", path.c_str(),
                     pb_error_format(&err, buf, sizeof buf));
        failures++;
        return;
    }
    size_t file_levels = format == PB_TEXTURE_EXR ? pb_texture_full_level_count(w, h) : supplied;
    int before = failures;

    // ImageInput: every level.
    auto in = ImageInput::open(path);
    CHECK(in != nullptr);
    if (!in) {
        std::fprintf(stderr, "  %s\n", OIIO::geterror().c_str());
        return;
    }
    pb_texture *t = nullptr;
    CHECK(pb_texture_open(path.c_str(), nullptr, &t, &err) == PB_OK);
    ImageSpec spec;
    size_t mips = 0;
    while (in->seek_subimage(0, (int)mips, spec))
        mips++;
    CHECK(mips == file_levels);
    CHECK(!in->seek_subimage(1, 0, spec)); // one subimage
    in->seek_subimage(0, 0, spec);
    std::vector<int> map = channel_map(spec, format, names[nc], nc);
    for (uint32_t c = 0; c < nc; c++)
        CHECK(map[c] >= 0);
    for (size_t j = 0; j < mips && j < file_levels; j++) {
        in->seek_subimage(0, (int)j, spec);
        pb_texture_size s = pb_texture_level_size(w, h, j);
        CHECK(spec.width == (int)s.width && spec.height == (int)s.height);
        CHECK(spec.tile_width == 16 && spec.tile_height == 16);
        CHECK(spec.nchannels == (int)nc);
        std::vector<float> got((size_t)spec.width * spec.height * spec.nchannels);
        CHECK(in->read_image(0, (int)j, 0, spec.nchannels, TypeDesc::FLOAT, got.data()));
        std::vector<float> want((size_t)s.width * s.height * nc);
        if (j < supplied) {
            for (size_t i = 0; i < want.size(); i++)
                want[i] = ref_value(levels[j][i], data);
        } else if (t) {
            CHECK(pb_texture_read_level(t, j, want.data(), want.size(), &err) == PB_OK);
        }
        size_t bad = 0;
        for (size_t p = 0; p < (size_t)s.width * s.height; p++)
            for (uint32_t c = 0; c < nc; c++)
                if (!(std::fabs(got[p * nc + (size_t)map[c]] - want[p * nc + c]) <=
                      code_tolerance(data)) &&
                    bad++ < 3)
                    std::fprintf(stderr, "  %s level %zu texel %zu ch %u: oiio %.9g want %.9g\n",
                                 path.c_str(), j, p, c, (double)got[p * nc + (size_t)map[c]],
                                 (double)want[p * nc + c]);
        CHECK(bad == 0);
    }
    pb_texture_close(t);
    in->close();

    // TextureSystem: texel centres, one-texel footprints, levels 0..supplied-1.
    ustring name(path);
    for (int interp = 0; interp < 2; interp++) {
        TextureOpt opt;
        opt.mipmode = TextureOpt::MipModeOneLevel;
        opt.interpmode = interp ? TextureOpt::InterpBilinear : TextureOpt::InterpClosest;
        opt.swrap = opt.twrap = TextureOpt::WrapClamp;
        for (size_t j = 0; j < supplied; j++) {
            pb_texture_size s = pb_texture_level_size(w, h, j);
            size_t bad = 0;
            for (uint32_t y = 0; y < s.height; y++)
                for (uint32_t x = 0; x < s.width; x++) {
                    float result[4] = {0, 0, 0, 0};
                    float ss = (x + 0.5f) / s.width, tt = (y + 0.5f) / s.height;
                    bool ok = ts->texture(name, opt, ss, tt, 1.0f / s.width, 0.0f, 0.0f,
                                          1.0f / s.height, (int)nc, result);
                    if (!ok) {
                        if (bad++ < 1)
                            std::fprintf(stderr, "  %s: %s\n", path.c_str(),
                                         ts->geterror().c_str());
                        continue;
                    }
                    for (uint32_t c = 0; c < nc; c++) {
                        float want = ref_value(levels[j][((size_t)y * s.width + x) * nc + c], data);
                        float v = result[map[c]];
                        // closest: exact; bilinear at a centre: weights 1 and
                        // 0 up to float rounding of s * width.
                        double tol = std::max(code_tolerance(data),
                                              interp ? 1e-5 * (1.0 + std::fabs(want)) : 0.0);
                        if (!(std::fabs(v - want) <= tol) && bad++ < 3)
                            std::fprintf(stderr,
                                         "  %s %s level %zu texel (%u, %u) ch %u: texture %.9g "
                                         "want %.9g\n",
                                         path.c_str(), interp ? "bilinear" : "closest", j, x, y, c,
                                         (double)v, (double)want);
                    }
                }
            CHECK(bad == 0);
        }
    }
    std::fprintf(stderr, "%s %s\n", failures == before ? "ok  " : "FAIL", path.c_str());
}

static void subimage_case(const std::string &dir, pb_texture_format format, pb_texture_data data)
{
    static const pb_texture_size sizes[3] = {{17, 17}, {33, 33}, {65, 65}}; // (2^j+1)^2
    const uint32_t nc = 4;
    std::vector<std::vector<float>> imgs;
    std::vector<const float *> ptrs;
    for (int j = 0; j < 3; j++)
        imgs.push_back(make_level(sizes[j].width, sizes[j].height, nc, (uint32_t)j, data));
    for (auto &l : imgs)
        ptrs.push_back(l.data());
    pb_texture_desc d;
    std::memset(&d, 0, sizeof d);
    d.format = format;
    d.layout = PB_TEXTURE_LAYOUT_SUBIMAGES;
    d.data = data;
    d.channel_count = nc;
    d.level_count = 3;
    d.image_sizes = sizes;
    std::string path =
        dir + "/oiio_sub_" + data_name(data) + (format == PB_TEXTURE_TIFF ? ".tif" : ".exr");
    pb_error err;
    CHECK(pb_texture_write(path.c_str(), &d, ptrs.data(), &err) == PB_OK);
    auto in = ImageInput::open(path);
    CHECK(in != nullptr);
    if (!in)
        return;
    int before = failures;
    static const char *const names[4] = {"R", "G", "B", "A"};
    ImageSpec spec;
    int sub = 0;
    while (in->seek_subimage(sub, 0, spec)) {
        CHECK(sub < 3);
        if (sub >= 3)
            break;
        CHECK(spec.width == (int)sizes[sub].width && spec.height == (int)sizes[sub].height);
        CHECK(!in->seek_subimage(sub, 1, spec)); // no mip levels
        in->seek_subimage(sub, 0, spec);
        std::vector<int> map = channel_map(spec, format, names, nc);
        std::vector<float> got((size_t)spec.width * spec.height * nc);
        CHECK(in->read_image(sub, 0, 0, (int)nc, TypeDesc::FLOAT, got.data()));
        size_t bad = 0;
        for (size_t p = 0; p < (size_t)spec.width * spec.height; p++)
            for (uint32_t c = 0; c < nc; c++)
                bad += !(std::fabs(got[p * nc + (size_t)map[c]] -
                                   ref_value(imgs[(size_t)sub][p * nc + c], data)) <=
                         code_tolerance(data));
        CHECK(bad == 0);
        sub++;
    }
    CHECK(sub == 3);
    // Not a mipmap: a TextureSystem that accepts only mipmaps refuses it.
    TextureSystem *ts = TextureSystem::create(false);
    ts->attribute("accept_unmipped", 0);
    ts->attribute("accept_untiled", 0);
    TextureOpt opt;
    float result[4];
    CHECK(!ts->texture(ustring(path), opt, 0.5f, 0.5f, 0.01f, 0.0f, 0.0f, 0.01f, 4, result));
    CHECK(ts->geterror().find("MIP-mapped") != std::string::npos);
    TextureSystem::destroy(ts);
    std::fprintf(stderr, "%s %s\n", failures == before ? "ok  " : "FAIL", path.c_str());
}

// The OpenEXRCore 3.1.5 ZIP bug (docs/texture-files.md): 2x2 RGB half
// levels whose zlib output is exactly as large as the raw chunk.  These
// low-entropy patterns hit it (test_texture.exr_tiny_levels_zip); OpenImageIO
// must read the 2x2 level of each 8x8 mipmap back exactly.
static void tiny_case(TextureSystem *ts, const std::string &dir)
{
    int before = failures;
    for (int trial = 0; trial < 60; trial++) {
        std::vector<std::vector<float>> levels;
        for (size_t j = 0; j < 4; j++) {
            pb_texture_size s = pb_texture_level_size(8, 8, j);
            levels.push_back(
                make_level(s.width, s.height, 3, (uint32_t)(trial * 4 + (int)j), PB_TEXTURE_HALF));
        }
        uint32_t x = (uint32_t)trial * 2654435761u + 1u;
        int bits = 3 * (trial % 3 + 1);
        for (float &v : levels[2]) {
            x = x * 1664525u + 1013904223u;
            v = (float)((x >> 20) % (1u << bits)) / 8.0f;
        }
        std::vector<const float *> ptrs;
        for (auto &l : levels)
            ptrs.push_back(l.data());
        pb_texture_desc d;
        std::memset(&d, 0, sizeof d);
        d.format = PB_TEXTURE_EXR;
        d.channel_count = 3;
        d.width = d.height = 8;
        d.level_count = 4;
        d.compression = trial & 1 ? PB_TEXTURE_COMPRESSION_ZIPS : PB_TEXTURE_COMPRESSION_ZIP;
        std::string path = dir + "/oiio_tiny_" + std::to_string(trial) + ".exr";
        pb_error err;
        CHECK(pb_texture_write(path.c_str(), &d, ptrs.data(), &err) == PB_OK);
        auto in = ImageInput::open(path);
        CHECK(in != nullptr);
        if (!in)
            continue;
        ImageSpec spec;
        CHECK(in->seek_subimage(0, 2, spec) && spec.width == 2 && spec.height == 2);
        std::vector<float> got(12);
        CHECK(in->read_image(0, 2, 0, 3, TypeDesc::FLOAT, got.data()));
        std::vector<int> map =
            channel_map(spec, PB_TEXTURE_EXR, std::vector<const char *>{"R", "G", "B"}.data(), 3);
        for (int p = 0; p < 4; p++)
            for (int c = 0; c < 3; c++) {
                float want = levels[2][(size_t)(p * 3 + c)];
                CHECK(got[(size_t)(p * 3 + map[(size_t)c])] == want);
                TextureOpt opt;
                opt.mipmode = TextureOpt::MipModeOneLevel;
                opt.interpmode = TextureOpt::InterpClosest;
                float result[3];
                CHECK(ts->texture(ustring(path), opt, ((p % 2) + 0.5f) / 2, ((p / 2) + 0.5f) / 2,
                                  0.5f, 0.0f, 0.0f, 0.5f, 3, result));
                CHECK(result[map[(size_t)c]] == want);
            }
    }
    std::fprintf(stderr, "%s 60 tiny OpenEXR mipmaps\n", failures == before ? "ok  " : "FAIL");
}

int main(int argc, char **argv)
{
    if (argc != 3) {
        std::fprintf(stderr, "usage: oiio_texture mipmaps|tiny|subimages DIR\n");
        return 2;
    }
    std::string what = argv[1], dir = argv[2];
    static const pb_texture_data all[4] = {PB_TEXTURE_HALF, PB_TEXTURE_FLOAT, PB_TEXTURE_UINT8,
                                           PB_TEXTURE_UINT16};
    if (what == "mipmaps") {
        TextureSystem *ts = TextureSystem::create(false);
        ts->attribute("accept_unmipped", 0);
        ts->attribute("accept_untiled", 0);
        ts->attribute("automip", 0);
        for (int f = 0; f < 2; f++)
            for (pb_texture_data data : all) {
                pb_texture_format format = f ? PB_TEXTURE_EXR : PB_TEXTURE_TIFF;
                if (format == PB_TEXTURE_EXR &&
                    (data == PB_TEXTURE_UINT8 || data == PB_TEXTURE_UINT16))
                    continue;
                for (uint32_t nc = 1; nc <= 4; nc++)
                    mipmap_case(ts, dir, format, data, nc);
            }
        TextureSystem::destroy(ts);
    } else if (what == "tiny") {
        TextureSystem *ts = TextureSystem::create(false);
        ts->attribute("accept_unmipped", 0);
        ts->attribute("accept_untiled", 0);
        tiny_case(ts, dir);
        TextureSystem::destroy(ts);
    } else if (what == "subimages") {
        for (int f = 0; f < 2; f++)
            for (pb_texture_data data : all) {
                pb_texture_format format = f ? PB_TEXTURE_EXR : PB_TEXTURE_TIFF;
                if (format == PB_TEXTURE_EXR &&
                    (data == PB_TEXTURE_UINT8 || data == PB_TEXTURE_UINT16))
                    continue;
                subimage_case(dir, format, data);
            }
    } else {
        std::fprintf(stderr, "unknown case '%s'\n", what.c_str());
        return 2;
    }
    return failures ? 1 : 0;
}
