#include "engine/simplify/half_edge_mesh.h"

#include <algorithm>
#include <array>
#include <map>
#include <set>

namespace shapedb::engine {
namespace {

using Position = std::array<double, 3>;

Position At(const Vertices& V, Eigen::Index i) { return {V(i, 0), V(i, 1), V(i, 2)}; }

}  // namespace

Mesh WeldByPosition(const Mesh& mesh, std::vector<int>* remap) {
  std::map<Position, int> index;
  std::vector<int> map(static_cast<std::size_t>(mesh.V.rows()));
  std::vector<Position> kept;
  for (Eigen::Index i = 0; i < mesh.V.rows(); ++i) {
    const auto [it, inserted] = index.emplace(At(mesh.V, i), static_cast<int>(kept.size()));
    if (inserted) kept.push_back(it->first);
    map[static_cast<std::size_t>(i)] = it->second;
  }
  std::set<std::array<int, 3>> seen;
  std::vector<std::array<int, 3>> faces;
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f) {
    const std::array<int, 3> t = {map[static_cast<std::size_t>(mesh.F(f, 0))],
                                  map[static_cast<std::size_t>(mesh.F(f, 1))],
                                  map[static_cast<std::size_t>(mesh.F(f, 2))]};
    if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) continue;
    std::array<int, 3> key = t;
    std::sort(key.begin(), key.end());
    if (!seen.insert(key).second) continue;
    faces.push_back(t);
  }
  Mesh out;
  out.V.resize(static_cast<Eigen::Index>(kept.size()), 3);
  for (std::size_t i = 0; i < kept.size(); ++i) {
    out.V.row(static_cast<Eigen::Index>(i)) << kept[i][0], kept[i][1], kept[i][2];
  }
  out.F.resize(static_cast<Eigen::Index>(faces.size()), 3);
  for (std::size_t f = 0; f < faces.size(); ++f) {
    out.F.row(static_cast<Eigen::Index>(f)) << faces[f][0], faces[f][1], faces[f][2];
  }
  if (remap != nullptr) *remap = std::move(map);
  return out;
}

EdgeCounts CountEdges(const Mesh& mesh) {
  std::map<std::pair<int, int>, int> faces_on;
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f) {
    for (int k = 0; k < 3; ++k) {
      const int a = mesh.F(f, k), b = mesh.F(f, (k + 1) % 3);
      ++faces_on[{std::min(a, b), std::max(a, b)}];
    }
  }
  EdgeCounts c;
  c.edges = faces_on.size();
  for (const auto& [edge, n] : faces_on) {
    if (n == 1) ++c.boundary;
    if (n >= 3) ++c.nonmanifold;
  }
  return c;
}

