// The OpenSubdiv 3.5 side of bench_dice (see osd_reference.h).
//
// Two references, both single-threaded as OpenSubdiv's CPU code is:
//  - uniform: Far refinement to level K plus PrimvarRefiner interpolation and
//    limit evaluation, which yields limit points (with both tangents) at the
//    vertices of the level-K mesh, i.e. at the (2^K+1)^2 grid vertices of each
//    control quad, each shared vertex computed once;
//  - Bfr: Bfr::Surface per face, evaluated at the same grid as pb_subdiv_dice,
//    the closest OpenSubdiv has to a per-face dicer.
// Positions are doubles on both sides, as paintbake's are.
#include "osd_reference.h"

#include "bench_util.h"

#include <opensubdiv/bfr/refinerSurfaceFactory.h>
#include <opensubdiv/bfr/surface.h>
#include <opensubdiv/far/primvarRefiner.h>
#include <opensubdiv/far/topologyDescriptor.h>
#include <opensubdiv/far/topologyRefinerFactory.h>
#include <opensubdiv/version.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <memory>
#include <vector>

using namespace OpenSubdiv;

namespace
{

using Clock = std::chrono::steady_clock;

double seconds_between(Clock::time_point a, Clock::time_point b)
{
    return std::chrono::duration<double>(b - a).count();
}

struct Vertex {
    double p[3];
    void Clear(void * = nullptr)
    {
        p[0] = p[1] = p[2] = 0.0;
    }
    void AddWithWeight(Vertex const &src, double w)
    {
        p[0] += w * src.p[0];
        p[1] += w * src.p[1];
        p[2] += w * src.p[2];
    }
};

// The topology of a pb_mesh as a Far::TopologyDescriptor (the arrays live here).
struct Descriptor {
    std::vector<int> sizes, verts, crease_pairs, corners, holes;
    std::vector<float> crease_w, corner_w;
    Far::TopologyDescriptor desc;
    Sdc::Options sdc;

    explicit Descriptor(const pb_mesh *m)
    {
        sizes.resize(m->face_count);
        for (size_t f = 0; f < m->face_count; f++)
            sizes[f] = (int)(m->face_offsets[f + 1] - m->face_offsets[f]);
        verts.assign(m->face_vertices, m->face_vertices + m->face_offsets[m->face_count]);
        crease_pairs.assign(m->crease_vertices, m->crease_vertices + 2 * m->crease_count);
        crease_w.assign(m->crease_sharpness, m->crease_sharpness + m->crease_count);
        corners.assign(m->corner_vertices, m->corner_vertices + m->corner_count);
        corner_w.assign(m->corner_sharpness, m->corner_sharpness + m->corner_count);
        holes.assign(m->hole_faces, m->hole_faces + m->hole_count);
        desc.numVertices = (int)m->vertex_count;
        desc.numFaces = (int)m->face_count;
        desc.numVertsPerFace = sizes.data();
        desc.vertIndicesPerFace = verts.data();
        desc.numCreases = (int)m->crease_count;
        desc.creaseVertexIndexPairs = crease_pairs.data();
        desc.creaseWeights = crease_w.data();
        desc.numCorners = (int)m->corner_count;
        desc.cornerVertexIndices = corners.data();
        desc.cornerWeights = corner_w.data();
        desc.numHoles = (int)m->hole_count;
        desc.holeIndices = holes.data();
        switch (m->settings.boundary) {
        case PB_BOUNDARY_NONE:
            sdc.SetVtxBoundaryInterpolation(Sdc::Options::VTX_BOUNDARY_NONE);
            break;
        case PB_BOUNDARY_EDGE_ONLY:
            sdc.SetVtxBoundaryInterpolation(Sdc::Options::VTX_BOUNDARY_EDGE_ONLY);
            break;
        default:
            sdc.SetVtxBoundaryInterpolation(Sdc::Options::VTX_BOUNDARY_EDGE_AND_CORNER);
            break;
        }
        sdc.SetCreasingMethod(m->settings.crease_method == PB_CREASE_CHAIKIN
                                  ? Sdc::Options::CREASE_CHAIKIN
                                  : Sdc::Options::CREASE_UNIFORM);
        sdc.SetTriangleSubdivision(m->settings.triangles == PB_TRIANGLES_SMOOTH
                                       ? Sdc::Options::TRI_SUB_SMOOTH
                                       : Sdc::Options::TRI_SUB_CATMARK);
    }

