// ptex_check BAKE PTEXDIR SCENE PTXINFO: every file of a Ptex export opened
// with the reference library (libPtex 2.4) and checked against the bake
// (read through paintbake's sampler) and the subdiv's topology:
//  - header: quad mesh, face count, data type, channels, alpha = coverage;
//  - per face: resolution 2^K x 2^K (holes: constant, 1x1, coverage 0),
//    the subface flag, adjfaces/adjedges equal to OpenSubdiv's
//    Far::PtexIndices::GetAdjacency (when built with OpenSubdiv);
//  - every texel of every level: read raw, level 0 and the 1x1 level equal
//    the bake's stored texels bit for bit; read premultiplied (the way
//    renderers open Ptex files), every level equals PtexUtils::multalpha of
//    the bake's level;
//  - PtexFilter point lookups at texel centres and bilinear lookups inside
//    the face equal pb_sampler_point at the face's rate 2^K; bilinear
//    lookups at texel centres of every level (rates 2^i) on the
//    premultiplied handle equal the sampler's texel times its coverage;
//  - the metadata (mesh, identity) read back;
//  - ptxinfo -c -m -f -D prints the file and finds the adjacency consistent.
// Exit 0 when everything holds, 1 otherwise (each failure printed).
#include <Ptexture.h>
#include <PtexHalf.h>
#include <PtexUtils.h>

#include <paintbake/paintbake.h>

#ifdef PB_HAVE_OSD
#include <opensubdiv/far/ptexIndices.h>
#include <opensubdiv/far/topologyDescriptor.h>
#include <opensubdiv/far/topologyRefinerFactory.h>
#endif

#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

