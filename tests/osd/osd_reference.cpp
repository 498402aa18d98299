// OpenSubdiv reference evaluation for the osd.* tests; see osd_reference.h.
#include "osd_reference.h"

#include <opensubdiv/far/patchTableFactory.h>
#include <opensubdiv/far/primvarRefiner.h>
#include <opensubdiv/far/ptexIndices.h>
#include <opensubdiv/far/stencilTable.h>
#include <opensubdiv/far/topologyDescriptor.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace osdref
{

// ---------------------------------------------------------------- OBJ reader

namespace
{

bool parse_index(const std::string &token, int vertex_count, int &out)
{
    // "v", "v/vt", "v//vn", "v/vt/vn": the vertex index is before the first '/'.
    std::string head = token.substr(0, token.find('/'));
    char *end = nullptr;
    long value = std::strtol(head.c_str(), &end, 10);
    if (head.empty() || *end != '\0' || value == 0)
        return false;
    long index = value > 0 ? value - 1 : vertex_count + value;
    if (index < 0)
        return false;
    out = (int)index;
    return true;
}

struct Tag {
    std::string name;
    std::vector<int> ints;
    std::vector<float> floats;
    std::vector<std::string> strings;
};

// shape_utils.cpp parseTag: "t name nI/nF/nS ints floats strings"; a tag
// whose counts are not met is dropped.
bool parse_tag(std::istringstream &in, Tag &tag)
{
    std::string counts;
    if (!(in >> tag.name >> counts))
        return false;
    int ni = 0, nf = 0, ns = 0;
    if (std::sscanf(counts.c_str(), "%d/%d/%d", &ni, &nf, &ns) != 3 || ni < 0 || nf < 0 || ns < 0)
        return false;
    for (int i = 0; i < ni; i++) {
        int v;
        if (!(in >> v))
            return false;
        tag.ints.push_back(v);
    }
    for (int i = 0; i < nf; i++) {
        float v;
        if (!(in >> v))
            return false;
        tag.floats.push_back(v);
    }
    for (int i = 0; i < ns; i++) {
        std::string v;
        if (!(in >> v))
            return false;
        tag.strings.push_back(v);
    }
    return true;
}

} // namespace

bool parse_obj(const std::string &path, RefMesh &mesh, std::string &error)
{
    std::ifstream file(path);
    if (!file) {
        error = "cannot open " + path;
        return false;
    }
    mesh = RefMesh();
    std::vector<Tag> tags;
    std::string line;
    int line_number = 0;
    while (std::getline(file, line)) {
        line_number++;
        std::istringstream in(line);
        std::string kind;
        if (!(in >> kind) || kind[0] == '#')
            continue;
        if (kind == "v") {
            double x, y, z;
            if (!(in >> x >> y >> z)) {
                error = path + ":" + std::to_string(line_number) + ": bad vertex";
                return false;
            }
            mesh.positions.insert(mesh.positions.end(), {x, y, z});
        } else if (kind == "f") {
            std::string token;
            int n = 0;
            while (in >> token) {
                int index;
                if (!parse_index(token, mesh.vertex_count(), index) ||
                    index >= mesh.vertex_count()) {
                    error = path + ":" + std::to_string(line_number) + ": bad face index " + token;
                    return false;
                }
                mesh.face_vertices.push_back(index);
                n++;
            }
            mesh.face_sizes.push_back(n);
        } else if (kind == "t") {
            Tag tag;
            if (parse_tag(in, tag))
                tags.push_back(tag);
        }
    }
    for (const Tag &t : tags) {
        int nf = (int)t.floats.size();
        if (t.name == "crease" && nf > 0) {
            for (size_t j = 0; j + 1 < t.ints.size(); j += 2) {
                // One float for all pairs, or one float per pair.
                float s =
                    (nf > 1 && (size_t)nf * 2 >= t.ints.size()) ? t.floats[j / 2] : t.floats[0];
                mesh.crease_vertices.push_back(t.ints[j]);
                mesh.crease_vertices.push_back(t.ints[j + 1]);
                mesh.crease_sharpness.push_back(std::max(0.0f, s));
            }
        } else if (t.name == "corner" && nf > 0) {
            for (size_t j = 0; j < t.ints.size(); j++) {
                float s = (nf > 1 && (size_t)nf >= t.ints.size()) ? t.floats[j] : t.floats[0];
                mesh.corner_vertices.push_back(t.ints[j]);
                mesh.corner_sharpness.push_back(std::max(0.0f, s));
            }
        } else if (t.name == "hole") {
            for (int f : t.ints)
                mesh.holes.push_back(f);
        } else if (t.name == "interpolateboundary" && !t.ints.empty()) {
            mesh.boundary = t.ints[0];
        } else if (t.name == "creasemethod" && !t.strings.empty()) {
            mesh.crease_method = t.strings[0] == "chaikin" ? 1 : 0;
        } else if (t.name == "smoothtriangles" && !t.strings.empty()) {
            mesh.triangles = t.strings[0] == "smooth" ? 1 : 0;
        }
    }
    return true;
}

CanonicalTags canonical_tags(const RefMesh &mesh)
{
    CanonicalTags tags;
    for (size_t i = 0; i < mesh.crease_sharpness.size(); i++) {
        int a = mesh.crease_vertices[2 * i], b = mesh.crease_vertices[2 * i + 1];
        tags.creases[{std::min(a, b), std::max(a, b)}] = mesh.crease_sharpness[i];
    }
    for (size_t i = 0; i < mesh.corner_sharpness.size(); i++)
        tags.corners[mesh.corner_vertices[i]] = mesh.corner_sharpness[i];
    tags.holes = mesh.holes;
    std::sort(tags.holes.begin(), tags.holes.end());
    tags.holes.erase(std::unique(tags.holes.begin(), tags.holes.end()), tags.holes.end());
    return tags;
}

// ---------------------------------------------------------------- refiner

Sdc::Options sdc_options(const RefMesh &mesh)
{
    Sdc::Options options;
    switch (mesh.boundary) {
    case 0:
        options.SetVtxBoundaryInterpolation(Sdc::Options::VTX_BOUNDARY_NONE);
        break;
    case 2:
        options.SetVtxBoundaryInterpolation(Sdc::Options::VTX_BOUNDARY_EDGE_ONLY);
        break;
    default:
        options.SetVtxBoundaryInterpolation(Sdc::Options::VTX_BOUNDARY_EDGE_AND_CORNER);
        break;
    }
    options.SetCreasingMethod(mesh.crease_method == 1 ? Sdc::Options::CREASE_CHAIKIN
                                                      : Sdc::Options::CREASE_UNIFORM);
    options.SetTriangleSubdivision(mesh.triangles == 1 ? Sdc::Options::TRI_SUB_SMOOTH
                                                       : Sdc::Options::TRI_SUB_CATMARK);
    options.SetFVarLinearInterpolation(Sdc::Options::FVAR_LINEAR_ALL);
    return options;
}

std::unique_ptr<Far::TopologyRefiner> make_refiner(const RefMesh &mesh)
{
    Far::TopologyDescriptor desc;
    desc.numVertices = mesh.vertex_count();
    desc.numFaces = mesh.face_count();
    desc.numVertsPerFace = mesh.face_sizes.data();
    desc.vertIndicesPerFace = mesh.face_vertices.data();
    desc.numCreases = (int)mesh.crease_sharpness.size();
    desc.creaseVertexIndexPairs = mesh.crease_vertices.data();
    desc.creaseWeights = mesh.crease_sharpness.data();
    desc.numCorners = (int)mesh.corner_sharpness.size();
    desc.cornerVertexIndices = mesh.corner_vertices.data();
    desc.cornerWeights = mesh.corner_sharpness.data();
    desc.numHoles = (int)mesh.holes.size();
    desc.holeIndices = mesh.holes.data();
    typedef Far::TopologyRefinerFactory<Far::TopologyDescriptor> Factory;
    Far::TopologyRefiner *refiner =
        Factory::Create(desc, Factory::Options(Sdc::SCHEME_CATMARK, sdc_options(mesh)));
    if (!refiner)
        throw std::runtime_error("OpenSubdiv rejected the topology");
    return std::unique_ptr<Far::TopologyRefiner>(refiner);
}

std::vector<int> ptex_first(const Far::TopologyRefiner &refiner)
{
    Far::PtexIndices ptex(refiner);
    int n = refiner.GetLevel(0).GetNumFaces();
    std::vector<int> first((size_t)n + 1);
    for (int f = 0; f < n; f++)
        first[f] = ptex.GetFaceId(f);
    first[n] = ptex.GetNumFaces();
    return first;
}

// ---------------------------------------------------------------- Bfr

BfrEvaluator::BfrEvaluator(const RefMesh &mesh, int approx_level)
{
    refiner_ = make_refiner(mesh);
    typedef Bfr::RefinerSurfaceFactory<> Factory;
    Factory::Options options;
    options.SetApproxLevelSmooth(approx_level);
    options.SetApproxLevelSharp(approx_level);
    Factory factory(*refiner_, options);

    int n = refiner_->GetLevel(0).GetNumFaces();
    surfaces_.resize(n);
    patch_points_.resize(n);
    valid_.assign(n, 0);
    first_ = ptex_first(*refiner_);
    ptex_count_ = first_[n];
    Bfr::Surface<double>::PointDescriptor desc(3);
    for (int f = 0; f < n; f++) {
        if (!factory.FaceHasLimitSurface(f) || !factory.InitVertexSurface<double>(f, &surfaces_[f]))
            continue;
        valid_[f] = 1;
        patch_points_[f].resize((size_t)surfaces_[f].GetNumPatchPoints() * 3);
        surfaces_[f].PreparePatchPoints(mesh.positions.data(), desc, patch_points_[f].data(), desc);
    }
}

void BfrEvaluator::bfr_coord(int face, int quad, double s, double t, double uv[2]) const
{
    Bfr::Parameterization param = surfaces_[face].GetParameterization();
    if (param.GetType() == Bfr::Parameterization::QUAD) {
        uv[0] = s;
        uv[1] = t;
    } else {
        double st[2] = {s, t};
        param.ConvertNormalizedSubFaceToCoord(quad, st, uv);
    }
}

void BfrEvaluator::eval(int face, int quad, double s, double t, Sample &out) const
{
    const Bfr::Surface<double> &surface = surfaces_[face];
    double uv[2];
    bfr_coord(face, quad, s, t, uv);
    surface.Evaluate(uv, patch_points_[face].data(), Bfr::Surface<double>::PointDescriptor(3),
                     out.P, out.Du, out.Dv);
    if (surface.GetParameterization().GetType() != Bfr::Parameterization::QUAD) {
        // A sub-face spans 0.5 in Bfr's (u,v) and 1 in ptex (s,t).
        for (int i = 0; i < 3; i++) {
            out.Du[i] *= 0.5;
            out.Dv[i] *= 0.5;
        }
    }
}

// ---------------------------------------------------------------- Far

namespace
{

struct Point3 {
    double p[3];
    void Clear()
    {
        p[0] = p[1] = p[2] = 0.0;
    }
    void AddWithWeight(const Point3 &src, double w)
    {
        p[0] += w * src.p[0];
        p[1] += w * src.p[1];
        p[2] += w * src.p[2];
    }
};

} // namespace

FarEvaluator::FarEvaluator(const RefMesh &mesh, int isolation, bool inf_sharp_patch)
{
    refiner_ = make_refiner(mesh);
    Far::PatchTableFactory::Options options(isolation);
    options.SetEndCapType(Far::PatchTableFactory::Options::ENDCAP_GREGORY_BASIS);
    options.SetPatchPrecision<double>();
    options.useInfSharpPatch = inf_sharp_patch;
    refiner_->RefineAdaptive(options.GetRefineAdaptiveOptions());
    table_ = Far::PatchTableFactory::Create(*refiner_, options);

    int refined = refiner_->GetNumVerticesTotal();
    int local = table_->GetNumLocalPoints();
    std::vector<Point3> verts((size_t)refined + (size_t)local);
    for (int v = 0; v < mesh.vertex_count(); v++)
        for (int i = 0; i < 3; i++)
            verts[v].p[i] = mesh.positions[3 * v + i];
    Far::PrimvarRefinerReal<double> primvar(*refiner_);
    Point3 *src = verts.data();
    for (int level = 1; level <= refiner_->GetMaxLevel(); level++) {
        Point3 *dst = src + refiner_->GetLevel(level - 1).GetNumVertices();
        primvar.Interpolate(level, src, dst); // src, dst: lvalues (taken by reference)
        src = dst;
    }
    if (local > 0)
        table_->GetLocalPointStencilTable<double>()->UpdateValues(verts.data(),
                                                                  verts.data() + refined);
    points_.resize(verts.size() * 3);
    for (size_t i = 0; i < verts.size(); i++)
        std::memcpy(&points_[3 * i], verts[i].p, sizeof verts[i].p);
    map_.reset(new Far::PatchMap(*table_));
}

FarEvaluator::~FarEvaluator()
{
    delete table_;
}

bool FarEvaluator::eval(int ptex, double s, double t, Sample &out) const
{
    const Far::PatchTable::PatchHandle *handle = map_->FindPatch(ptex, s, t);
    if (!handle)
        return false;
    double w[20], wu[20], wv[20];
    table_->EvaluateBasis(*handle, s, t, w, wu, wv);
    Far::ConstIndexArray cvs = table_->GetPatchVertices(*handle);
    double scale = table_->GetPatchParam(*handle).NonQuadRoot() ? 0.5 : 1.0;
    for (int i = 0; i < 3; i++)
        out.P[i] = out.Du[i] = out.Dv[i] = 0.0;
    for (int k = 0; k < cvs.size(); k++) {
        const double *p = &points_[3 * (size_t)cvs[k]];
        for (int i = 0; i < 3; i++) {
            out.P[i] += w[k] * p[i];
            out.Du[i] += scale * wu[k] * p[i];
            out.Dv[i] += scale * wv[k] * p[i];
        }
    }
    return true;
}

// ---------------------------------------------------------------- corners

namespace
{

const char *irregular_reason(const Far::TopologyLevel &level, Far::Index v, bool &singular)
{
    singular = false;
    if (v == Far::INDEX_INVALID)
        return "no refined vertex";
    if (level.IsVertexNonManifold(v)) {
        singular = true;
        return "non-manifold vertex";
    }
    int faces = level.GetVertexFaces(v).size();
    Far::ConstIndexArray edges = level.GetVertexEdges(v);
    bool sharp_vertex = level.IsVertexInfSharp(v);
    if (!level.IsVertexBoundary(v)) {
        if (sharp_vertex) {
            singular = true;
            return "infinitely sharp interior vertex";
        }
        int sharp[4], count = 0;
        for (int i = 0; i < edges.size(); i++)
            if (level.IsEdgeInfSharp(edges[i]) && count++ < 4)
                sharp[count - 1] = i;
        if (count == 1)
            return "dart"; // of any valence
        if (faces != 4)
            return "extraordinary vertex";
        if (count == 0)
            return nullptr;
        if (count == 2 && sharp[1] - sharp[0] == 2)
            return nullptr;
        return count == 1 ? "dart" : "sharp corner of creases";
    }
    if (faces == 2) {
        if (sharp_vertex)
            return "infinitely sharp boundary vertex";
        for (int i = 0; i < edges.size(); i++)
            if (!level.IsEdgeBoundary(edges[i]) && level.IsEdgeInfSharp(edges[i]))
                return "sharp edge ending on a boundary";
        return nullptr;
    }
    if (faces == 1)
        return sharp_vertex ? nullptr : "smooth valence-1 boundary corner";
    return "extraordinary boundary vertex";
}

// Whether face `face` of `level` lies alone between two infinitely sharp
// edges at vertex v, which has exactly two (boundary edges are infinitely
// sharp under edge-only) and is not itself sharp: the crease rule applies.
bool one_face_crease_sector(const Far::TopologyLevel &level, Far::Index v, Far::Index face)
{
    if (v == Far::INDEX_INVALID || level.IsVertexInfSharp(v) || level.IsVertexNonManifold(v))
        return false;
    Far::ConstIndexArray edges = level.GetVertexEdges(v);
    int sharp = 0;
    for (int i = 0; i < edges.size(); i++)
        sharp += level.IsEdgeInfSharp(edges[i]);
    if (sharp != 2)
        return false;
    Far::ConstIndexArray fe = level.GetFaceEdges(face);
    int at_v = 0, sharp_at_v = 0;
    for (int i = 0; i < fe.size(); i++) {
        Far::ConstIndexArray ev = level.GetEdgeVertices(fe[i]);
        if (ev[0] == v || ev[1] == v) {
            at_v++;
            sharp_at_v += level.IsEdgeInfSharp(fe[i]);
        }
    }
    return at_v == 2 && sharp_at_v == 2;
}

} // namespace

CornerRegularity classify_corners(const RefMesh &mesh)
{
    std::unique_ptr<Far::TopologyRefiner> refiner = make_refiner(mesh);
    Far::TopologyRefiner::UniformOptions uniform(1);
    uniform.fullTopologyInLastLevel = true; // vertex-face and vertex-edge relations of level 1
    refiner->RefineUniform(uniform);
    const Far::TopologyLevel &l0 = refiner->GetLevel(0);
    const Far::TopologyLevel &l1 = refiner->GetLevel(1);
    std::vector<int> first = ptex_first(*refiner);
    CornerRegularity out;
    out.regular.resize(first.back());
    out.why.resize(first.back());
    out.singular.resize(first.back());
    out.dart.resize(first.back());
    out.crease_curve.resize(first.back());
    out.vertex1.resize(first.back());
    for (int f = 0; f < l0.GetNumFaces(); f++) {
        Far::ConstIndexArray fv = l0.GetFaceVertices(f);
        Far::ConstIndexArray fe = l0.GetFaceEdges(f);
        int n = fv.size();
        Far::ConstIndexArray children = l0.GetFaceChildFaces(f);
        for (int k = 0; k < (n == 4 ? 1 : n); k++) {
            Far::Index corner[4];
            if (n == 4) {
                for (int c = 0; c < 4; c++)
                    corner[c] = l0.GetVertexChildVertex(fv[c]);
            } else {
                Far::ConstIndexArray ek = l0.GetEdgeVertices(fe[k]);
                if (!((ek[0] == fv[k] && ek[1] == fv[(k + 1) % n]) ||
                      (ek[1] == fv[k] && ek[0] == fv[(k + 1) % n])))
                    throw std::runtime_error("face edge order is not the expected one");
                corner[0] = l0.GetVertexChildVertex(fv[k]);
                corner[1] = l0.GetEdgeChildVertex(fe[k]);
                corner[2] = l0.GetFaceChildVertex(f);
                corner[3] = l0.GetEdgeChildVertex(fe[(k + n - 1) % n]);
            }
            for (int c = 0; c < 4; c++) {
                bool singular = false;
                const char *why = irregular_reason(l1, corner[c], singular);
                out.regular[first[f] + k][c] = why == nullptr;
                out.singular[first[f] + k][c] = singular;
                out.dart[first[f] + k][c] = why && !std::strcmp(why, "dart");
                out.why[first[f] + k][c] = why ? why : "";
                out.vertex1[first[f] + k][c] = corner[c];
                // The level-1 face at this corner: child c of a quad, the
                // sub-quad itself for an n-gon.
                Far::Index child = children[n == 4 ? c : k];
                out.crease_curve[first[f] + k][c] =
                    why && !singular && one_face_crease_sector(l1, corner[c], child);
            }
        }
    }
    return out;
}

// ---------------------------------------------------------------- darts

namespace
{

struct Scalar {
    double x;
    void Clear()
    {
        x = 0.0;
    }
    void AddWithWeight(const Scalar &src, double w)
    {
        x += w * src.x;
    }
};

void cross(const double *a, const double *b, double *o)
{
    o[0] = a[1] * b[2] - a[2] * b[1];
    o[1] = a[2] * b[0] - a[0] * b[2];
    o[2] = a[0] * b[1] - a[1] * b[0];
}

// out = w M for the dense m x m matrix M (row i: new point i).
void left_apply(const std::vector<double> &M, int m, const std::vector<double> &w,
                std::vector<double> &out)
{
    out.assign(m, 0.0);
    for (int i = 0; i < m; i++)
        for (int k = 0; k < m; k++)
            out[k] += w[i] * M[(size_t)i * m + k];
}

} // namespace

DartReference::DartReference(const RefMesh &mesh)
{
    refiner_ = make_refiner(mesh);
    refiner_->RefineUniform(Far::TopologyRefiner::UniformOptions(2));
    const Far::TopologyLevel &l1 = refiner_->GetLevel(1);
    std::vector<Point3> p0(mesh.vertex_count()), p1(l1.GetNumVertices());
    for (int v = 0; v < mesh.vertex_count(); v++)
        for (int c = 0; c < 3; c++)
            p0[v].p[c] = mesh.positions[3 * v + c];
    Far::PrimvarRefinerReal<double> primvar(*refiner_);
    Point3 *src = p0.data(), *dst = p1.data();
    primvar.Interpolate(1, src, dst);
    level1_.resize(p1.size() * 3);
    for (size_t i = 0; i < p1.size(); i++)
        std::memcpy(&level1_[3 * i], p1[i].p, sizeof p1[i].p);
}

DartReference::~DartReference() = default;

bool DartReference::eval(int v, double P[3], double n[3]) const
{
    auto it = cache_.find(v);
    if (it == cache_.end()) {
        Result r{};
        r.ok = compute(v, r.P, r.n);
        it = cache_.emplace(v, r).first;
    }
    std::memcpy(P, it->second.P, sizeof it->second.P);
    std::memcpy(n, it->second.n, sizeof it->second.n);
    return it->second.ok;
}

bool DartReference::compute(int v, double P[3], double n_out[3]) const
{
    const Far::TopologyLevel &l1 = refiner_->GetLevel(1);
    if (v == Far::INDEX_INVALID || l1.IsVertexBoundary(v) || l1.IsVertexNonManifold(v) ||
        l1.IsVertexInfSharp(v))
        return false;
    Far::ConstIndexArray edges = l1.GetVertexEdges(v), faces = l1.GetVertexFaces(v);
    int n = faces.size(), sharp_edge = -1, sharp_count = 0;
    bool semi = l1.IsVertexSemiSharp(v);
    for (int i = 0; i < edges.size(); i++) {
        semi = semi || l1.IsEdgeSemiSharp(edges[i]);
        if (l1.IsEdgeInfSharp(edges[i])) {
            sharp_edge = edges[i];
            sharp_count++;
        }
    }
    // A semi-sharp feature would make the ring's matrix change with the level.
    if (sharp_count != 1 || semi || edges.size() != n || n < 3)
        return false;
    auto other = [&](Far::Index e) {
        Far::ConstIndexArray ev = l1.GetEdgeVertices(e);
        return ev[0] == v ? ev[1] : ev[0];
    };
    // The ring from the sharp edge on, face j = (v, e_j, d_j, e_j+1).
    std::vector<Far::Index> ring_e, ring_d, ring_edge, ring_face;
    Far::Index e = sharp_edge;
    for (int j = 0; j < n; j++) {
        Far::Index a = other(e), next = Far::INDEX_INVALID;
        for (int i = 0; i < n && next == Far::INDEX_INVALID; i++) {
            Far::ConstIndexArray fv = l1.GetFaceVertices(faces[i]);
            if (fv.size() != 4)
                return false;
            int c = 0;
            while (c < 4 && fv[c] != v)
                c++;
            if (c < 4 && fv[(c + 1) % 4] == a) {
                ring_face.push_back(faces[i]);
                ring_d.push_back(fv[(c + 2) % 4]);
                Far::Index b = fv[(c + 3) % 4];
                for (int k = 0; k < n; k++)
                    if (other(edges[k]) == b)
                        next = edges[k];
            }
        }
        if (next == Far::INDEX_INVALID)
            return false;
        ring_e.push_back(a);
        ring_edge.push_back(e);
        e = next;
    }
    if (e != sharp_edge)
        return false;
    const int m = 1 + 2 * n;
    std::vector<Far::Index> ring1(m), ring2(m);
    ring1[0] = v;
    ring2[0] = l1.GetVertexChildVertex(v);
    for (int j = 0; j < n; j++) {
        ring1[1 + j] = ring_e[j];
        ring2[1 + j] = l1.GetEdgeChildVertex(ring_edge[j]);
        ring1[1 + n + j] = ring_d[j];
        ring2[1 + n + j] = l1.GetFaceChildVertex(ring_face[j]);
    }
    // M, column k: the child ring's values for an impulse at ring point k.
    std::vector<double> M((size_t)m * m);
    std::vector<Scalar> in(l1.GetNumVertices()), out(refiner_->GetLevel(2).GetNumVertices());
    Far::PrimvarRefinerReal<double> primvar(*refiner_);
    for (int k = 0; k < m; k++) {
        for (Scalar &x : in)
            x.x = 0.0;
        in[ring1[k]].x = 1.0;
        Scalar *src = in.data(), *dst = out.data();
        primvar.Interpolate(2, src, dst);
        for (int i = 0; i < m; i++)
            M[(size_t)i * m + k] = out[ring2[i]].x;
    }
    auto X = [&](int k, int c) { return level1_[3 * (size_t)ring1[k] + c]; };
    // Position: the left eigenvector for 1 (the others decay as 0.66^k at most).
    std::vector<double> w(m, 1.0 / m), t;
    for (int it = 0; it < 3000; it++) {
        left_apply(M, m, w, t);
        w.swap(t);
    }
    for (int c = 0; c < 3; c++) {
        P[c] = 0.0;
        for (int k = 0; k < m; k++)
            P[c] += w[k] * X(k, c);
    }
    // Tangent plane: two weight vectors summing to 0, iterated together and
    // kept orthonormal, span the dominant invariant subspace.
    std::vector<double> a(m, 0.0), b(m, 0.0), ta, tb;
    a[0] = -1.0;
    a[1] = 1.0;
    b[0] = -1.0;
    b[2] = 1.0;
    double last[3] = {0, 0, 0};
    for (int it = 0; it < 200000; it++) {
        left_apply(M, m, a, ta);
        left_apply(M, m, b, tb);
        double sa = 0, sb = 0;
        for (int k = 0; k < m; k++) {
            sa += ta[k];
            sb += tb[k];
        }
        ta[0] -= sa; // removes the eigenvalue-1 component that rounding leaves
        tb[0] -= sb;
        double na = 0;
        for (double x : ta)
            na += x * x;
        na = std::sqrt(na);
        for (double &x : ta)
            x /= na;
        double d = 0;
        for (int k = 0; k < m; k++)
            d += ta[k] * tb[k];
        double nb = 0;
        for (int k = 0; k < m; k++) {
            tb[k] -= d * ta[k];
            nb += tb[k] * tb[k];
        }
        nb = std::sqrt(nb);
        for (double &x : tb)
            x /= nb;
        a.swap(ta);
        b.swap(tb);
        if (it % 50 == 49) {
            double T1[3], T2[3], nn[3];
            for (int c = 0; c < 3; c++) {
                T1[c] = T2[c] = 0.0;
                for (int k = 0; k < m; k++) {
                    T1[c] += a[k] * X(k, c);
                    T2[c] += b[k] * X(k, c);
                }
            }
            cross(T1, T2, nn);
            double l = std::sqrt(nn[0] * nn[0] + nn[1] * nn[1] + nn[2] * nn[2]);
            for (double &x : nn)
                x /= l;
            if (nn[0] * last[0] + nn[1] * last[1] + nn[2] * last[2] < 0)
                for (double &x : nn)
                    x = -x;
            double change = std::sqrt((nn[0] - last[0]) * (nn[0] - last[0]) +
                                      (nn[1] - last[1]) * (nn[1] - last[1]) +
                                      (nn[2] - last[2]) * (nn[2] - last[2]));
            std::memcpy(last, nn, sizeof last);
            if (change < 1e-14)
                break;
        }
    }
    std::memcpy(n_out, last, sizeof last);
    return true;
}

void crease_curve_normal(const std::function<void(double, double, Sample &)> &eval, double u,
                         double v, double out[3])
{
    // The crease's limit curve is a cubic on each side of the vertex with C2
    // contact there, and the face's two edges run along it with the same
    // parameter scale.  With T(h) = P(h) - P(-h), D(h) = P(h) + P(-h) - 2 P(0):
    // 8 T(h) - T(2h) = 12 h P'(0) and 8 D(h) - D(2h) = 4 h^2 P''(0) exactly.
    double su = u == 0 ? 1.0 : -1.0, sv = v == 0 ? 1.0 : -1.0;
    const double h = 0.25;
    Sample s0, a1, b1, a2, b2, inside;
    eval(u, v, s0);
    eval(u + su * h, v, a1);
    eval(u, v + sv * h, b1);
    eval(u + su * 2 * h, v, a2);
    eval(u, v + sv * 2 * h, b2);
    eval(u + su * 1e-7, v + sv * 1e-7, inside);
    double t[3], d[3], face[3];
    for (int c = 0; c < 3; c++) {
        t[c] = 8 * (a1.P[c] - b1.P[c]) - (a2.P[c] - b2.P[c]);
        d[c] = 8 * (a1.P[c] + b1.P[c] - 2 * s0.P[c]) - (a2.P[c] + b2.P[c] - 2 * s0.P[c]);
    }
    out[0] = t[1] * d[2] - t[2] * d[1];
    out[1] = t[2] * d[0] - t[0] * d[2];
    out[2] = t[0] * d[1] - t[1] * d[0];
    face[0] = inside.Du[1] * inside.Dv[2] - inside.Du[2] * inside.Dv[1];
    face[1] = inside.Du[2] * inside.Dv[0] - inside.Du[0] * inside.Dv[2];
    face[2] = inside.Du[0] * inside.Dv[1] - inside.Du[1] * inside.Dv[0];
    double l = std::sqrt(out[0] * out[0] + out[1] * out[1] + out[2] * out[2]);
    double dot = out[0] * face[0] + out[1] * face[1] + out[2] * face[2];
    for (int c = 0; c < 3; c++)
        out[c] /= dot < 0 ? -l : l;
}

} // namespace osdref