    Far::TopologyRefiner *create_refiner() const
    {
        using Factory = Far::TopologyRefinerFactory<Far::TopologyDescriptor>;
        Factory::Options options(Sdc::SCHEME_CATMARK, sdc);
        return Factory::Create(desc, options);
    }
};

void normalize_cross(const double *a, const double *b, double *n)
{
    double x = a[1] * b[2] - a[2] * b[1], y = a[2] * b[0] - a[0] * b[2],
           z = a[0] * b[1] - a[1] * b[0];
    double l = std::sqrt(x * x + y * y + z * z);
    double s = l > 0.0 ? 1.0 / l : 0.0;
    n[0] = x * s;
    n[1] = y * s;
    n[2] = z * s;
}

} // namespace

extern "C" int osd_version_number(void)
{
    return OPENSUBDIV_VERSION_NUMBER;
}

extern "C" int osd_run_uniform(const pb_mesh *mesh, int level, osd_uniform_result *out,
                               char *message, size_t message_size)
{
    *out = osd_uniform_result();
    Descriptor d(mesh);
    double rss0 = pb_bench_rss_mb();

    double c0 = pb_bench_process_cpu_seconds();
    Clock::time_point t0 = Clock::now();
    std::unique_ptr<Far::TopologyRefiner> refiner(d.create_refiner());
    if (!refiner) {
        std::snprintf(message, message_size, "TopologyRefinerFactory::Create failed");
        return 1;
    }
    Clock::time_point t0b = Clock::now();
    Far::TopologyRefiner::UniformOptions uniform(level);
    uniform.fullTopologyInLastLevel = true; // PrimvarRefiner::Limit needs it
    refiner->RefineUniform(uniform);
    Clock::time_point t1 = Clock::now();
    double c1 = pb_bench_process_cpu_seconds();

    // Buffers are allocated (and touched) outside the timed regions, as a
    // renderer would keep them from frame to frame.
    int max_level_vertices = 0;
    for (int l = 0; l <= level; l++)
        max_level_vertices = std::max(max_level_vertices, refiner->GetLevel(l).GetNumVertices());
    const Far::TopologyLevel &last = refiner->GetLevel(level);
    size_t last_vertices = (size_t)last.GetNumVertices();
    std::vector<Vertex> a((size_t)max_level_vertices), b((size_t)max_level_vertices);
    std::vector<Vertex> lp(last_vertices), lu(last_vertices), lv(last_vertices); // zeroed: touched

    Far::PrimvarRefinerReal<double> primvar(*refiner);
    double c2 = pb_bench_process_cpu_seconds();
    Clock::time_point t2 = Clock::now();
    for (size_t i = 0; i < mesh->vertex_count; i++)
        for (int c = 0; c < 3; c++)
            a[i].p[c] = mesh->positions[3 * i + c];
    Vertex *src = a.data(), *dst = b.data();
    for (int l = 1; l <= level; l++) {
        primvar.Interpolate(l, src, dst);
        std::swap(src, dst);
    }
    Clock::time_point t3 = Clock::now();
    Vertex *P = lp.data(), *Du = lu.data(), *Dv = lv.data();
    primvar.Limit(src, P, Du, Dv);
    Clock::time_point t4 = Clock::now();
    double c4 = pb_bench_process_cpu_seconds();

    out->rss_mb = pb_bench_rss_mb() - rss0;
    out->create_s = seconds_between(t0, t0b);
    out->refine_s = seconds_between(t0b, t1);
    out->interpolate_s = seconds_between(t2, t3);
    out->limit_s = seconds_between(t3, t4);
    out->refine_cpu_s = c1 - c0;
    out->primvar_cpu_s = c4 - c2;
    out->refined_faces = (size_t)last.GetNumFaces();
    out->unique_vertices = last_vertices;
    for (size_t i = 0; i < last_vertices; i += 4099)
        out->checksum += lp[i].p[0] + lu[i].p[1] + lv[i].p[2];
    return 0;
}

struct osd_bfr {
    std::unique_ptr<Far::TopologyRefiner> refiner;
    std::unique_ptr<Bfr::RefinerSurfaceFactory<>> factory;
    std::vector<double> positions;
    std::vector<double> patch, P, Du, Dv, N;
    Bfr::Surface<double> surface;
};

