// osd_compare: judges paintbake's split and dice against OpenSubdiv 3.5.
//
//   osd_compare MESH.obj --rate N [--vertices]          compare, exit 0 / 1
//   osd_compare MESH.obj --rate N [--vertices] --print  OpenSubdiv's values in
//                                                       `paintbake dice` format
//   [--reference bfr|far]                               force the reference
//
// What it checks, for one mesh, one rate N and one sampling mode:
//  1. Input.  The mesh is read with pb_mesh_read_obj, and OpenSubdiv is given
//     exactly that topology and those tags (Far::TopologyDescriptor, Sdc
//     options from mesh->settings).  The file is also read by an independent
//     reader written from OpenSubdiv's shape_utils rules (osd_reference.cpp);
//     positions, faces, creases, corners, holes and the three settings must
//     agree, so a reader bug cannot hide behind "both sides saw the same mesh".
//  2. Split.  Far::PtexIndices' first ptex id of every control face equals
//     pb_subdiv_ptex_face(face, 0); every (face, quad) <-> ptex round trip and
//     the quad counts agree.  The ptex faces Bfr has no surface for (holes;
//     under interpolateboundary 0 the faces touching a boundary) are exactly
//     those pb_subdiv_ptex_has_surface() says have none.
//  3. Dice.  Every ptex face with a surface is diced with pb_subdiv_dice at
//     rate N: centres ((i+.5)/N, (j+.5)/N) or vertices (i/N, j/N), v outer,
//     u inner (pb_grid_point_uv must give the same (u,v) bit for bit).  The
//     reference is Bfr::Surface<double> at approximation level 10 for smooth
//     and sharp features, with n-gon sub-quad (s,t) mapped to QUAD_SUBFACES
//     and derivatives scaled by 1/2 (conventions section 6).  Exception: with
//     creasemethod chaikin and semi-sharp tags the reference is an adaptive
//     Far::PatchTable (isolation 10, infinitely sharp patches, double
//     precision, derivatives x0.5 under non-quad roots), because Bfr 3.5
//     deviates there (osd_selfcheck measures it; Far matches uniform
//     refinement + limit masks).  --reference bfr|far overrides.  Tolerances:
//       position    |P - P_osd|       <= 1e-6 * control-mesh bbox diagonal
//       derivatives |dP/du - osd|, |dP/dv - osd|
//                                     <= 1e-5 * largest |dP/du|,|dP/dv| OpenSubdiv
//                                        gives on the compared points of the mesh
//       normal      |N - N_osd|       <= 1e-5, N_osd = unit(dP/du x dP/dv)
//     everywhere, except at grid vertices on a ptex corner whose vertex is
//     irregular (conventions section 9), where derivatives are undefined:
//     (0,0) of an n-gon sub-quad or any corner of a quad on an extraordinary
//     or non-manifold vertex, a dart, a sharp corner of creases, a tagged
//     infinitely sharp corner, a valence-1 corner under edge-only, and (1,1)
//     of every n-gon sub-quad (the face point).  See classify_corners() in
//     osd_reference.h for the exact rule.  There positions are still compared
//     with the same tolerance, derivatives are not, and the normal direction
//     is compared with an angle tolerance of kIrregularNormalAngle (OpenSubdiv's
//     per-face normal at level 10 against paintbake's limit normal; on a crease
//     or boundary that is the one-sided normal of the face's own sheet).  At
//     "singular" corners, a non-manifold vertex or an infinitely sharp interior
//     vertex (a cone point), no normal exists and only positions are compared.
//     At a face alone between the two sharp edges of a crease-rule vertex (a
//     valence-1 corner under edge-only, the one-face side of a crease) the
//     face's normals reach their limit only as 1/log(1/distance), and the
//     reference is the crease curve's osculating plane built from Bfr
//     positions along the face's two edges (see crease_curve_normal).
//     Elsewhere, where OpenSubdiv's own derivatives at the corner are
//     degenerate (|dP/du x dP/dv| < kIllConditioned * largest^2, or NaN:
//     valence-2 vertices), its normal there is noise, and the reference
//     normal is the face's normal 1e-7 inside the corner, where Bfr evaluates
//     its level-10 patch.
//     At darts (one infinitely sharp edge ending at the vertex) Sdc's limit
//     masks are the smooth ones, not exact, so Bfr's corner value still moves
//     with the approximation level (dart_v5: position by 6e-5 from level 8 to
//     10, normal by 4e-3), converging as (lambda3/lambda2)^level of the
//     dart's ring matrix, too slowly at high valence for any extrapolation
//     from levels <= 10 (0.965 per level at valence 16).  The reference
//     there is osdref::DartReference: the eigen-analysis of that matrix,
//     measured from OpenSubdiv's refinement, with the usual tolerances;
//     osd_selfcheck checks it against the Aitken extrapolation of Bfr at
//     levels 6, 8 and 10 up to valence 8.  (Darts it cannot analyse, of
//     valence 2, keep that extrapolation, with the tolerance widened to the
//     size of its step where that is larger.)
//  Micropolygon centres never fall on a corner, so in centres mode nothing is
//  skipped.
//
// The harness itself is validated by osd_selfcheck (ctest osd.selfcheck.*),
// which does not use paintbake: Bfr against central and one-sided differences
// of its own positions, against an adaptive Far::PatchTable, against exact
// limit masks after uniform refinement (positions, and normals in smooth
// neighbourhoods), against the pentagon/triangle values of conventions
// section 7, a tilted planar grid (linear precision) and the QUAD_SUBFACES
// tiling of section 6.
#include "osd_reference.h"

