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
    for (int f = 0; f < l0.GetNumFaces(); f++) {
        Far::ConstIndexArray fv = l0.GetFaceVertices(f);
        Far::ConstIndexArray fe = l0.GetFaceEdges(f);
        int n = fv.size();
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
            }
        }
    }
    return out;
}

} // namespace osdref
