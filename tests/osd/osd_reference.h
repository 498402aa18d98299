// OpenSubdiv reference evaluation for the osd.* tests (C++17, test-only).
//
// Everything here is plain OpenSubdiv 3.5: a control mesh description that
// does not depend on paintbake (RefMesh), a TopologyRefiner built from it
// through Far::TopologyDescriptor, and two independent evaluators of the limit
// surface in ptex coordinates:
//   * BfrEvaluator: Bfr::RefinerSurfaceFactory + Bfr::Surface<double> at the
//     highest approximation levels (10 smooth, 10 sharp); n-gon sub-quad (s,t)
//     is mapped to Bfr's QUAD_SUBFACES (u,v) and derivatives are scaled by 1/2
//     (docs: subdiv-conventions.md section 6).
//   * FarEvaluator: adaptive Far::PatchTable (isolation 10, Gregory end caps,
//     double precision) looked up by ptex face through Far::PatchMap, with the
//     0.5 derivative scale on patches under a non-quad root (section 5).
// The second one exists only to validate the first (osd_selfcheck).
#ifndef PB_TESTS_OSD_REFERENCE_H
#define PB_TESTS_OSD_REFERENCE_H

#include <opensubdiv/bfr/refinerSurfaceFactory.h>
#include <opensubdiv/bfr/surface.h>
#include <opensubdiv/far/patchMap.h>
#include <opensubdiv/far/patchTable.h>
#include <opensubdiv/far/topologyRefiner.h>

#include <array>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <utility>
#include <vector>

namespace osdref
{

namespace Far = OpenSubdiv::Far;
namespace Bfr = OpenSubdiv::Bfr;
namespace Sdc = OpenSubdiv::Sdc;

// Boundary / crease / triangle settings use paintbake's tag numbering
// (interpolateboundary 0 none, 1 edge-and-corner, 2 edge-only; crease 0
// uniform, 1 chaikin; triangles 0 catmark, 1 smooth).
struct RefMesh {
    std::vector<double> positions; // 3 per vertex
    std::vector<int> face_sizes;
    std::vector<int> face_vertices;   // 0-based
    std::vector<int> crease_vertices; // 2 per crease
    std::vector<float> crease_sharpness;
    std::vector<int> corner_vertices;
    std::vector<float> corner_sharpness;
    std::vector<int> holes;
    int boundary = 1;
    int crease_method = 0;
    int triangles = 0;

    int vertex_count() const
    {
        return (int)positions.size() / 3;
    }
    int face_count() const
    {
        return (int)face_sizes.size();
    }
};

// An OBJ reader written from OpenSubdiv's regression/common/shape_utils.cpp
// rules, independent of paintbake's reader (used to cross-check it and by the
// self-check).  Returns false with a message on a malformed file.
bool parse_obj(const std::string &path, RefMesh &mesh, std::string &error);

// Tag content in a canonical form: sharpness per edge (last one wins, as
// Far's setBaseEdgeSharpness does), per vertex, and the hole set.
struct CanonicalTags {
    std::map<std::pair<int, int>, float> creases;
    std::map<int, float> corners;
    std::vector<int> holes;
};
CanonicalTags canonical_tags(const RefMesh &mesh);

Sdc::Options sdc_options(const RefMesh &mesh);
std::unique_ptr<Far::TopologyRefiner> make_refiner(const RefMesh &mesh);

struct Sample {
    double P[3], Du[3], Dv[3];
};

// Ptex numbering from Far::PtexIndices: first ptex id of each face.
std::vector<int> ptex_first(const Far::TopologyRefiner &refiner);

class BfrEvaluator
{
  public:
    BfrEvaluator(const RefMesh &mesh, int approx_level = 10);
    int face_count() const
    {
        return (int)surfaces_.size();
    }
    int ptex_count() const
    {
        return ptex_count_;
    }
    int first_ptex(int face) const
    {
        return first_[face];
    }
    // Bfr::SurfaceFactory::FaceHasLimitSurface (and InitVertexSurface succeeded).
    bool has_surface(int face) const
    {
        return valid_[face] != 0;
    }
    // Limit at ptex (s,t) of sub-quad `quad` of `face` (quad 0 for a quad
    // face); derivatives with respect to (s,t).
    void eval(int face, int quad, double s, double t, Sample &out) const;
    // The Bfr (u,v) the ptex point maps to (for the self-check).
    void bfr_coord(int face, int quad, double s, double t, double uv[2]) const;
    const Far::TopologyRefiner &refiner() const
    {
        return *refiner_;
    }

  private:
    std::unique_ptr<Far::TopologyRefiner> refiner_;
    std::vector<Bfr::Surface<double>> surfaces_;
    std::vector<std::vector<double>> patch_points_;
    std::vector<char> valid_;
    std::vector<int> first_;
    int ptex_count_ = 0;
};

class FarEvaluator
{
  public:
    // inf_sharp_patch: Far's useInfSharpPatch (creases as boundary patches,
    // not isolated).  Without it Far's patches within 2^-isolation of an
    // infinitely sharp crease are approximate; the self-check uses it.
    explicit FarEvaluator(const RefMesh &mesh, int isolation = 10, bool inf_sharp_patch = true);
    ~FarEvaluator();
    // false where Far has no patch (holes, boundary NONE).
    bool eval(int ptex, double s, double t, Sample &out) const;