extern "C" {
#include "paintbake/mesh.h"
#include "paintbake/subdiv.h"
}

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <map>
#include <memory>
#include <string>
#include <vector>

namespace
{

const double kPositionTolerance = 1e-6;   // x bounding-box diagonal
const double kDerivativeTolerance = 1e-5; // x largest derivative magnitude
const double kNormalTolerance = 1e-5;     // unit vectors
// Radians, between paintbake's normal and OpenSubdiv's at irregular corners.
// Bfr's normal there comes from a level-10 Gregory patch; osd_selfcheck
// measures its distance to the exact limit normal (Far::PrimvarRefiner::Limit
// tangents after uniform refinement): at most 2.5e-5 rad over the test meshes
// (character, catmark_pyramid_creases0), 2e-6 without semi-sharp creases.
const double kIrregularNormalAngle = 1e-4;
// |dP/du x dP/dv| below this x (largest derivative)^2 at an irregular corner
// makes OpenSubdiv's normal there noise (catmark_tent's valence-1 edge-only
// corners: Bfr's corner normal is 0.52 rad off the limit of its own normals).
const double kIllConditioned = 1e-3;

struct Worst {
    const char *name;
    double error = 0.0;     // absolute
    double tolerance = 0.0; // absolute
    double scale = 1.0;     // what the relative error is relative to
    int ptex = -1;
    double u = 0.0, v = 0.0;
    long failures = 0;
    long count = 0;