namespace
{

int failures = 0;

void fail(const std::string &file, const std::string &what)
{
    if (failures < 40)
        std::fprintf(stderr, "%s: %s\n", file.c_str(), what.c_str());
    failures++;
}

std::string fmt(const char *format, ...) __attribute__((format(printf, 1, 2)));
std::string fmt(const char *format, ...)
{
    char buf[1024];
    va_list a;
    va_start(a, format);
    std::vsnprintf(buf, sizeof buf, format, a);
    va_end(a);
    return buf;
}

Ptex::DataType ptex_type(const std::string &bake_data)
{
    if (bake_data == "float")
        return Ptex::dt_float;
    if (bake_data == "uint8")
        return Ptex::dt_uint8;
    if (bake_data == "uint16")
        return Ptex::dt_uint16;
    return Ptex::dt_half;
}

// A stored bake value (a float of the file's type) as the file's bytes.
void to_type(Ptex::DataType dt, const float *in, size_t n, std::vector<unsigned char> &out)
{
    out.resize(n * Ptex::DataSize(dt));
    for (size_t i = 0; i < n; i++) {
        switch (dt) {
        case Ptex::dt_half: {
            PtexHalf h(in[i]);
            std::memcpy(&out[2 * i], &h.bits, 2);
            break;
        }
        case Ptex::dt_uint16: {
            uint16_t u = (uint16_t)std::lround(in[i] * 65535.0);
            std::memcpy(&out[2 * i], &u, 2);
            break;
        }
        case Ptex::dt_uint8:
            out[i] = (unsigned char)std::lround(in[i] * 255.0);
            break;
        default:
            std::memcpy(&out[4 * i], &in[i], 4);
        }
    }
}

struct Ctx {
    pb_sampler *sampler = nullptr;
    size_t subdiv = 0, variable = 0;
    uint32_t channels = 0; // C + 1
    Ptex::DataType dt = Ptex::dt_half;
    std::string file;
    const pb_mesh *mesh = nullptr;
#ifdef PB_HAVE_OSD
    OpenSubdiv::Far::TopologyRefiner *refiner = nullptr;
    std::unique_ptr<OpenSubdiv::Far::PtexIndices> indices;
#endif
};

// The bake's level of `rate` for ptex face p, as floats.
std::vector<float> bake_level(Ctx &c, uint32_t p, uint32_t rate)
{
    std::vector<float> grid((size_t)rate * rate * c.channels);
    pb_error err;
    if (pb_sampler_grid(c.sampler, c.subdiv, p, rate, PB_SAMPLE_CENTERS, c.variable, grid.data(),
                        &err) != PB_OK)
        fail(c.file, fmt("face %u: the bake does not read: %s", p, err.message));
    return grid;
}

void check_adjacency(Ctx &c, const Ptex::FaceInfo &fi, uint32_t p)
{
    uint32_t face, quad;
    pb_error err;
    pb_sampler_quad q;
    pb_sampler_get_quad(c.sampler, c.subdiv, p, &q, &err);
    face = q.face;
    quad = q.quad;
    bool sub = (c.mesh->face_offsets[face + 1] - c.mesh->face_offsets[face]) != 4;
    if (fi.isSubface() != sub)
        fail(c.file, fmt("face %u: subface flag %d, expected %d", p, fi.isSubface(), sub));
#ifdef PB_HAVE_OSD
    int adjf[4], adje[4];
    c.indices->GetAdjacency(*c.refiner, (int)face, (int)quad, adjf, adje);
    for (int e = 0; e < 4; e++)
        if (fi.adjface(e) != adjf[e] || (adjf[e] >= 0 && fi.adjedge(e) != adje[e]))
            fail(c.file,
                 fmt("face %u edge %d: adjacent face %d edge %d, OpenSubdiv says %d edge %d", p, e,
                     fi.adjface(e), (int)fi.adjedge(e), adjf[e], adje[e]));
#else
    (void)quad;
#endif
}

// Level j (Ptex numbering, 2^(K-j) a side) of face p read by both handles.
void check_level(Ctx &c, Ptex::PtexTexture *raw, Ptex::PtexTexture *pre, uint32_t p, int k, int j)
{
    uint32_t rate = 1u << (k - j);
    std::vector<float> grid = bake_level(c, p, rate);
    std::vector<unsigned char> expect, expect_pre;
    to_type(c.dt, grid.data(), grid.size(), expect);
    expect_pre = expect;
    PtexUtils::multalpha(expect_pre.data(), (int)(rate * rate), c.dt, (int)c.channels,
                         (int)c.channels - 1);
    std::vector<unsigned char> got(expect.size()), got_pre(expect.size());
    Ptex::Res res((int8_t)(k - j), (int8_t)(k - j));
    raw->getData((int)p, got.data(), 0, res);
    pre->getData((int)p, got_pre.data(), 0, res);
    if (got_pre != expect_pre)
        fail(c.file, fmt("face %u level %d (%ux%u), premultiplied: differs from the bake's level "
                         "times coverage",
                         p, j, rate, rate));
    if ((j == 0 || j == k) && got != expect)
        fail(c.file, fmt("face %u level %d (%ux%u), raw: differs from the bake's texels", p, j,
                         rate, rate));
    if (j > 0 && j < k && !raw->getFaceInfo((int)p).isConstant() && got != expect_pre)
        fail(c.file, fmt("face %u level %d: the stored reduction is not premultiplied", p, j));
}

// Point and bilinear PtexFilter lookups on the raw handle against
// pb_sampler_point at the face's rate.
// Bilinear lookups of width 2^-i at texel centres of every level i on the
// premultiplied handle (the filter reads level i there, weights 1 and 0)
// against pb_sampler_point at rate 2^i, premultiplied as Ptex does it.
void check_levels_filtered(Ctx &c, Ptex::PtexTexture *pre, uint32_t p, int k)
{
    pb_sampler_quad q;
    pb_error err;
    pb_sampler_get_quad(c.sampler, c.subdiv, p, &q, &err);
    Ptex::PtexFilter *bilin =
        Ptex::PtexFilter::getFilter(pre, Ptex::PtexFilter::Options(Ptex::PtexFilter::f_bilinear));
    std::vector<float> got(c.channels), want(c.channels), expect(c.channels);
    std::vector<unsigned char> px;
    for (int i = 1; i <= k; i++) {
        uint32_t n = 1u << i;
        double w = 1.0 / n;
        for (uint32_t t = 0; t < n * n; t += (n * n > 64 ? 5 : 1)) {
            if (t % n + 1 >= n || t / n + 1 >= n) // the +1 texel of the kernel inside the face
                continue;
            double u = (t % n + 0.5) * w, v = (t / n + 0.5) * w;
            bilin->eval(got.data(), 0, (int)c.channels, (int)p, (float)u, (float)v, (float)w, 0, 0,
                        (float)w);
            pb_sampler_point(c.sampler, c.subdiv, q.face, q.quad, c.variable, u, v, w, w,
                             want.data(), &err);
            to_type(c.dt, want.data(), c.channels, px);
            PtexUtils::multalpha(px.data(), 1, c.dt, (int)c.channels, (int)c.channels - 1);
            Ptex::ConvertToFloat(expect.data(), px.data(), c.dt, (int)c.channels);
            if (got != expect) {
                fail(c.file, fmt("face %u: bilinear lookup of level %d at (%g, %g): %.9g, the "
                                 "sampler's texel times coverage %.9g",
                                 p, k - i, u, v, got[0], expect[0]));
                break;
            }
        }
    }
    bilin->release();
}

void check_filters(Ctx &c, Ptex::PtexTexture *raw, uint32_t p, int k)
{
    pb_sampler_quad q;
    pb_error err;
    pb_sampler_get_quad(c.sampler, c.subdiv, p, &q, &err);
    uint32_t n = 1u << k;
    double w = 1.0 / n;
    Ptex::PtexFilter *point =
        Ptex::PtexFilter::getFilter(raw, Ptex::PtexFilter::Options(Ptex::PtexFilter::f_point));
    Ptex::PtexFilter *bilin =
        Ptex::PtexFilter::getFilter(raw, Ptex::PtexFilter::Options(Ptex::PtexFilter::f_bilinear));
    float tol = c.dt == Ptex::dt_float || c.dt == Ptex::dt_half ? 0.0f : 1e-6f;
    std::vector<float> got(c.channels), want(c.channels);
    for (uint32_t t = 0; t < n * n; t += (n * n > 64 ? 7 : 1)) {
        double u = (t % n + 0.5) * w, v = (t / n + 0.5) * w;
        point->eval(got.data(), 0, (int)c.channels, (int)p, (float)u, (float)v, (float)w, 0, 0,
                    (float)w);
        pb_sampler_point(c.sampler, c.subdiv, q.face, q.quad, c.variable, u, v, w, w, want.data(),
                         &err);
        for (uint32_t ch = 0; ch < c.channels; ch++)
            if (std::fabs(got[ch] - want[ch]) > tol) {
                fail(c.file, fmt("face %u: point lookup at (%g, %g) channel %u: %.9g, the sampler "
                                 "%.9g",
                                 p, u, v, ch, got[ch], want[ch]));
                break;
            }
    }
    if (n >= 4) { // bilinear between texel centres, half a texel from the edges
        for (int i = 0; i < 16; i++) {
            double u = 0.5 * w + (1 - w) * ((i * 37 % 16) + 0.3) / 16.0;
            double v = 0.5 * w + (1 - w) * ((i * 11 % 16) + 0.6) / 16.0;
            bilin->eval(got.data(), 0, (int)c.channels, (int)p, (float)u, (float)v, (float)w, 0, 0,
                        (float)w);
            pb_sampler_point(c.sampler, c.subdiv, q.face, q.quad, c.variable, u, v, w, w,
                             want.data(), &err);
            for (uint32_t ch = 0; ch < c.channels; ch++)
                if (std::fabs(got[ch] - want[ch]) > 2e-5f * (1 + std::fabs(want[ch]))) {
                    fail(c.file, fmt("face %u: bilinear lookup at (%g, %g) channel %u: %.9g, the "
                                     "sampler %.9g",
                                     p, u, v, ch, got[ch], want[ch]));
                    break;
                }
        }
    }
    point->release();
    bilin->release();
}

void check_meta(Ctx &c, Ptex::PtexTexture *tex, const char *subdiv, const char *variable,
                const double *positions)
{
    Ptex::PtexMetaData *meta = tex->getMetaData();
    const int32_t *ints = nullptr;
    int count = 0;
    meta->getValue("PtexFaceVertCounts", ints, count);
    bool ok = ints && (size_t)count == c.mesh->face_count;
    for (size_t f = 0; ok && f < c.mesh->face_count; f++)
        ok = ints[f] == (int32_t)(c.mesh->face_offsets[f + 1] - c.mesh->face_offsets[f]);
    if (!ok)
        fail(c.file, "PtexFaceVertCounts differs from the mesh");
    ints = nullptr;
    meta->getValue("PtexFaceVertIndices", ints, count);
    ok = ints && (uint32_t)count == c.mesh->face_offsets[c.mesh->face_count];
    for (int i = 0; ok && i < count; i++)
        ok = ints[i] == (int32_t)c.mesh->face_vertices[i];
    if (!ok)
        fail(c.file, "PtexFaceVertIndices differs from the mesh");
    const float *pos = nullptr;
    meta->getValue("PtexVertPositions", pos, count);
    ok = pos && (size_t)count == 3 * c.mesh->vertex_count;
    for (int i = 0; ok && i < count; i++)
        ok = pos[i] == (float)positions[i];
    if (!ok)
        fail(c.file, "PtexVertPositions differs from the reference pose");
    const char *s = nullptr;
    meta->getValue("paintbake:subdiv", s);
    if (!s || std::strcmp(s, subdiv) != 0)
        fail(c.file, "paintbake:subdiv missing or wrong");
    s = nullptr;
    meta->getValue("paintbake:variable", s);
    if (!s || std::strcmp(s, variable) != 0)
        fail(c.file, "paintbake:variable missing or wrong");
    for (const char *key : {"paintbake:settings_hash", "paintbake:mesh_hash",
                            "paintbake:colorspace", "paintbake:scene"}) {
        s = nullptr;
        meta->getValue(key, s);
        if (!s || !*s)
            fail(c.file, fmt("%s missing", key));
    }
    meta->release();
}

void check_ptxinfo(const std::string &ptxinfo, const std::string &file)
{
    std::string cmd = "'" + ptxinfo + "' -c -m -f -D '" + file + "' 2>&1";
    FILE *pipe = popen(cmd.c_str(), "r");
    std::string out;
    char buf[4096];
    size_t n;
    while (pipe && (n = std::fread(buf, 1, sizeof buf, pipe)) > 0)
        out.append(buf, n);
    int status = pipe ? pclose(pipe) : -1;
    if (status != 0 || out.find("Adjacency information appears consistent") == std::string::npos)
        fail(file, "ptxinfo failed or found the adjacency inconsistent:\n" + out.substr(0, 2000));
}

std::string bake_data_type(const char *bake)
{
    // the manifest's "data" (the sampler API does not expose it)
    std::string path = std::string(bake) + "/manifest.json";
    FILE *f = std::fopen(path.c_str(), "rb");
    std::string text;
    char buf[4096];
    size_t n;
    while (f && (n = std::fread(buf, 1, sizeof buf, f)) > 0)
        text.append(buf, n);
    if (f)
        std::fclose(f);
    size_t at = text.find("\"data\": \"");
    if (at == std::string::npos)
        return "half";
    at += 9;
    return text.substr(at, text.find('"', at) - at);
}

} // namespace