extern "C" osd_bfr *osd_bfr_create(const pb_mesh *mesh, int approx_level, char *message,
                                   size_t message_size)
{
    std::unique_ptr<osd_bfr> b(new osd_bfr);
    Descriptor d(mesh);
    b->refiner.reset(d.create_refiner());
    if (!b->refiner) {
        std::snprintf(message, message_size, "TopologyRefinerFactory::Create failed");
        return nullptr;
    }
    Bfr::SurfaceFactory::Options options;
    if (approx_level > 0)
        options.SetApproxLevelSmooth(approx_level).SetApproxLevelSharp(approx_level);
    b->factory.reset(new Bfr::RefinerSurfaceFactory<>(*b->refiner, options));
    b->positions.assign(mesh->positions, mesh->positions + 3 * mesh->vertex_count);
    return b.release();
}

extern "C" void osd_bfr_destroy(osd_bfr *bfr)
{
    delete bfr;
}

namespace
{

// Evaluates sub-face `sub` (-1 for a quad) of the prepared surface into the
// grid buffers; returns the point count.
size_t eval_grid(osd_bfr *b, int sub, unsigned rate, int vertices, bool normals)
{
    const Bfr::Surface<double>::PointDescriptor desc(3);
    const Bfr::Parameterization param = b->surface.GetParameterization();
    unsigned row = vertices ? rate + 1 : rate;
    double offset = vertices ? 0.0 : 0.5, inv = 1.0 / rate;
    double scale = sub >= 0 ? 0.5 : 1.0; // Bfr sub-face coordinates are half of ptex ones
    size_t k = 0;
    for (unsigned j = 0; j < row; j++) {
        for (unsigned i = 0; i < row; i++, k++) {
            double st[2] = {(i + offset) * inv, (j + offset) * inv}, uv[2];
            if (sub >= 0)
                param.ConvertNormalizedSubFaceToCoord(sub, st, uv);
            else
                uv[0] = st[0], uv[1] = st[1];
            double *p = &b->P[3 * k], *du = &b->Du[3 * k], *dv = &b->Dv[3 * k];
            b->surface.Evaluate(uv, b->patch.data(), desc, p, du, dv);
            if (normals) {
                for (int c = 0; c < 3; c++)
                    du[c] *= scale, dv[c] *= scale;
                normalize_cross(du, dv, &b->N[3 * k]);
            }
        }
    }
    return k;
}

bool prepare_face(osd_bfr *b, int face)
{
    if (!b->factory->InitVertexSurface<double>(face, &b->surface))
        return false;
    const Bfr::Surface<double>::PointDescriptor desc(3);
    b->patch.resize(3 * (size_t)b->surface.GetNumPatchPoints());
    b->surface.PreparePatchPoints(b->positions.data(), desc, b->patch.data(), desc);
    return true;
}

void size_buffers(osd_bfr *b, unsigned rate)
{
    size_t n = 3 * (size_t)(rate + 1) * (rate + 1);
    if (b->P.size() < n) {
        b->P.assign(n, 0.0);
        b->Du.assign(n, 0.0);
        b->Dv.assign(n, 0.0);
        b->N.assign(n, 0.0);
    }
}

} // namespace

extern "C" int osd_bfr_run(osd_bfr *b, unsigned rate, int vertices, osd_bfr_result *out)
{
    *out = osd_bfr_result();
    size_buffers(b, rate);
    int face_count = b->refiner->GetLevel(0).GetNumFaces();
    double c0 = pb_bench_process_cpu_seconds();
    Clock::time_point t0 = Clock::now();
    size_t points = 0;
    double checksum = 0.0;
    for (int f = 0; f < face_count; f++) {
        if (!prepare_face(b, f))
            continue;
        if (b->surface.GetParameterization().HasSubFaces()) {
            int n = b->surface.GetFaceSize();
            for (int k = 0; k < n; k++) {
                points += eval_grid(b, k, rate, vertices, true);
                checksum += b->P[0] + b->N[2];
            }
        } else {
            points += eval_grid(b, -1, rate, vertices, true);
            checksum += b->P[0] + b->N[2];
        }
    }
    out->seconds = seconds_between(t0, Clock::now());
    out->cpu_s = pb_bench_process_cpu_seconds() - c0;
    out->points = points;
    out->checksum = checksum;
    return 0;
}

extern "C" size_t osd_bfr_grid(osd_bfr *b, unsigned face, unsigned quad, unsigned rate,
                               int vertices, double *P)
{
    size_buffers(b, rate);
    if (!prepare_face(b, (int)face))
        return 0;
    int sub = b->surface.GetParameterization().HasSubFaces() ? (int)quad : -1;
    size_t n = eval_grid(b, sub, rate, vertices, false);
    std::copy(b->P.begin(), b->P.begin() + (std::ptrdiff_t)(3 * n), P);
    return n;
}
