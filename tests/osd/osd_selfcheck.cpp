// osd_selfcheck: validates the OpenSubdiv reference that osd_compare judges
// paintbake with, without using paintbake at all.
//
//   osd_selfcheck builtin     analytic and documented values:
//       * conventions section 7: the pentagon and triangle table (corners,
//         corner derivatives parallel to the edges, edge midpoints, the
//         centre, dP/du x dP/dv > 0);
//       * a uniform, tilted planar grid, whose limit surface is the bilinear
//         map of each face (linear precision), positions and derivatives;
//       * section 6: Bfr's QUAD_SUBFACES tiling (udim) for n = 3..70.
//   osd_selfcheck MESH.obj    (read with the reference reader, not paintbake's)
//       * Bfr (level 10) against an adaptive Far::PatchTable (isolation 10,
//         Gregory end caps, 0.5 scale under non-quad roots): which ptex faces
//         have a surface, positions and derivatives at rate-8 centres and at
//         rate-4 vertices where derivatives are defined;
//       * Bfr derivatives against central differences of Bfr positions (h=1e-6)
//         at rate-8 centres;
//       * at irregular corners in smooth regions, Bfr's normal against
//         OpenSubdiv's exact limit normal (Far::PrimvarRefiner::Limit tangents
//         after one uniform level), which bounds the angle osd_compare allows;
//       * at valence-1 corners under edge-only, osd_compare's crease-curve
//         reference normal against Sdc's crease tangent masks, and Bfr's
//         normals inside the corner approaching it;
//       * at darts up to valence 8, osd_compare's dart reference (the
//         eigen-analysis of OpenSubdiv's dart ring) against the Aitken
//         extrapolation of Bfr at levels 6, 8, 10.
// Exit 0 when every check is within its tolerance.
#include "osd_reference.h"

#include <opensubdiv/far/primvarRefiner.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

using osdref::Sample;