HalfEdgeBuild ToHalfEdgeMesh(const Mesh& mesh) {
  HalfEdgeBuild out;
  std::vector<int> weld;
  const Mesh welded = WeldByPosition(mesh, &weld);
  out.dropped_faces = static_cast<std::size_t>(mesh.F.rows() - welded.F.rows());
  // Each welded vertex stands for the first input vertex at its position.
  std::vector<int> first_source(static_cast<std::size_t>(welded.V.rows()), -1);
  for (std::size_t i = 0; i < weld.size(); ++i) {
    int& s = first_source[static_cast<std::size_t>(weld[i])];
    if (s < 0) s = static_cast<int>(i);
  }
  HalfEdgeMesh& om = out.mesh;
  std::vector<HalfEdgeMesh::VertexHandle> handle;
  handle.reserve(static_cast<std::size_t>(welded.V.rows()));
  for (Eigen::Index i = 0; i < welded.V.rows(); ++i) {
    handle.push_back(om.add_vertex(HalfEdgeMesh::Point(welded.V(i, 0), welded.V(i, 1), welded.V(i, 2))));
    out.source_vertex.push_back(first_source[static_cast<std::size_t>(i)]);
  }
  // Which vertices of a face get copies, in the order tried: none, one, two, all three.
  static constexpr int kCopyMasks[8] = {0, 1, 2, 4, 3, 6, 5, 7};
  // OpenMesh reports every refused face on its error stream; refusals are expected here.
  const bool was_enabled = omerr().is_enabled();
  omerr().disable();
  for (Eigen::Index f = 0; f < welded.F.rows(); ++f) {
    for (int mask : kCopyMasks) {
      std::array<HalfEdgeMesh::VertexHandle, 3> v;
      for (int k = 0; k < 3; ++k) {
        const int w = welded.F(f, k);
        if (mask & (1 << k)) {
          v[static_cast<std::size_t>(k)] = om.add_vertex(om.point(handle[static_cast<std::size_t>(w)]));
          out.source_vertex.push_back(first_source[static_cast<std::size_t>(w)]);
        } else {
          v[static_cast<std::size_t>(k)] = handle[static_cast<std::size_t>(w)];
        }
      }
      if (om.add_face(v[0], v[1], v[2]).is_valid()) {
        out.split_vertices += static_cast<std::size_t>(__builtin_popcount(static_cast<unsigned>(mask)));
        break;
      }
      // Refused: the copies just made stay unused; they are isolated and deleted below.
    }
  }
  if (was_enabled) omerr().enable();
  // Drop the isolated copies (and any isolated input vertex) so vertex counts mean something.
  om.request_vertex_status();
  om.request_edge_status();
  om.request_halfedge_status();
  om.request_face_status();
  std::vector<HalfEdgeMesh::VertexHandle> isolated;
  for (const HalfEdgeMesh::VertexHandle v : om.vertices()) {
    if (om.is_isolated(v)) isolated.push_back(v);
  }
  if (!isolated.empty()) {
    OpenMesh::VPropHandleT<int> source;
    om.add_property(source);
    for (const HalfEdgeMesh::VertexHandle v : om.vertices()) om.property(source, v) = out.source_vertex[v.idx()];
    for (const HalfEdgeMesh::VertexHandle v : isolated) om.delete_vertex(v, false);
    om.garbage_collection();
    out.source_vertex.assign(om.n_vertices(), -1);
    for (const HalfEdgeMesh::VertexHandle v : om.vertices()) out.source_vertex[v.idx()] = om.property(source, v);
    om.remove_property(source);
  }
  return out;
}

Mesh FromHalfEdgeMesh(const HalfEdgeMesh& om, const std::vector<int>* source_vertex, std::vector<int>* welded_source) {
  Mesh soup;
  std::vector<int> index(om.n_vertices(), -1);
  std::vector<int> source;
  int next = 0;
  for (const HalfEdgeMesh::VertexHandle v : om.vertices()) {
    if (om.status(v).deleted() || om.is_isolated(v)) continue;
    index[v.idx()] = next++;
    if (source_vertex != nullptr) source.push_back((*source_vertex)[v.idx()]);
  }
  soup.V.resize(next, 3);
  for (const HalfEdgeMesh::VertexHandle v : om.vertices()) {
    if (index[v.idx()] < 0) continue;
    const HalfEdgeMesh::Point& p = om.point(v);
    soup.V.row(index[v.idx()]) << p[0], p[1], p[2];
  }
  std::vector<std::array<int, 3>> faces;
  for (const HalfEdgeMesh::FaceHandle f : om.faces()) {
    if (om.status(f).deleted()) continue;
    std::array<int, 3> t{};
    int k = 0;
    for (const HalfEdgeMesh::VertexHandle v : om.fv_range(f)) t[static_cast<std::size_t>(k++)] = index[v.idx()];
    faces.push_back(t);
  }
  soup.F.resize(static_cast<Eigen::Index>(faces.size()), 3);
  for (std::size_t f = 0; f < faces.size(); ++f) {
    soup.F.row(static_cast<Eigen::Index>(f)) << faces[f][0], faces[f][1], faces[f][2];
  }
  std::vector<int> weld;
  Mesh out = WeldByPosition(soup, &weld);
  if (welded_source != nullptr) {
    welded_source->assign(static_cast<std::size_t>(out.V.rows()), -1);
    for (std::size_t i = 0; i < weld.size(); ++i) {
      int& s = (*welded_source)[static_cast<std::size_t>(weld[i])];
      if (s < 0 && !source.empty()) s = source[i];
    }
  }
  return out;
}

}  // namespace shapedb::engine