int main(int argc, char **argv)
{
    if (argc != 5) {
        std::fprintf(stderr, "usage: ptex_check BAKE PTEXDIR SCENE PTXINFO\n");
        return 2;
    }
    pb_error err;
    pb_sampler *sampler = nullptr;
    pb_scene *scene = nullptr;
    pb_scene_read_options so;
    std::memset(&so, 0, sizeof so);
    so.flags = PB_SCENE_READ_NO_IMAGES;
    if (pb_sampler_open(argv[1], nullptr, &sampler, &err) != PB_OK ||
        (pb_scene_read(argv[3], &so, &scene, nullptr) != PB_OK &&
         pb_scene_read(argv[3], nullptr, &scene, &err) != PB_OK)) {
        char buf[2048];
        std::fprintf(stderr, "%s\n", pb_error_format(&err, buf, sizeof buf));
        return 1;
    }
    Ptex::DataType dt = ptex_type(bake_data_type(argv[1]));
    size_t files = 0, faces_checked = 0;
    for (size_t s = 0; s < pb_sampler_subdiv_count(sampler); s++) {
        const char *sub = pb_sampler_subdiv_name(sampler, s);
        size_t si = 0;
        pb_scene_find_subdiv(scene, sub, &si, &err);
        const pb_subdiv *sd = scene->subdivs[si].subdiv;
        Ctx c;
        c.sampler = sampler;
        c.subdiv = s;
        c.dt = dt;
        c.mesh = pb_subdiv_mesh(sd);
#ifdef PB_HAVE_OSD
        using namespace OpenSubdiv;
        Far::TopologyDescriptor desc;
        std::vector<int> sizes(c.mesh->face_count),
            verts(c.mesh->face_vertices,
                  c.mesh->face_vertices + c.mesh->face_offsets[c.mesh->face_count]);
        for (size_t f = 0; f < c.mesh->face_count; f++)
            sizes[f] = (int)(c.mesh->face_offsets[f + 1] - c.mesh->face_offsets[f]);
        desc.numVertices = (int)c.mesh->vertex_count;
        desc.numFaces = (int)c.mesh->face_count;
        desc.numVertsPerFace = sizes.data();
        desc.vertIndicesPerFace = verts.data();
        Sdc::Options opts;
        opts.SetVtxBoundaryInterpolation(Sdc::Options::VTX_BOUNDARY_EDGE_ONLY);
        c.refiner = Far::TopologyRefinerFactory<Far::TopologyDescriptor>::Create(
            desc, Far::TopologyRefinerFactory<Far::TopologyDescriptor>::Options(Sdc::SCHEME_CATMARK,
                                                                                opts));
        c.indices.reset(new Far::PtexIndices(*c.refiner));
#endif
        for (size_t v = 0; v < pb_sampler_variable_count(sampler); v++) {
            const char *var = pb_sampler_variable_name(sampler, v);
            c.variable = v;
            c.channels = pb_sampler_variable_channels(sampler, v) + 1;
            c.file = std::string(argv[2]) + "/" + sub + "/" + var + ".ptx";
            Ptex::String error;
            Ptex::PtexTexture *raw = Ptex::PtexTexture::open(c.file.c_str(), error, false);
            Ptex::PtexTexture *pre = Ptex::PtexTexture::open(c.file.c_str(), error, true);
            if (!raw || !pre) {
                fail(c.file, std::string("libPtex cannot open it: ") + error.c_str());
                continue;
            }
            files++;
            size_t quads = pb_sampler_quad_count(sampler, s);
            if (raw->meshType() != Ptex::mt_quad || raw->dataType() != dt ||
                raw->numChannels() != (int)c.channels ||
                raw->alphaChannel() != (int)c.channels - 1 || raw->numFaces() != (int)quads)
                fail(c.file, fmt("header: mesh %d type %d channels %d alpha %d faces %d (bake: %zu "
                                 "quads, %u channels)",
                                 raw->meshType(), raw->dataType(), raw->numChannels(),
                                 raw->alphaChannel(), raw->numFaces(), quads, c.channels));
            for (uint32_t p = 0; p < quads && p < (uint32_t)raw->numFaces(); p++) {
                const Ptex::FaceInfo &fi = raw->getFaceInfo((int)p);
                pb_sampler_quad q;
                pb_sampler_get_quad(sampler, s, p, &q, &err);
                check_adjacency(c, fi, p);
                if (q.k < 0) {
                    std::vector<float> px(c.channels);
                    raw->getPixel((int)p, 0, 0, px.data(), 0, (int)c.channels);
                    bool zero_cov = px[c.channels - 1] == 0.0f;
                    if (!fi.isConstant() || fi.res.ulog2 != 0 || fi.res.vlog2 != 0 || !zero_cov)
                        fail(c.file, fmt("hole face %u: not a 1x1 constant face of coverage 0", p));
                    continue;
                }
                if (fi.res.ulog2 != q.k || fi.res.vlog2 != q.k)
                    fail(c.file, fmt("face %u: res %d x %d (log2), the bake's K is %d", p,
                                     fi.res.ulog2, fi.res.vlog2, q.k));
                for (int j = 0; j <= q.k; j++)
                    check_level(c, raw, pre, p, q.k, j);
                check_filters(c, raw, p, q.k);
                check_levels_filtered(c, pre, p, q.k);
                faces_checked++;
            }
            check_meta(c, raw, sub, var, pb_subdiv_positions(sd));
            raw->release();
            pre->release();
            check_ptxinfo(argv[4], c.file);
        }
#ifdef PB_HAVE_OSD
        delete c.refiner;
#endif
    }
    pb_sampler_close(sampler);
    pb_scene_destroy(scene);
    if (files == 0)
        fail(argv[2], "no file checked");
    std::printf("ptex_check: %zu files, %zu faces: %s\n", files, faces_checked,
                failures ? "FAILED" : "all checks passed");
    return failures ? 1 : 0;
}