  private:
    std::unique_ptr<Far::TopologyRefiner> refiner_;
    Far::PatchTable *table_ = nullptr;
    std::unique_ptr<Far::PatchMap> map_;
    std::vector<double> points_; // all refined levels + local points, 3 each
};

// Whether the derivatives at each ptex corner are defined and comparable
// (conventions section 9).  Corner c of ptex face p is (0,0), (1,0), (1,1),
// (0,1) for c = 0..3.  A corner is "regular" when the vertex it lands on after
// one uniform refinement (all faces quads) is manifold and one of:
//   * interior, 4 faces, no infinitely sharp vertex, and 0 infinitely sharp
//     edges or exactly 2 opposite ones (a regular crease);
//   * boundary, 2 faces, no infinitely sharp vertex and no infinitely sharp
//     interior edge;
//   * boundary, 1 face, infinitely sharp vertex (an edge-and-corner or tagged
//     corner: a regular corner patch).
// Everything else (extraordinary valence, n-gon centres, darts, 3+ sharp
// edges, tagged infinitely sharp corners, non-manifold vertices, valence-1
// corners under edge-only) is irregular.  Semi-sharp features decay and do not
// make a corner irregular.
// Among irregular corners, "singular" ones have no normal at all: a
// non-manifold vertex (OpenSubdiv makes it a sharp corner joining sheets) and
// an infinitely sharp interior vertex (a cone point, where the normal of the
// face itself depends on the direction of approach).  Everywhere else the
// face's own (one-sided) normal has a limit at the corner.
struct CornerRegularity {
    std::vector<std::array<bool, 4>> regular;  // per ptex face
    std::vector<std::array<bool, 4>> singular; // irregular and no normal
    // Darts: Sdc's dart limit masks are the smooth ones, not exact, so Bfr's
    // value at the corner still moves with the approximation level (normal by
    // 5.6e-4 rad from level 8 to 10 on dart_grid); osd_compare uses
    // DartReference there.
    std::vector<std::array<bool, 4>> dart;
    // One face between two infinitely sharp (or, under edge-only, boundary)
    // edges of a crease-rule vertex: a valence-1 boundary corner under
    // edge-only, or the one-face side of a crease.  There the normal is the
    // crease curve's osculating plane, which the face's normals approach only
    // as 1/log(1/distance); osd_compare builds that plane from Bfr positions.
    std::vector<std::array<bool, 4>> crease_curve;
    std::vector<std::array<std::string, 4>> why; // why not regular (for messages)
    std::vector<std::array<int, 4>> vertex1;     // the level-1 vertex at the corner
};
CornerRegularity classify_corners(const RefMesh &mesh);

// Exact limit position and normal at darts (a smooth vertex with one
// infinitely sharp edge), from OpenSubdiv's own refinement: the subdivision
// matrix M of the vertex's 1-ring (v, e_j, d_j) at level 1 is measured with
// Far::PrimvarRefiner (impulses at level 1, their values on the child ring at
// level 2), and its left eigenvector for 1 gives the position, its dominant
// two-dimensional left-invariant subspace (block power iteration on weights
// summing to 0) the tangent plane.  Nothing about the dart rule is assumed.
// Bfr cannot give these directly: at darts it applies Sdc's smooth masks at
// level 10, which converge only as (lambda3/lambda2)^level (osd_selfcheck
// compares the two).
class DartReference
{
  public:
    explicit DartReference(const RefMesh &mesh);
    ~DartReference();
    // v: a level-1 vertex (CornerRegularity::vertex1); false unless it is a
    // manifold interior dart surrounded by quads.  n is unit, unoriented.
    bool eval(int v, double P[3], double n[3]) const;
    int valence(int v) const
    {
        return refiner_->GetLevel(1).GetVertexFaces(v).size();
    }

  private:
    bool compute(int v, double P[3], double n[3]) const;
    std::unique_ptr<Far::TopologyRefiner> refiner_;
    std::vector<double> level1_; // positions, 3 per level-1 vertex
    struct Result {
        bool ok;
        double P[3], n[3];
    };
    mutable std::map<int, Result> cache_; // one dart serves all its faces
};

// The osculating-plane normal of the crease curve at a crease_curve corner
// (u,v) of a ptex face, from positions `eval(u, v, sample)` along the face's
// two edges at ptex distances 1/4 and 1/2 (osd_compare.cpp explains why this
// is the limit normal and why the construction is exact), oriented like the
// face's normal 1e-7 inside.  `out` is a unit vector.
void crease_curve_normal(const std::function<void(double, double, Sample &)> &eval, double u,
                         double v, double out[3]);

} // namespace osdref

#endif
