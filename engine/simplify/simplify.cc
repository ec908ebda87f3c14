#include "engine/simplify/simplify.h"

#include <OpenMesh/Tools/Decimater/DecimaterT.hh>
#include <OpenMesh/Tools/Decimater/ModNormalFlippingT.hh>
#include <OpenMesh/Tools/Decimater/ModQuadricT.hh>

#include <algorithm>
#include <cmath>
#include <functional>
#include <numeric>
#include <string>

#include "engine/common/stopwatch.h"
#include "engine/mesh/mesh_builder.h"
#include "engine/simplify/distinction_quadric.h"

namespace shapedb::engine {
namespace {

using Decimater = OpenMesh::Decimater::DecimaterT<HalfEdgeMesh>;

// The flip guard: a collapse may not turn a face's normal by more than this (OpenMesh's
// default), or, in the fallback pass that must reach the target, by more than the relaxed one.
constexpr float kFlipDegrees = 90.0f;
constexpr float kRelaxedFlipDegrees = 170.0f;

Status CheckParams(const Mesh& mesh, const SimplifyParams& p) {
  const auto faces = static_cast<std::size_t>(mesh.F.rows());
  if (p.target_faces < 4) {
    return Status::InvalidArgument("a target of " + std::to_string(p.target_faces) +
                                   " faces is too few: at least 4 are needed");
  }
  if (p.target_faces >= faces) {
    return Status::InvalidArgument("a target of " + std::to_string(p.target_faces) + " faces is not below the mesh's " +
                                   std::to_string(faces));
  }
  if (p.weighting == QuadricWeighting::kDistinction) {
    if (p.vertex_weights.size() != static_cast<std::size_t>(mesh.V.rows())) {
      return Status::InvalidArgument(
          "distinction weighting needs one weight per vertex: " + std::to_string(p.vertex_weights.size()) +
          " weights for " + std::to_string(mesh.V.rows()) + " vertices");
    }
    for (std::size_t i = 0; i < p.vertex_weights.size(); ++i) {
      if (!(p.vertex_weights[i] > 0) || !std::isfinite(p.vertex_weights[i])) {
        return Status::InvalidArgument("vertex weight " + std::to_string(i) + " is not positive and finite");
      }
    }
  }
  return Status::OK();
}

// Union-find over vertices: faces sharing a vertex are in one component.
int Root(std::vector<int>& parent, int v) {
  while (parent[static_cast<std::size_t>(v)] != v) {
    parent[static_cast<std::size_t>(v)] = parent[static_cast<std::size_t>(parent[static_cast<std::size_t>(v)])];
    v = parent[static_cast<std::size_t>(v)];
  }
  return v;
}

// Removes whole components, the least area x mean weight first, until at most target faces
// remain (one component is always kept). Components are connected through positions (the
// input vertices `source` maps to), so that a piece joined to another only at a seam goes with
// it and no edge is torn. Returns {components, faces} removed.
std::pair<std::size_t, std::size_t> DropComponents(HalfEdgeMesh& om, OpenMesh::VPropHandleT<double> weight,
                                                   const std::vector<int>& source, std::size_t sources,
                                                   std::size_t target) {
  std::vector<int> parent(sources);
  std::iota(parent.begin(), parent.end(), 0);
  std::size_t live = 0;
  for (const auto f : om.faces()) {
    if (om.status(f).deleted()) continue;
    ++live;
    int first = -1;
    for (const auto v : om.fv_range(f)) {
      const int s = source[static_cast<std::size_t>(v.idx())];
      if (first < 0) {
        first = Root(parent, s);
      } else {
        parent[static_cast<std::size_t>(Root(parent, s))] = first;
        first = Root(parent, first);
      }
    }
  }
  if (live <= target) return {0, 0};
  struct Component {
    int root = 0;
    double score = 0;
    std::vector<HalfEdgeMesh::FaceHandle> faces;
  };
  std::vector<Component> components;
  std::vector<int> slot(sources, -1);
  for (const auto f : om.faces()) {
    if (om.status(f).deleted()) continue;
    const HalfEdgeMesh::VertexHandle v0 = *om.cfv_iter(f);
    const int r = Root(parent, source[static_cast<std::size_t>(v0.idx())]);
    if (slot[static_cast<std::size_t>(r)] < 0) {
      slot[static_cast<std::size_t>(r)] = static_cast<int>(components.size());
      components.push_back(Component{r, 0, {}});
    }
    Component& c = components[static_cast<std::size_t>(slot[static_cast<std::size_t>(r)])];
    std::array<OpenMesh::Vec3d, 3> p;
    double w = 0;
    int k = 0;
    for (const auto v : om.fv_range(f)) {
      p[static_cast<std::size_t>(k++)] = om.point(v);
      w += om.property(weight, v) / 3.0;
    }
    c.score += 0.5 * ((p[1] - p[0]) % (p[2] - p[0])).norm() * w;
    c.faces.push_back(f);
  }
  std::stable_sort(components.begin(), components.end(),
                   [](const Component& a, const Component& b) { return a.score < b.score; });
  std::size_t dropped = 0, dropped_faces = 0;
  for (std::size_t i = 0; i + 1 < components.size() && live > target; ++i) {
    for (const auto f : components[i].faces) om.delete_face(f, /*delete_isolated_vertices=*/true);
    live -= components[i].faces.size();
    dropped_faces += components[i].faces.size();
    ++dropped;
  }
  return {dropped, dropped_faces};
}

// The faces of m that are not degenerate (IsDegenerateTriangle, the rule imports use), and only
// the vertices they use.
Mesh WithoutDegenerateFaces(const Mesh& m, std::vector<int>* source) {
  std::vector<int> index(static_cast<std::size_t>(m.V.rows()), -1);
  std::vector<Eigen::Index> keep_faces;
  int next = 0;
  for (Eigen::Index f = 0; f < m.F.rows(); ++f) {
    if (IsDegenerateTriangle(m.V.row(m.F(f, 0)).transpose(), m.V.row(m.F(f, 1)).transpose(),
                             m.V.row(m.F(f, 2)).transpose())) {
      continue;
    }
    keep_faces.push_back(f);
    for (int k = 0; k < 3; ++k) {
      int& i = index[static_cast<std::size_t>(m.F(f, k))];
      if (i < 0) i = next++;
    }
  }
  Mesh out;
  out.V.resize(next, 3);
  std::vector<int> new_source(static_cast<std::size_t>(next), -1);
  for (Eigen::Index v = 0; v < m.V.rows(); ++v) {
    const int i = index[static_cast<std::size_t>(v)];
    if (i < 0) continue;
    out.V.row(i) = m.V.row(v);
    new_source[static_cast<std::size_t>(i)] = (*source)[static_cast<std::size_t>(v)];
  }
  out.F.resize(static_cast<Eigen::Index>(keep_faces.size()), 3);
  for (std::size_t j = 0; j < keep_faces.size(); ++j) {
    for (int k = 0; k < 3; ++k) {
      out.F(static_cast<Eigen::Index>(j), k) = index[static_cast<std::size_t>(m.F(keep_faces[j], k))];
    }
  }
  *source = std::move(new_source);
  return out;
}

std::size_t LiveFaces(const HalfEdgeMesh& om) {
  std::size_t n = 0;
  for (const auto f : om.faces()) n += !om.status(f).deleted();
  return n;
}

// Collapses toward target with the seams locked and the flip guard at kFlipDegrees; while the
// mesh stays above the target, relaxes the guard, then unlocks the seams (which may then tear:
// the budget comes first). Returns the collapses made.
template <class Module>
std::size_t Decimate(HalfEdgeMesh& om, std::size_t target, const std::vector<HalfEdgeMesh::VertexHandle>& seams,
                     bool* relaxed, bool* unlocked, const std::function<void(Module&)>& setup) {
  Decimater decimater(om);
  // The same guard for both weightings: no collapse may flip a face (OpenMesh's default of
  // 90 degrees), so the comparison is of the error measure alone.
  OpenMesh::Decimater::ModNormalFlippingT<HalfEdgeMesh>::Handle flipping;
  decimater.add(flipping);
  typename Module::Handle quadric;
  decimater.add(quadric);
  setup(decimater.module(quadric));
  decimater.initialize();
  decimater.module(flipping).set_max_normal_deviation(kFlipDegrees);
  std::size_t collapses = decimater.decimate_to_faces(0, target);
  // decimate_to_faces counts the faces deleted so far as present (until garbage collection,
  // which would renumber the vertices): a later pass aims that much higher.
  const auto again = [&] { return decimater.decimate_to_faces(0, target + (om.n_faces() - LiveFaces(om))); };
  if (LiveFaces(om) > target) {
    // Above the target: let collapses turn faces further, then free the seams.
    decimater.module(flipping).set_max_normal_deviation(kRelaxedFlipDegrees);
    *relaxed = true;
    collapses += again();
  }
  if (LiveFaces(om) > target && !seams.empty()) {
    for (const auto v : seams) om.status(v).set_locked(false);
    *unlocked = true;
    collapses += again();
  }
  return collapses;
}

}  // namespace

Result<SimplifiedMesh> SimplifyByQuadrics(const Mesh& mesh, const SimplifyParams& params) {
  SHAPEDB_RETURN_IF_ERROR(CheckParams(mesh, params));
  const Stopwatch time;
  SimplifiedMesh out;
  out.stats.input_faces = static_cast<std::size_t>(mesh.F.rows());
  out.stats.edges_before = CountEdges(WeldByPosition(mesh));
  HalfEdgeBuild build = ToHalfEdgeMesh(mesh);
  out.stats.split_vertices = build.split_vertices;
  HalfEdgeMesh& om = build.mesh;
  OpenMesh::VPropHandleT<double> weight;
  om.add_property(weight);
  for (const auto v : om.vertices()) {
    const int s = build.source_vertex[static_cast<std::size_t>(v.idx())];
    om.property(weight, v) =
        params.weighting == QuadricWeighting::kDistinction ? params.vertex_weights[static_cast<std::size_t>(s)] : 1.0;
  }
  // Seams: where a vertex was copied to let non-manifold faces in, the original and its copies
  // must stay where they are, so that they rejoin in the result; a collapse that moved one of
  // them would tear a non-manifold edge into boundary.
  std::vector<int> copies(static_cast<std::size_t>(mesh.V.rows()), 0);
  for (int s : build.source_vertex) ++copies[static_cast<std::size_t>(s)];
  std::vector<HalfEdgeMesh::VertexHandle> seams;
  for (const auto v : om.vertices()) {
    if (copies[static_cast<std::size_t>(build.source_vertex[static_cast<std::size_t>(v.idx())])] > 1) {
      om.status(v).set_locked(true);
      seams.push_back(v);
    }
  }
  om.request_face_normals();
  om.update_face_normals();
  if (params.weighting == QuadricWeighting::kDistinction) {
    out.stats.collapses = Decimate<ModDistinctionQuadricT<HalfEdgeMesh>>(
        om, params.target_faces, seams, &out.stats.relaxed_flip_guard, &out.stats.unlocked_seams,
        [&](ModDistinctionQuadricT<HalfEdgeMesh>& m) { m.set_weights(weight); });
  } else {
    out.stats.collapses = Decimate<OpenMesh::Decimater::ModQuadricT<HalfEdgeMesh>>(
        om, params.target_faces, seams, &out.stats.relaxed_flip_guard, &out.stats.unlocked_seams,
        [](OpenMesh::Decimater::ModQuadricT<HalfEdgeMesh>& m) { m.unset_max_err(); });
  }
  const auto [components, faces] =
      DropComponents(om, weight, build.source_vertex, static_cast<std::size_t>(mesh.V.rows()), params.target_faces);
  out.stats.dropped_components = components;
  out.stats.dropped_faces = faces;
  std::vector<int> source;
  const Mesh welded = FromHalfEdgeMesh(om, &build.source_vertex, &source);
  out.mesh = WithoutDegenerateFaces(welded, &source);
  if (out.mesh.F.rows() == 0) return Status::Internal("simplification left no face");
  out.source_vertex = std::move(source);
  om.remove_property(weight);
  out.stats.output_faces = static_cast<std::size_t>(out.mesh.F.rows());
  out.stats.output_vertices = static_cast<std::size_t>(out.mesh.V.rows());
  out.stats.edges_after = CountEdges(out.mesh);
  out.stats.seconds = time.Seconds();
  return out;
}

std::vector<double> DistinctionWeights(const std::vector<double>& d) {
  std::vector<double> w(d.size(), 1.0);
  if (d.empty()) return w;
  std::vector<double> sorted = d;
  std::sort(sorted.begin(), sorted.end());
  const double lo = sorted.front(), hi = sorted.back();
  if (!(hi > 0) || !std::isfinite(hi)) return w;
  // Vertices strictly below the value at the kFlattenedFraction quantile are flattened.
  const auto cut = static_cast<std::size_t>(std::floor(kFlattenedFraction * static_cast<double>(sorted.size())));
  const double threshold = sorted[std::min(cut, sorted.size() - 1)];
  const double floor = kWeightFloorFraction * hi;
  for (std::size_t i = 0; i < d.size(); ++i) {
    const double x = d[i] < threshold ? lo : d[i];
    w[i] = std::max(x, floor);
  }
  return w;
}

}  // namespace shapedb::engine