    explicit Worst(const char *n) : name(n) {}
    // `widen`: a larger tolerance for this point (extrapolated darts).
    void add(double e, int p, double uu, double vv, double widen = 0.0)
    {
        count++;
        if (!(e <= std::fmax(tolerance, widen))) // NaN fails
            failures++;
        if (ptex < 0 || (!std::isnan(error) && !(e <= error))) {
            error = e;
            ptex = p;
            u = uu;
            v = vv;
        }
    }
    void print() const
    {
        if (count == 0) {
            std::printf("  %-12s no points compared\n", name);
            return;
        }
        std::printf("  %-12s max %.3g (relative %.3g, tolerance %.3g) at ptex %d (u %.9g, v %.9g)"
                    "  %ld/%ld over\n",
                    name, error, error / scale, tolerance / scale, ptex, u, v, failures, count);
    }
};

double dist3(const double *a, const double *b)
{
    double dx = a[0] - b[0], dy = a[1] - b[1], dz = a[2] - b[2];
    return std::sqrt(dx * dx + dy * dy + dz * dz);
}

double norm3(const double *a)
{
    return std::sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
}

void cross3(const double *a, const double *b, double *out)
{
    out[0] = a[1] * b[2] - a[2] * b[1];
    out[1] = a[2] * b[0] - a[0] * b[2];
    out[2] = a[0] * b[1] - a[1] * b[0];
}

osdref::RefMesh ref_mesh_from_pb(const pb_mesh *m)
{
    osdref::RefMesh r;
    r.positions.assign(m->positions, m->positions + 3 * m->vertex_count);
    for (size_t f = 0; f < m->face_count; f++)
        r.face_sizes.push_back((int)pb_mesh_face_size(m, f));
    r.face_vertices.assign(m->face_vertices, m->face_vertices + m->face_offsets[m->face_count]);
    r.crease_vertices.assign(m->crease_vertices, m->crease_vertices + 2 * m->crease_count);
    r.crease_sharpness.assign(m->crease_sharpness, m->crease_sharpness + m->crease_count);
    r.corner_vertices.assign(m->corner_vertices, m->corner_vertices + m->corner_count);
    r.corner_sharpness.assign(m->corner_sharpness, m->corner_sharpness + m->corner_count);
    r.holes.assign(m->hole_faces, m->hole_faces + m->hole_count);
    r.boundary = (int)m->settings.boundary;
    r.crease_method = (int)m->settings.crease_method;
    r.triangles = (int)m->settings.triangles;
    return r;
}

// Returns an empty string when paintbake's reader and the reference reader agree.
std::string compare_meshes(const osdref::RefMesh &pb, const osdref::RefMesh &ref)
{
    char buf[256];
    if (pb.vertex_count() != ref.vertex_count())
        return "vertex count " + std::to_string(pb.vertex_count()) + " vs " +
               std::to_string(ref.vertex_count());
    for (size_t i = 0; i < pb.positions.size(); i++) {
        double a = pb.positions[i], b = ref.positions[i];
        if (!(std::fabs(a - b) <= 1e-12 * std::fmax(1.0, std::fabs(b)))) {
            std::snprintf(buf, sizeof buf, "vertex %zu coordinate %zu: %.17g vs %.17g", i / 3,
                          i % 3, a, b);
            return buf;
        }
    }
    if (pb.face_sizes != ref.face_sizes)
        return "face sizes differ";
    if (pb.face_vertices != ref.face_vertices)
        return "face vertices differ";
    osdref::CanonicalTags a = osdref::canonical_tags(pb), b = osdref::canonical_tags(ref);
    if (a.creases != b.creases)
        return "creases differ (" + std::to_string(a.creases.size()) + " vs " +
               std::to_string(b.creases.size()) + " edges)";
    if (a.corners != b.corners)
        return "corners differ";
    if (a.holes != b.holes)
        return "holes differ";
    if (pb.boundary != ref.boundary || pb.crease_method != ref.crease_method ||
        pb.triangles != ref.triangles) {
        std::snprintf(buf, sizeof buf,
                      "settings differ: boundary %d/%d crease %d/%d triangles %d/%d", pb.boundary,
                      ref.boundary, pb.crease_method, ref.crease_method, pb.triangles,
                      ref.triangles);
        return buf;
    }
    return "";
}

int usage()
{
    std::fprintf(
        stderr,
        "usage: osd_compare MESH.obj --rate N [--vertices] [--print] [--reference bfr|far]\n");
    return 2;
}

} // namespace