namespace
{

int g_failures = 0;

void check(bool ok, const char *what, double value, double tolerance)
{
    if (!ok) {
        g_failures++;
        std::printf("  FAIL %s: %.3g (tolerance %.3g)\n", what, value, tolerance);
    }
}

double dist3(const double *a, const double *b)
{
    double dx = a[0] - b[0], dy = a[1] - b[1], dz = a[2] - b[2];
    return std::sqrt(dx * dx + dy * dy + dz * dz);
}
double norm3(const double *a)
{
    return std::sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
}
void cross3(const double *a, const double *b, double *o)
{
    o[0] = a[1] * b[2] - a[2] * b[1];
    o[1] = a[2] * b[0] - a[0] * b[2];
    o[2] = a[0] * b[1] - a[1] * b[0];
}
double angle3(const double *a, const double *b)
{
    double c[3];
    cross3(a, b, c);
    return std::atan2(norm3(c), a[0] * b[0] + a[1] * b[1] + a[2] * b[2]);
}

osdref::RefMesh polygon(const std::vector<double> &xy)
{
    osdref::RefMesh m;
    int n = (int)xy.size() / 2;
    for (int i = 0; i < n; i++)
        m.positions.insert(m.positions.end(), {xy[2 * i], xy[2 * i + 1], 0.0});
    m.face_sizes.push_back(n);
    for (int i = 0; i < n; i++)
        m.face_vertices.push_back(i);
    return m;
}

// Conventions section 7.
void check_polygon(const char *name, const std::vector<double> &xy)
{
    osdref::RefMesh m = polygon(xy);
    osdref::BfrEvaluator bfr(m);
    int n = m.vertex_count();
    double cx = 0, cy = 0;
    for (int i = 0; i < n; i++) {
        cx += xy[2 * i] / n;
        cy += xy[2 * i + 1] / n;
    }
    double worst_pos = 0, worst_cos = 0, worst_mid = 0, min_cross = HUGE_VAL, max_cross = 0,
           worst_tri = 0;
    for (int k = 0; k < n; k++) {
        const double *vk = &m.positions[3 * k], *vn = &m.positions[3 * ((k + 1) % n)],
                     *vp = &m.positions[3 * ((k + n - 1) % n)];
        Sample s;
        bfr.eval(0, k, 0, 0, s);
        worst_pos = std::fmax(worst_pos, dist3(s.P, vk));
        double en[3] = {vn[0] - vk[0], vn[1] - vk[1], 0}, ep[3] = {vp[0] - vk[0], vp[1] - vk[1], 0};
        worst_cos = std::fmax(worst_cos, angle3(s.Du, en));
        worst_cos = std::fmax(worst_cos, angle3(s.Dv, ep));
        if (n == 3) {
            // dP/du = (v_{k+1}-v_k)/2, dP/dv = (v_{k-1}-v_k)/2 at (0,0).
            double hu[3] = {en[0] / 2, en[1] / 2, 0}, hv[3] = {ep[0] / 2, ep[1] / 2, 0};
            worst_tri = std::fmax(worst_tri, std::fmax(dist3(s.Du, hu), dist3(s.Dv, hv)));
        }
        double mn[3] = {(vk[0] + vn[0]) / 2, (vk[1] + vn[1]) / 2, 0},
               mp[3] = {(vk[0] + vp[0]) / 2, (vk[1] + vp[1]) / 2, 0};
        bfr.eval(0, k, 1, 0, s);
        worst_mid = std::fmax(worst_mid, dist3(s.P, mn));
        bfr.eval(0, k, 0, 1, s);
        worst_mid = std::fmax(worst_mid, dist3(s.P, mp));
        double c[3] = {cx, cy, 0};
        bfr.eval(0, k, 1, 1, s);
        worst_mid = std::fmax(worst_mid, dist3(s.P, c));
        // Points on the straight boundary edges stay on them.
        double e[3];
        bfr.eval(0, k, 0.25, 0, s);
        double d[3] = {s.P[0] - vk[0], s.P[1] - vk[1], 0};
        cross3(en, d, e);
        worst_mid = std::fmax(worst_mid, norm3(e) / norm3(en));
        for (int j = 0; j < 8; j++)
            for (int i = 0; i < 8; i++) {
                bfr.eval(0, k, (i + 0.5) / 8, (j + 0.5) / 8, s);
                double z[3];
                cross3(s.Du, s.Dv, z);
                min_cross = std::fmin(min_cross, z[2]);
                max_cross = std::fmax(max_cross, z[2]);
            }
    }
    for (int k = 0; k < n && n == 5; k++) {
        Sample s;
        bfr.eval(0, k, 0.5, 0.5, s);
        double z[3];
        cross3(s.Du, s.Dv, z);
        check(z[2] >= 4.10 - 0.005 && z[2] <= 4.22 + 0.005,
              "pentagon (dP/du x dP/dv).z at sub-quad centres in [4.10, 4.22]", z[2], 4.10);
    }
    std::printf("%s: corners %.2g, derivative/edge angle %.2g rad, midpoints+centre+edge %.2g, "
                "(dP/du x dP/dv).z in [%.4g, %.4g]\n",
                name, worst_pos, worst_cos, worst_mid, min_cross, max_cross);
    check(worst_pos <= 1e-12, "corner positions", worst_pos, 1e-12);
    check(worst_cos <= 1e-9, "corner derivatives parallel to edges", worst_cos, 1e-9);
    check(worst_mid <= 1e-9, "edge midpoints, centre, straight edges", worst_mid, 1e-9);
    check(min_cross > 0, "dP/du x dP/dv points along +z", min_cross, 0);
    if (n == 3)
        check(worst_tri <= 1e-12, "triangle corner derivatives = half edges", worst_tri, 1e-12);
}

void check_grid()
{
    // A uniform 6x6 grid on a tilted plane: linear precision makes the limit
    // surface the bilinear (here affine) map of each face.
    osdref::RefMesh m;
    const int n = 6;
    double ax[3] = {0.7, 0.1, 0.3}, ay[3] = {-0.2, 0.9, 0.25};
    for (int j = 0; j <= n; j++)
        for (int i = 0; i <= n; i++)
            m.positions.insert(m.positions.end(), {i * ax[0] + j * ay[0], i * ax[1] + j * ay[1],
                                                   i * ax[2] + j * ay[2]});
    for (int j = 0; j < n; j++)
        for (int i = 0; i < n; i++) {
            m.face_sizes.push_back(4);
            int v = j * (n + 1) + i;
            m.face_vertices.insert(m.face_vertices.end(), {v, v + 1, v + n + 2, v + n + 1});
        }
    osdref::BfrEvaluator bfr(m);
    double worst = 0;
    for (int f = 0; f < n * n; f++) {
        const double *v0 = &m.positions[3 * m.face_vertices[4 * f]];
        for (int j = 0; j <= 5; j++)
            for (int i = 0; i <= 5; i++) {
                double u = i / 5.0, v = j / 5.0;
                Sample s;
                bfr.eval(f, 0, u, v, s);
                double want[3];
                for (int c = 0; c < 3; c++)
                    want[c] = v0[c] + u * ax[c] + v * ay[c];
                worst = std::fmax(worst, dist3(s.P, want));
                worst = std::fmax(worst, dist3(s.Du, ax));
                worst = std::fmax(worst, dist3(s.Dv, ay));
            }
    }
    std::printf("planar grid: largest deviation from the affine map %.2g\n", worst);
    check(worst <= 1e-12, "planar grid linear precision", worst, 1e-12);
}

void check_tiling()
{
    double worst = 0;
    for (int n = 3; n <= 70; n++) {
        if (n == 4)
            continue;
        OpenSubdiv::Bfr::Parameterization param(OpenSubdiv::Sdc::SCHEME_CATMARK, n);
        int udim = n == 3 ? 2 : n <= 9 ? 3 : 1 + (int)std::sqrt((double)(n - 1));
        for (int k = 0; k < n; k++) {
            double st[2] = {0.3, 0.7}, uv[2];
            param.ConvertNormalizedSubFaceToCoord(k, st, uv);
            worst = std::fmax(worst, std::fabs(uv[0] - (k % udim + 0.15)));
            worst = std::fmax(worst, std::fabs(uv[1] - (k / udim + 0.35)));
        }
    }
    std::printf("Bfr QUAD_SUBFACES tiling vs conventions section 6: %.2g\n", worst);
    check(worst <= 1e-15, "QUAD_SUBFACES tiling", worst, 1e-15);
}

struct Point3 {
    double p[3];
    void Clear()
    {
        p[0] = p[1] = p[2] = 0;
    }
    void AddWithWeight(const Point3 &s, double w)
    {
        for (int i = 0; i < 3; i++)
            p[i] += w * s.p[i];
    }
};

int check_mesh(const char *path)
{
    osdref::RefMesh m;
    std::string error;
    if (!osdref::parse_obj(path, m, error)) {
        std::printf("%s\n", error.c_str());
        return 2;
    }
    osdref::BfrEvaluator bfr(m);
    osdref::FarEvaluator far(m);
    osdref::CornerRegularity corners = osdref::classify_corners(m);
    double lo[3] = {HUGE_VAL, HUGE_VAL, HUGE_VAL}, hi[3] = {-HUGE_VAL, -HUGE_VAL, -HUGE_VAL};
    for (size_t i = 0; i < m.positions.size(); i++) {
        lo[i % 3] = std::fmin(lo[i % 3], m.positions[i]);
        hi[i % 3] = std::fmax(hi[i % 3], m.positions[i]);
    }
    double diag = dist3(lo, hi);

    long surface_mismatch = 0;
    double max_d = 0, pos_far = 0, der_far = 0, der_fd = 0, pos_far_v = 0, der_far_v = 0;
    const double h = 1e-6;
    char where_v[512] = "";
    double fd_bfr_v = 0, fd_far_v = 0;
    for (int f = 0; f < bfr.face_count(); f++) {
        int quads = m.face_sizes[f] == 4 ? 1 : m.face_sizes[f];
        for (int k = 0; k < quads; k++) {
            int ptex = bfr.first_ptex(f) + k;
            Sample fs;
            bool far_has = far.eval(ptex, 0.5, 0.5, fs);
            if (far_has != bfr.has_surface(f)) {
                if (surface_mismatch++ < 5)
                    std::printf("  surface: ptex %d (face %d quad %d): Bfr %d, Far %d\n", ptex, f,
                                k, (int)bfr.has_surface(f), (int)far_has);
            }
            if (!bfr.has_surface(f) || !far_has)
                continue;
            const int r = 8;
            for (int j = 0; j < r; j++)
                for (int i = 0; i < r; i++) {
                    double u = (i + 0.5) / r, v = (j + 0.5) / r;
                    Sample b, a, up, um, vp, vm;
                    bfr.eval(f, k, u, v, b);
                    far.eval(ptex, u, v, a);
                    max_d = std::fmax(max_d, std::fmax(norm3(b.Du), norm3(b.Dv)));
                    pos_far = std::fmax(pos_far, dist3(a.P, b.P));
                    der_far = std::fmax(der_far, std::fmax(dist3(a.Du, b.Du), dist3(a.Dv, b.Dv)));
                    bfr.eval(f, k, u + h, v, up);
                    bfr.eval(f, k, u - h, v, um);
                    bfr.eval(f, k, u, v + h, vp);
                    bfr.eval(f, k, u, v - h, vm);
                    double fu[3], fv[3];
                    for (int c = 0; c < 3; c++) {
                        fu[c] = (up.P[c] - um.P[c]) / (2 * h);
                        fv[c] = (vp.P[c] - vm.P[c]) / (2 * h);
                    }
                    der_fd = std::fmax(der_fd, std::fmax(dist3(fu, b.Du), dist3(fv, b.Dv)));
                }
            const int rv = 4;
            for (int j = 0; j <= rv; j++)
                for (int i = 0; i <= rv; i++) {
                    double u = (double)i / rv, v = (double)j / rv;
                    Sample b, a;
                    bfr.eval(f, k, u, v, b);
                    far.eval(ptex, u, v, a);
                    bool corner = (i == 0 || i == rv) && (j == 0 || j == rv);
                    int c = i == 0 ? (j == 0 ? 0 : 3) : (j == 0 ? 1 : 2);
                    // Far's end caps at irregular corners are float-precision
                    // (catmark_tent: 4.5e-8); Bfr's positions there are checked
                    // against the limit masks below instead.
                    if (!corner || corners.regular[ptex][c]) {
                        // One-sided differences toward the face interior
                        // (second order: 3 points), for both evaluators.
                        const double hs = 1e-5;
                        double su = i == rv ? -hs : hs, sv = j == rv ? -hs : hs;
                        Sample b1, b2, a1, a2, c1, c2, d1, d2;
                        bfr.eval(f, k, u + su, v, b1);
                        bfr.eval(f, k, u + 2 * su, v, b2);
                        bfr.eval(f, k, u, v + sv, c1);
                        bfr.eval(f, k, u, v + 2 * sv, c2);
                        far.eval(ptex, u + su, v, a1);
                        far.eval(ptex, u + 2 * su, v, a2);
                        far.eval(ptex, u, v + sv, d1);
                        far.eval(ptex, u, v + 2 * sv, d2);
                        double fbu[3], fbv[3], fau[3], fav[3];
                        for (int q = 0; q < 3; q++) {
                            fbu[q] = (-3 * b.P[q] + 4 * b1.P[q] - b2.P[q]) / (2 * su);
                            fbv[q] = (-3 * b.P[q] + 4 * c1.P[q] - c2.P[q]) / (2 * sv);
                            fau[q] = (-3 * a.P[q] + 4 * a1.P[q] - a2.P[q]) / (2 * su);
                            fav[q] = (-3 * a.P[q] + 4 * d1.P[q] - d2.P[q]) / (2 * sv);
                        }
                        fd_bfr_v =
                            std::fmax(fd_bfr_v, std::fmax(dist3(fbu, b.Du), dist3(fbv, b.Dv)));
                        fd_far_v =
                            std::fmax(fd_far_v, std::fmax(dist3(fau, a.Du), dist3(fav, a.Dv)));
                        pos_far_v = std::fmax(pos_far_v, dist3(a.P, b.P));
                        double d = std::fmax(dist3(a.Du, b.Du), dist3(a.Dv, b.Dv));
                        if (d > der_far_v) {
                            der_far_v = d;
                            std::snprintf(
                                where_v, sizeof where_v,
                                "ptex %d (%g, %g): Bfr du (%.6g %.6g %.6g) dv "
                                "(%.6g %.6g %.6g), Far du (%.6g %.6g %.6g) dv (%.6g %.6g %.6g)",
                                ptex, u, v, b.Du[0], b.Du[1], b.Du[2], b.Dv[0], b.Dv[1], b.Dv[2],
                                a.Du[0], a.Du[1], a.Du[2], a.Dv[0], a.Dv[1], a.Dv[2]);
                        }
                    }
                }
        }
    }

    // Limit-mask oracle: refine uniformly until every semi-sharp feature has
    // decayed, then Far::PrimvarRefiner::Limit gives exact limit positions
    // (and, in smooth neighbourhoods, limit normals) at the refined vertices
    // that sit on ptex corners, edge midpoints and face centres.  Darts are
    // left out: Sdc's dart limit mask is the smooth one, which is not exact
    // there (1e-4..1e-3 on dart_grid / dart_v5), while Bfr and Far converge;
    // so are interior valence-2 vertices, for the same kind of reason.
    double max_sharp = 0;
    for (float x : m.crease_sharpness)
        if (x < 10)
            max_sharp = std::fmax(max_sharp, x);
    for (float x : m.corner_sharpness)
        if (x < 10)
            max_sharp = std::fmax(max_sharp, x);
    const int levels = std::max(1, std::min(6, (int)std::ceil(max_sharp) + 1));
    std::unique_ptr<osdref::Far::TopologyRefiner> ref = osdref::make_refiner(m);
    osdref::Far::TopologyRefiner::UniformOptions uniform(levels);
    uniform.fullTopologyInLastLevel = true;
    ref->RefineUniform(uniform);
    const osdref::Far::TopologyLevel &l0 = ref->GetLevel(0), &ll = ref->GetLevel(levels);
    std::vector<std::vector<Point3>> lv(levels + 1);
    lv[0].resize(m.vertex_count());
    for (int v = 0; v < m.vertex_count(); v++)
        for (int c = 0; c < 3; c++)
            lv[0][v].p[c] = m.positions[3 * v + c];
    osdref::Far::PrimvarRefinerReal<double> primvar(*ref);
    for (int l = 1; l <= levels; l++) {
        lv[l].resize(ref->GetLevel(l).GetNumVertices());
        Point3 *src = lv[l - 1].data(), *dst = lv[l].data();
        primvar.Interpolate(l, src, dst);
    }
    std::vector<Point3> lp(ll.GetNumVertices()), t1(lp.size()), t2(lp.size());
    {
        Point3 *src = lv[levels].data(), *pos = lp.data(), *tan1 = t1.data(), *tan2 = t2.data();
        primvar.Limit(src, pos, tan1, tan2);
    }
    auto descend = [&](osdref::Far::Index v) {
        for (int l = 1; l < levels && v != osdref::Far::INDEX_INVALID; l++)
            v = ref->GetLevel(l).GetVertexChildVertex(v);
        return v;
    };
    double ev_angle = 0, ev_pos = 0, reg_angle = 0, far_oracle = 0, crease_angle = 0;
    int crease_count = 0, crease_approach = 0;
    int ev_count = 0, ev_pos_count = 0, reg_count = 0, ev_reported = 0;
    for (int f = 0; f < bfr.face_count(); f++) {
        if (!bfr.has_surface(f))
            continue;
        osdref::Far::ConstIndexArray fv = l0.GetFaceVertices(f), fe = l0.GetFaceEdges(f);
        int n = fv.size();
        struct Probe {
            int quad;
            double s, t;
            osdref::Far::Index v1; // level-1 vertex
            int corner;            // ptex corner 0..3, or -1
        };
        std::vector<Probe> probes;
        if (n == 4) {
            const double cs[4][2] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}},
                         es[4][2] = {{0.5, 0}, {1, 0.5}, {0.5, 1}, {0, 0.5}};
            for (int c = 0; c < 4; c++) {
                probes.push_back({0, cs[c][0], cs[c][1], l0.GetVertexChildVertex(fv[c]), c});
                probes.push_back({0, es[c][0], es[c][1], l0.GetEdgeChildVertex(fe[c]), -1});
            }
            probes.push_back({0, 0.5, 0.5, l0.GetFaceChildVertex(f), -1});
        } else {
            for (int k = 0; k < n; k++) {
                probes.push_back({k, 0, 0, l0.GetVertexChildVertex(fv[k]), 0});
                probes.push_back({k, 1, 0, l0.GetEdgeChildVertex(fe[k]), 1});
                probes.push_back({k, 1, 1, l0.GetFaceChildVertex(f), 2});
                probes.push_back({k, 0, 1, l0.GetEdgeChildVertex(fe[(k + n - 1) % n]), 3});
            }
        }
        for (const Probe &pr : probes) {
            osdref::Far::Index v = descend(pr.v1);
            if (v == osdref::Far::INDEX_INVALID || ll.IsVertexNonManifold(v) ||
                ll.IsVertexSemiSharp(v))
                continue;
            int sharp_edges = 0;
            bool semi = false;
            for (osdref::Far::Index e : ll.GetVertexEdges(v)) {
                semi = semi || ll.IsEdgeSemiSharp(e);
                sharp_edges += ll.IsEdgeInfSharp(e) && !ll.IsEdgeBoundary(e);
            }
            if (semi || (sharp_edges == 1 && !ll.IsVertexBoundary(v) && !ll.IsVertexInfSharp(v)))
                continue; // semi-sharp left, or a dart
            if (!ll.IsVertexBoundary(v) && ll.GetVertexFaces(v).size() == 2)
                continue; // valence 2: Sdc's mask is off by 2e-3 (ngon_boundary_vertex_ib0), Bfr is
                          // continuous
            Sample s, fs;
            bfr.eval(f, pr.quad, pr.s, pr.t, s);
            if (dist3(s.P, lp[v].p) > 1e-9 * diag && ev_reported++ < 3)
                std::printf(
                    "  limit mask differs at ptex %d (%g, %g), level-%d vertex %d (%s): %.3g\n",
                    bfr.first_ptex(f) + pr.quad, pr.s, pr.t, levels, (int)v,
                    ll.IsVertexBoundary(v) ? "boundary" : "interior", dist3(s.P, lp[v].p));
            ev_pos = std::fmax(ev_pos, dist3(s.P, lp[v].p));
            ev_pos_count++;
            if (far.eval(bfr.first_ptex(f) + pr.quad, pr.s, pr.t, fs))
                far_oracle = std::fmax(far_oracle, dist3(fs.P, lp[v].p));
            // One face between two boundary edges of a crease-rule vertex
            // (valence-1 corners under edge-only): osd_compare's reference
            // normal, the crease curve's osculating plane built from Bfr
            // positions, against Sdc's crease tangent masks for one face
            // (exact: left eigenvectors), and Bfr's face normals at 2^-k
            // inside (k = 2, 4 .. 10, where Bfr's patches are exact) must
            // approach it.
            int ptex = bfr.first_ptex(f) + pr.quad;
            if (pr.corner >= 0 && corners.crease_curve[ptex][pr.corner] && ll.IsVertexBoundary(v)) {
                double nr[3], nl[3];
                osdref::crease_curve_normal(
                    [&](double uu, double vv, Sample &q) { bfr.eval(f, pr.quad, uu, vv, q); }, pr.s,
                    pr.t, nr);
                cross3(t1[v].p, t2[v].p, nl);
                double a = angle3(nr, nl);
                crease_angle = std::fmax(crease_angle, std::fmin(a, M_PI - a));
                crease_count++;
                double last = HUGE_VAL;
                for (int k = 2; k <= 10; k += 2) {
                    double d = std::ldexp(1.0, -k);
                    Sample q;
                    bfr.eval(f, pr.quad, pr.s == 0 ? d : 1 - d, pr.t == 0 ? d : 1 - d, q);
                    double nq[3];
                    cross3(q.Du, q.Dv, nq);
                    double aq = angle3(nq, nr);
                    crease_approach += !(aq < last);
                    last = aq;
                }
            }
            // Normals in smooth interior neighbourhoods only (elsewhere the
            // per-face normal is one-sided, the limit one is not).
            if (sharp_edges || ll.IsVertexBoundary(v) || ll.IsVertexInfSharp(v) ||
                ll.GetVertexRule(v) != OpenSubdiv::Sdc::Crease::RULE_SMOOTH)
                continue;
            double nb[3], nl[3];
            cross3(s.Du, s.Dv, nb);
            cross3(t1[v].p, t2[v].p, nl);
            if (nb[0] * nl[0] + nb[1] * nl[1] + nb[2] * nl[2] < 0)
                for (double &x : nl)
                    x = -x;
            bool irregular =
                pr.corner >= 0 && !corners.regular[bfr.first_ptex(f) + pr.quad][pr.corner];
            if (irregular) {
                ev_angle = std::fmax(ev_angle, angle3(nb, nl));
                ev_count++;
            } else {
                reg_angle = std::fmax(reg_angle, angle3(nb, nl));
                reg_count++;
            }
        }
    }

    // Darts: osd_compare's reference (osdref::DartReference, the eigen-
    // analysis of the dart's 1-ring matrix measured from OpenSubdiv) against
    // what Bfr converges to, the Aitken extrapolation of its corner values at
    // levels 6, 8 and 10, within the size of the extrapolation step.  Only up
    // to valence 8: beyond, Bfr's error there shrinks too slowly for levels up
    // to 10 to show its limit ((0.611/0.633)^level at valence 16).
    double dart_pos = 0, dart_angle = 0;
    int dart_count = 0, dart_fail = 0;
    {
        std::unique_ptr<osdref::BfrEvaluator> b6, b8;
        std::unique_ptr<osdref::DartReference> dref;
        auto aitken = [](const double *x6, const double *x8, const double *x10, double *out) {
            double dd = 0, dn = 0;
            for (int c = 0; c < 3; c++) {
                dd += (x8[c] - x6[c]) * (x8[c] - x6[c]);
                dn += (x8[c] - x6[c]) * (x10[c] - x8[c]);
            }
            double r = dd > 0 ? dn / dd : 0.0;
            for (int c = 0; c < 3; c++)
                out[c] = x10[c] + (r > 0 && r < 0.9 ? (x10[c] - x8[c]) * r / (1 - r) : 0.0);
            return dist3(out, x10);
        };
        auto unit = [](const Sample &q, double *n) {
            cross3(q.Du, q.Dv, n);
            double l = norm3(n);
            for (int c = 0; c < 3; c++)
                n[c] /= l;
        };
        for (int f = 0; f < bfr.face_count(); f++) {
            if (!bfr.has_surface(f))
                continue;
            int quads = m.face_sizes[f] == 4 ? 1 : m.face_sizes[f];
            for (int k = 0; k < quads; k++) {
                int ptex = bfr.first_ptex(f) + k;
                for (int c = 0; c < 4; c++) {
                    if (!corners.dart[ptex][c])
                        continue;
                    if (!dref) {
                        dref.reset(new osdref::DartReference(m));
                        b6.reset(new osdref::BfrEvaluator(m, 6));
                        b8.reset(new osdref::BfrEvaluator(m, 8));
                    }
                    double P[3], n[3];
                    int v = corners.vertex1[ptex][c];
                    if (!dref->eval(v, P, n) || dref->valence(v) > 8)
                        continue;
                    double u = (c == 1 || c == 2) ? 1 : 0, t = c >= 2 ? 1 : 0;
                    Sample s6, s8, s10;
                    b6->eval(f, k, u, t, s6);
                    b8->eval(f, k, u, t, s8);
                    bfr.eval(f, k, u, t, s10);
                    double Pe[3], n6[3], n8[3], n10[3], ne[3];
                    double widen_p = aitken(s6.P, s8.P, s10.P, Pe);
                    unit(s6, n6);
                    unit(s8, n8);
                    unit(s10, n10);
                    double widen_n = aitken(n6, n8, n10, ne);
                    double dp = dist3(P, Pe), a = angle3(n, ne);
                    a = std::fmin(a, M_PI - a);
                    dart_pos = std::fmax(dart_pos, dp / diag);
                    dart_angle = std::fmax(dart_angle, a);
                    dart_count++;
                    if (!(dp <= std::fmax(1e-6 * diag, widen_p)) ||
                        !(a <= std::fmax(1e-4, widen_n)))
                        dart_fail++;
                }
            }
        }
    }

    std::printf("%s: Bfr vs Far surfaces %ld mismatches; centres: position %.2g (rel %.2g), "
                "derivatives %.2g "
                "(rel %.2g); vertices: position rel %.2g, derivatives rel %.2g; central "
                "differences rel %.2g; "
                "limit masks at level %d: positions (%d) rel %.2g, normals at regular points (%d) "
                "%.2g rad, at irregular "
                "corners (%d) %.2g rad\n",
                path, surface_mismatch, pos_far, pos_far / diag, der_far, der_far / max_d,
                pos_far_v / diag, der_far_v / max_d, der_fd / max_d, levels, ev_pos_count,
                ev_pos / diag, reg_count, reg_angle, ev_count, ev_angle);
    bool semi = false;
    for (float x : m.crease_sharpness)
        semi = semi || (x > 0 && x < 10);
    for (float x : m.corner_sharpness)
        semi = semi || (x > 0 && x < 10);
    const bool chaikin = m.crease_method == 1 && semi;
    std::printf("  Far vs limit masks: positions rel %.2g\n", far_oracle / diag);
    if (dart_count) {
        std::printf("  darts (%d): eigen-analysis vs extrapolated Bfr: position rel %.2g, normal "
                    "%.2g rad, %d beyond the extrapolation step\n",
                    dart_count, dart_pos, dart_angle, dart_fail);
        check(dart_fail == 0, "dart reference vs extrapolated Bfr", dart_fail, 0);
    }
    if (crease_count) {
        std::printf("  one-face crease corners (%d): osculating plane vs Sdc masks %.2g rad, "
                    "Bfr normals inside not approaching it: %d\n",
                    crease_count, crease_angle, crease_approach);
        check(crease_angle <= 1e-9, "crease-curve reference normal vs Sdc crease masks",
              crease_angle, 1e-9);
        check(crease_approach == 0, "Bfr normals inside approach the crease-curve normal",
              crease_approach, 0);
    }
    check(far_oracle <= 1e-7 * diag, "Far positions vs limit masks", far_oracle / diag, 1e-7);
    if (chaikin) {
        // Bfr 3.5 deviates under Chaikin with semi-sharp creases while Far
        // and uniform refinement agree: osd_compare uses Far for such meshes,
        // so only Far is held to the tolerances here.
        std::printf("  creasemethod chaikin: Bfr deviates from Far by %.2g (positions, rel) and "
                    "from the limit "
                    "masks by %.2g; Far is the reference for this mesh\n",
                    pos_far / diag, ev_pos / diag);
        return 0;
    }
    check(surface_mismatch == 0, "Bfr and Far agree on which ptex faces have a surface",
          (double)surface_mismatch, 0);
    check(pos_far <= 1e-9 * diag, "Bfr vs Far positions (centres)", pos_far / diag, 1e-9);
    check(der_far <= 1e-7 * max_d, "Bfr vs Far derivatives (centres)", der_far / max_d, 1e-7);
    check(pos_far_v <= 1e-9 * diag, "Bfr vs Far positions (vertices)", pos_far_v / diag, 1e-9);
    check(der_far_v <= 1e-6 * max_d, "Bfr vs Far derivatives (regular vertices)", der_far_v / max_d,
          1e-6);
    std::printf("  one-sided differences at regular vertices: Bfr rel %.2g, Far rel %.2g\n",
                fd_bfr_v / max_d, fd_far_v / max_d);
    check(fd_bfr_v <= 1e-5 * max_d, "Bfr derivatives vs one-sided differences at vertices",
          fd_bfr_v / max_d, 1e-5);
    if (der_far_v > 1e-6 * max_d)
        std::printf("    worst at %s\n", where_v);
    check(der_fd <= 1e-6 * max_d, "Bfr derivatives vs central differences", der_fd / max_d, 1e-6);
    check(ev_pos <= 1e-9 * diag, "Bfr positions vs limit masks", ev_pos / diag, 1e-9);
    check(reg_angle <= 1e-9, "Bfr normal at regular points vs limit normal", reg_angle, 1e-9);
    check(ev_angle <= 5e-5, "Bfr normal at irregular corners vs limit normal", ev_angle, 5e-5);
    return 0;
}

} // namespace

int main(int argc, char **argv)
{
    if (argc != 2) {
        std::fprintf(stderr, "usage: osd_selfcheck builtin | osd_selfcheck MESH.obj\n");
        return 2;
    }
    if (!std::strcmp(argv[1], "builtin")) {
        check_polygon("pentagon", {0, 0, 4, 0, 5, 3, 2, 5, -1, 3});
        check_polygon("triangle", {0, 0, 4, 0, 1, 3});
        check_grid();
        check_tiling();
    } else {
        int rc = check_mesh(argv[1]);
        if (rc)
            return rc;
    }
    std::printf("%s\n", g_failures ? "FAIL" : "PASS");
    return g_failures ? 1 : 0;
}