int main(int argc, char **argv)
{
    const char *path = nullptr, *reference_name = nullptr;
    long rate = 0;
    bool vertices = false, print = false;
    for (int i = 1; i < argc; i++) {
        if (!std::strcmp(argv[i], "--rate") && i + 1 < argc) {
            char *end;
            rate = std::strtol(argv[++i], &end, 10);
            if (*end || rate < 1 || rate > (long)PB_MAX_DICE_RATE)
                return usage();
        } else if (!std::strcmp(argv[i], "--vertices")) {
            vertices = true;
        } else if (!std::strcmp(argv[i], "--reference") && i + 1 < argc &&
                   (!std::strcmp(argv[i + 1], "bfr") || !std::strcmp(argv[i + 1], "far"))) {
            reference_name = argv[++i];
        } else if (!std::strcmp(argv[i], "--print")) {
            print = true;
        } else if (argv[i][0] != '-' && !path) {
            path = argv[i];
        } else {
            return usage();
        }
    }
    if (!path || rate < 1)
        return usage();

    pb_error err;
    pb_error_clear(&err);
    char message[2048];
    pb_mesh *mesh = nullptr;
    if (pb_mesh_read_obj(path, nullptr, &mesh, &err) != PB_OK) {
        std::fprintf(stderr, "osd_compare: %s\n", pb_error_format(&err, message, sizeof message));
        return 2;
    }
    osdref::RefMesh ref = ref_mesh_from_pb(mesh);
    {
        osdref::RefMesh independent;
        std::string why;
        if (!osdref::parse_obj(path, independent, why)) {
            std::fprintf(stderr, "osd_compare: reference reader: %s\n", why.c_str());
            return 2;
        }
        why = compare_meshes(ref, independent);
        if (!why.empty()) {
            std::printf("FAIL %s: pb_mesh_read_obj disagrees with the reference reader: %s\n", path,
                        why.c_str());
            return 1;
        }
    }

    // The reference: Bfr, except for creasemethod chaikin with semi-sharp
    // features, where Bfr 3.5 is measurably off (osd_selfcheck: 2.8e-4 of the
    // bbox on crease_chain_chaikin, while adaptive Far and uniform refinement
    // + limit masks agree to 1e-16): there adaptive Far::PatchTable is used.
    bool semi_sharp = false;
    for (float x : ref.crease_sharpness)
        semi_sharp = semi_sharp || (x > 0 && x < PB_SHARPNESS_INFINITE);
    for (float x : ref.corner_sharpness)
        semi_sharp = semi_sharp || (x > 0 && x < PB_SHARPNESS_INFINITE);
    bool use_far = ref.crease_method == 1 && semi_sharp;
    if (reference_name)
        use_far = !std::strcmp(reference_name, "far");
    osdref::BfrEvaluator osd(ref);
    std::unique_ptr<osdref::FarEvaluator> far;
    if (use_far)
        far.reset(new osdref::FarEvaluator(ref));
    auto has_surface = [&](int f, int ptex) {
        osdref::Sample s;
        return use_far ? far->eval(ptex, 0.5, 0.5, s) : osd.has_surface(f);
    };
    auto evaluate = [&](int f, int k, int ptex, double u, double v, osdref::Sample &s) {
        if (use_far)
            far->eval(ptex, u, v, s);
        else
            osd.eval(f, k, u, v, s);
    };
    const char *reference_label =
        use_far ? "Far::PatchTable, isolation 10" : "Bfr, approximation level 10";
    const pb_sample_mode mode = vertices ? PB_SAMPLE_VERTICES : PB_SAMPLE_CENTERS;
    const int row = vertices ? (int)rate + 1 : (int)rate;
    const double offset = vertices ? 0.0 : 0.5;
    const char *mode_name = vertices ? "vertices" : "centers";

    if (print) {
        std::printf("# osd_compare reference (OpenSubdiv %d.%d.%d %s): %s --rate %ld%s\n",
                    OPENSUBDIV_VERSION_MAJOR, OPENSUBDIV_VERSION_MINOR, OPENSUBDIV_VERSION_PATCH,
                    reference_label, path, rate, vertices ? " --vertices" : "");
        for (int f = 0; f < osd.face_count(); f++) {
            int quads = ref.face_sizes[f] == 4 ? 1 : ref.face_sizes[f];
            for (int k = 0; k < quads; k++) {
                int ptex = osd.first_ptex(f) + k;
                if (!has_surface(f, ptex)) {
                    std::printf("# hole ptexface %d controlface %d subquad %d\n", ptex, f, k);
                    continue;
                }
                for (int j = 0; j < row; j++)
                    for (int i = 0; i < row; i++) {
                        double u = ((double)i + offset) / (double)rate;
                        double v = ((double)j + offset) / (double)rate;
                        osdref::Sample s;
                        evaluate(f, k, ptex, u, v, s);
                        std::printf("%d %.9g %.9g %.9g %.9g %.9g %.9g %.9g %.9g %.9g %.9g %.9g\n",
                                    ptex, u, v, s.P[0], s.P[1], s.P[2], s.Du[0], s.Du[1], s.Du[2],
                                    s.Dv[0], s.Dv[1], s.Dv[2]);
                    }
            }
        }
        pb_mesh_destroy(mesh);
        return 0;
    }

    long problems = 0;
    pb_subdiv *subdiv = nullptr;
    if (pb_subdiv_create(mesh, &subdiv, &err) != PB_OK) {
        std::fprintf(stderr, "osd_compare: pb_subdiv_create: %s\n",
                     pb_error_format(&err, message, sizeof message));
        pb_mesh_destroy(mesh);
        return 1;
    }

    // Split: ptex numbering, round trips, surfaces.
    if ((int)pb_subdiv_face_count(subdiv) != osd.face_count()) {
        std::printf("split: face count %zu, OpenSubdiv %d\n", pb_subdiv_face_count(subdiv),
                    osd.face_count());
        problems++;
    }
    if ((int)pb_subdiv_quad_count(subdiv) != osd.ptex_count()) {
        std::printf("split: quad count %zu, Far::PtexIndices %d\n", pb_subdiv_quad_count(subdiv),
                    osd.ptex_count());
        problems++;
    }
    long surface_mismatches = 0, without_surface = 0;
    for (int f = 0; f < osd.face_count() && problems == 0; f++) {
        uint32_t quads = ref.face_sizes[f] == 4 ? 1 : (uint32_t)ref.face_sizes[f];
        if (pb_subdiv_face_quad_count(subdiv, (uint32_t)f) != quads) {
            std::printf("split: face %d has %u quads, expected %u\n", f,
                        pb_subdiv_face_quad_count(subdiv, (uint32_t)f), quads);
            problems++;
        }
        for (uint32_t k = 0; k < quads; k++) {
            uint32_t ptex = 0, face = 0, quad = 0;
            uint32_t want = (uint32_t)osd.first_ptex(f) + k;
            if (pb_subdiv_ptex_face(subdiv, (uint32_t)f, k, &ptex, &err) != PB_OK || ptex != want) {
                std::printf("split: face %d quad %u -> ptex %u, Far::PtexIndices says %u\n", f, k,
                            ptex, want);
                problems++;
                continue;
            }
            if (pb_subdiv_ptex_quad(subdiv, want, &face, &quad, &err) != PB_OK ||
                face != (uint32_t)f || quad != k) {
                std::printf("split: ptex %u -> face %u quad %u, expected face %d quad %u\n", want,
                            face, quad, f, k);
                problems++;
            }
            int pb_has = pb_subdiv_ptex_has_surface(subdiv, want) != 0;
            const bool osd_has = has_surface(f, (int)want);
            if (!osd_has)
                without_surface++;
            if (pb_has != (int)osd_has) {
                if (surface_mismatches++ < 10)
                    std::printf("surface: ptex %u (face %d quad %u): paintbake says %s, OpenSubdiv "
                                "says %s\n",
                                want, f, k, pb_has ? "surface" : "none",
                                osd_has ? "surface" : "none");
                problems++;
            }
        }
    }
    if (problems) {
        std::printf("FAIL %s --rate %ld %s: %ld split/surface problems\n", path, rate, mode_name,
                    problems);
        pb_subdiv_destroy(subdiv);
        pb_mesh_destroy(mesh);
        return 1;
    }

    // Bounding-box diagonal of the control points.
    double lo[3] = {HUGE_VAL, HUGE_VAL, HUGE_VAL}, hi[3] = {-HUGE_VAL, -HUGE_VAL, -HUGE_VAL};
    for (size_t i = 0; i < ref.positions.size(); i++) {
        lo[i % 3] = std::fmin(lo[i % 3], ref.positions[i]);
        hi[i % 3] = std::fmax(hi[i % 3], ref.positions[i]);
    }
    const double diagonal = dist3(lo, hi);

    osdref::CornerRegularity corners = osdref::classify_corners(ref);

    // Reference values first (the derivative scale is a max over the mesh).
    struct Point {
        int ptex, face, quad;
        double u, v;
        bool irregular, singular, extrapolated, crease_curve;
        osdref::Sample s;
        double nref[3];          // extrapolated reference normal (darts)
        double widen_p, widen_n; // size of the extrapolation step (darts)
    };
    // Darts: Bfr's corner value still moves with the approximation level
    // (Sdc's dart limit mask is the smooth one), converging only as
    // (lambda3/lambda2)^level: (0.611/0.633)^level at valence 16.  The
    // reference there is osdref::DartReference, the eigen-analysis of the
    // dart's 1-ring matrix as OpenSubdiv refines it (osd_selfcheck checks it
    // against the Aitken extrapolation of Bfr at levels 6, 8, 10 where that
    // converges); the extrapolation itself remains for darts it cannot
    // handle (a valence-2 dart).
    std::unique_ptr<osdref::BfrEvaluator> osd6, osd8;
    std::unique_ptr<osdref::DartReference> darts;
    long darts_extrapolated = 0, darts_exact = 0;
    auto extrapolate = [](const double *x6, const double *x8, const double *x10,
                          double *out) -> double {
        double d1[3], d2[3], dd = 0, dn = 0;
        for (int c = 0; c < 3; c++) {
            d1[c] = x8[c] - x6[c];
            d2[c] = x10[c] - x8[c];
            dd += d1[c] * d1[c];
            dn += d1[c] * d2[c];
        }
        double r = dd > 0 ? dn / dd : 0.0;
        for (int c = 0; c < 3; c++)
            out[c] = x10[c] + (r > 0 && r < 0.9 ? d2[c] * r / (1 - r) : 0.0);
        return dist3(out, x10);
    };
    auto unit_normal = [](const osdref::Sample &q, double *n) {
        cross3(q.Du, q.Dv, n);
        double l = norm3(n);
        for (int c = 0; c < 3; c++)
            n[c] /= l;
    };
    // One face between the two sharp edges of a crease-rule vertex (valence-1
    // boundary corners under edge-only, the one-face side of a crease): the
    // sector's 1-ring matrix has eigenvalue 1/4 twice in a Jordan block (the
    // crease's curvature mode feeds the face's far point), so the face's
    // normals turn toward their limit only as 1/level: Bfr's normal at
    // distance 2^-k inside is off by about C/k (measured: angle x k nearly
    // constant for k = 4..10), and below 2^-10 Bfr evaluates its level-10
    // Gregory end cap, whose corner derivatives both run along the crease,
    // so neither its corner value nor one 1e-7 inside is the limit.  The
    // limit is the crease curve's osculating plane: the Jordan block's
    // eigenvector direction is the curve's second difference a + b - 2v
    // (Sdc's tangent mask for one face), and the curve's tangent lies along
    // the crease.  The curve is a cubic B-spline (the crease rule), a cubic on
    // each side of the vertex with C2 contact there, which Bfr evaluates
    // exactly on the face's two edges away from the corner, so two Richardson
    // steps on its differences there give P' and P'' exactly
    // (osdref::crease_curve_normal).  The plane's sign follows the curvature,
    // so it is oriented like the face's normal 1e-7 inside.
    long crease_curves = 0;
    auto crease_curve_normal = [&](int f, int k, int ptex, double u, double v, double *out) {
        osdref::crease_curve_normal(
            [&](double uu, double vv, osdref::Sample &s) { evaluate(f, k, ptex, uu, vv, s); }, u, v,
            out);
    };
    std::vector<Point> points;
    std::map<std::string, long> skipped;
    for (int f = 0; f < osd.face_count(); f++) {
        int quads = ref.face_sizes[f] == 4 ? 1 : ref.face_sizes[f];
        for (int k = 0; k < quads; k++) {
            int ptex = osd.first_ptex(f) + k;
            if (!has_surface(f, ptex))
                continue;
            for (int j = 0; j < row; j++)
                for (int i = 0; i < row; i++) {
                    Point p;
                    p.ptex = ptex;
                    p.face = f;
                    p.quad = k;
                    p.u = ((double)i + offset) / (double)rate;
                    p.v = ((double)j + offset) / (double)rate;
                    p.irregular = p.singular = p.extrapolated = p.crease_curve = false;
                    p.widen_p = p.widen_n = 0.0;
                    if (vertices && (i == 0 || i == rate) && (j == 0 || j == rate)) {
                        int c = i == 0 ? (j == 0 ? 0 : 3) : (j == 0 ? 1 : 2);
                        if (!corners.regular[ptex][c]) {
                            p.irregular = true;
                            p.singular = corners.singular[ptex][c];
                            p.extrapolated = corners.dart[ptex][c];
                            p.crease_curve = corners.crease_curve[ptex][c];
                            skipped[corners.why[ptex][c]]++;
                        }
                    }
                    evaluate(f, k, ptex, p.u, p.v, p.s);
                    double dart_P[3], dart_n[3];
                    if (p.extrapolated && !darts)
                        darts.reset(new osdref::DartReference(ref));
                    int corner = (p.u == 0 ? (p.v == 0 ? 0 : 3) : (p.v == 0 ? 1 : 2));
                    if (p.extrapolated &&
                        darts->eval(corners.vertex1[ptex][corner], dart_P, dart_n)) {
                        double face[3];
                        unit_normal(p.s, face);
                        double dot =
                            face[0] * dart_n[0] + face[1] * dart_n[1] + face[2] * dart_n[2];
                        for (int c = 0; c < 3; c++) {
                            p.s.P[c] = dart_P[c];
                            p.nref[c] = dot < 0 ? -dart_n[c] : dart_n[c];
                        }
                        darts_exact++;
                    } else if (p.extrapolated) {
                        if (!osd6) {
                            osd6.reset(new osdref::BfrEvaluator(ref, 6));
                            osd8.reset(new osdref::BfrEvaluator(ref, 8));
                        }
                        osdref::Sample s6, s8, s10;
                        osd6->eval(f, k, p.u, p.v, s6);
                        osd8->eval(f, k, p.u, p.v, s8);
                        osd.eval(f, k, p.u, p.v, s10);
                        double P[3], n6[3], n8[3], n10[3];
                        p.widen_p = extrapolate(s6.P, s8.P, s10.P, P);
                        for (int c = 0; c < 3; c++)
                            p.s.P[c] = P[c];
                        unit_normal(s6, n6);
                        unit_normal(s8, n8);
                        unit_normal(s10, n10);
                        p.widen_n = extrapolate(n6, n8, n10, p.nref);
                        double l = norm3(p.nref);
                        for (double &c : p.nref)
                            c /= l;
                        darts_extrapolated++;
                    }
                    if (p.crease_curve) {
                        crease_curve_normal(p.face, p.quad, p.ptex, p.u, p.v, p.nref);
                        crease_curves++;
                    }
                    points.push_back(p);
                }
        }
    }
    double max_derivative = 0.0;
    for (const Point &p : points)
        if (!p.irregular)
            max_derivative = std::fmax(max_derivative, std::fmax(norm3(p.s.Du), norm3(p.s.Dv)));

    Worst wp("position"), wu("dP/du"), wv("dP/dv"), wn("normal"), wi("irreg normal");
    wp.scale = diagonal;
    wp.tolerance = kPositionTolerance * diagonal;
    wu.scale = wv.scale = max_derivative;
    wu.tolerance = wv.tolerance = kDerivativeTolerance * max_derivative;
    wn.tolerance = kNormalTolerance;
    wi.tolerance = kIrregularNormalAngle;

    pb_dice_workspace *workspace = nullptr;
    if (pb_dice_workspace_create(&workspace, &err) != PB_OK) {
        std::fprintf(stderr, "osd_compare: %s\n", pb_error_format(&err, message, sizeof message));
        return 1;
    }
    const size_t count = pb_grid_point_count((uint32_t)rate, mode);
    std::vector<double> P(3 * count), Du(3 * count), Dv(3 * count), N(3 * count);
    pb_grid grid = {P.data(), Du.data(), Dv.data(), N.data()};
    long degenerate = 0, dice_errors = 0, uv_mismatches = 0, singular_points = 0,
         ill_conditioned = 0;
    for (size_t first = 0; first < points.size(); first += count) {
        const Point &p0 = points[first];
        if (pb_subdiv_dice(subdiv, (uint32_t)p0.ptex, (uint32_t)rate, mode, workspace, &grid,
                           &err) != PB_OK) {
            if (dice_errors++ < 5)
                std::printf("dice: ptex %d: %s\n", p0.ptex,
                            pb_error_format(&err, message, sizeof message));
            continue;
        }
        for (size_t idx = 0; idx < count; idx++) {
            const Point &p = points[first + idx];
            double gu, gv;
            pb_grid_point_uv((uint32_t)rate, mode, idx, &gu, &gv);
            if (gu != p.u || gv != p.v)
                uv_mismatches++;
            const double *pp = &P[3 * idx], *pu = &Du[3 * idx], *pv = &Dv[3 * idx],
                         *pn = &N[3 * idx];
            wp.add(dist3(pp, p.s.P), p.ptex, p.u, p.v, p.widen_p);
            double n[3];
            cross3(p.s.Du, p.s.Dv, n);
            double len = norm3(n);
            if (len > 0.0) // false for NaN too
                for (double &c : n)
                    c /= len;
            if (!p.irregular) {
                wu.add(dist3(pu, p.s.Du), p.ptex, p.u, p.v);
                wv.add(dist3(pv, p.s.Dv), p.ptex, p.u, p.v);
                if (len > 1e-12 * max_derivative * max_derivative)
                    wn.add(dist3(pn, n), p.ptex, p.u, p.v);
                else
                    degenerate++;
            } else if (p.singular) {
                singular_points++;
            } else {
                if (p.extrapolated || p.crease_curve) {
                    for (int c = 0; c < 3; c++)
                        n[c] = p.nref[c];
                } else if (!(len >= kIllConditioned * max_derivative * max_derivative)) {
                    // Near-parallel or vanishing derivatives at the corner
                    // (valence 2, where Bfr's normal is NaN): the direction
                    // of the cross product there is noise, so the reference
                    // is the face's own normal a step of 1e-7 inside the
                    // corner.
                    osdref::Sample q;
                    double du = p.u == 0 ? 1e-7 : -1e-7, dv = p.v == 0 ? 1e-7 : -1e-7;
                    evaluate(p.face, p.quad, p.ptex, p.u + du, p.v + dv, q);
                    cross3(q.Du, q.Dv, n);
                    double l2 = norm3(n);
                    for (double &c : n)
                        c /= l2;
                    ill_conditioned++;
                }
                // Angle between unit vectors, robust near 0: 2 asin(|a-b|/2).
                double pl = norm3(pn);
                double q[3] = {pn[0] / pl, pn[1] / pl, pn[2] / pl};
                double d = dist3(q, n);
                wi.add(pl > 0.0 ? 2.0 * std::asin(std::fmin(1.0, d / 2.0)) : HUGE_VAL, p.ptex, p.u,
                       p.v, p.widen_n);
            }
        }
    }

    long skipped_total = 0;
    for (const auto &kv : skipped)
        skipped_total += kv.second;
    std::printf("%s --rate %ld %s (reference: %s): %d ptex faces (%ld without a surface), %zu "
                "points, bbox diagonal %.6g, "
                "largest derivative %.6g\n",
                path, rate, mode_name, reference_label, osd.ptex_count(), without_surface,
                points.size(), diagonal, max_derivative);
    if (skipped_total) {
        std::printf(
            "  %ld corner points with undefined derivatives (normal direction compared instead):",
            skipped_total);
        for (const auto &kv : skipped)
            std::printf(" %s %ld;", kv.first.c_str(), kv.second);
        std::printf("\n");
    }
    wp.print();
    wu.print();
    wv.print();
    wn.print();
    if (wi.count)
        wi.print();
    if (darts_exact)
        std::printf("  %ld dart corners: reference position and normal from the eigen-analysis of "
                    "OpenSubdiv's dart ring\n",
                    darts_exact);
    if (darts_extrapolated)
        std::printf("  %ld dart corners: reference position and normal extrapolated from Bfr "
                    "levels 6, 8, 10\n",
                    darts_extrapolated);
    if (crease_curves)
        std::printf("  %ld one-face crease corners: reference normal is the crease curve's "
                    "osculating plane from Bfr positions\n",
                    crease_curves);
    if (ill_conditioned)
        std::printf("  %ld irregular corners with ill-conditioned derivatives: reference normal "
                    "taken 1e-7 inside\n",
                    ill_conditioned);
    if (singular_points)
        std::printf("  %ld singular corner points (non-manifold or infinitely sharp interior "
                    "vertex: no normal), "
                    "positions only\n",
                    singular_points);
    if (degenerate)
        std::printf(
            "  %ld points where OpenSubdiv's dP/du x dP/dv vanishes (normal not compared)\n",
            degenerate);
    if (uv_mismatches) {
        std::printf("  pb_grid_point_uv disagrees with (i+offset)/rate at %ld points\n",
                    uv_mismatches);
        problems++;
    }
    if (dice_errors) {
        std::printf("  pb_subdiv_dice failed on %ld ptex faces\n", dice_errors);
        problems++;
    }
    problems += wp.failures + wu.failures + wv.failures + wn.failures + wi.failures;
    std::printf("%s\n", problems ? "FAIL" : "PASS");

    pb_dice_workspace_destroy(workspace);
    pb_subdiv_destroy(subdiv);
    pb_mesh_destroy(mesh);
    return problems ? 1 : 0;
}
