#include "engine/mesh/mesh_builder.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

namespace shapedb::engine {

bool IsDegenerateTriangle(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  const Eigen::Vector3d ab = b - a, ac = c - a, bc = c - b;
  const double twice_area = ab.cross(ac).norm();
  const double longest2 = std::max({ab.squaredNorm(), ac.squaredNorm(), bc.squaredNorm()});
  // Relative test: a sliver whose area is lost in rounding has no usable normal either.
  return !(twice_area > 1e-14 * longest2) || !std::isfinite(twice_area);
}

void MeshBuilder::AddPolygon(std::span<const std::int32_t> indices) {
  ++polygons_;
  for (std::size_t i = 1; i + 1 < indices.size(); ++i) {
    triangles_.push_back(indices[0]);
    triangles_.push_back(indices[i]);
    triangles_.push_back(indices[i + 1]);
  }
}

Result<ImportedMesh> MeshBuilder::Finish(MeshFormat format) {
  if (vertices_.empty()) {
    return Status::InvalidArgument(source_ + ": empty mesh: the file has no vertices");
  }
  ImportedMesh out;
  out.info.format = format;
  out.info.polygons = polygons_;
  const std::size_t nv = vertex_count();
  out.mesh.V = Eigen::Map<const Vertices>(vertices_.data(), static_cast<Eigen::Index>(nv), 3);
  std::vector<double>().swap(vertices_);

  std::size_t kept = 0;
  const std::size_t nt = triangles_.size() / 3;
  for (std::size_t t = 0; t < nt; ++t) {
    const std::int32_t* tri = &triangles_[3 * t];
    bool degenerate = tri[0] == tri[1] || tri[1] == tri[2] || tri[0] == tri[2];
    if (!degenerate) {
      degenerate = IsDegenerateTriangle(out.mesh.V.row(tri[0]).transpose(), out.mesh.V.row(tri[1]).transpose(),
                                        out.mesh.V.row(tri[2]).transpose());
    }
    if (degenerate) continue;
    std::copy(tri, tri + 3, &triangles_[3 * kept]);
    ++kept;
  }
  out.info.triangles = kept;
  out.info.dropped_degenerate = nt - kept;
  if (kept == 0) {
    return Status::InvalidArgument(
        source_ + (nt == 0 ? ": empty mesh: the file has no faces"
                           : ": zero-area mesh: all " + std::to_string(nt) + " triangles are degenerate"));
  }
  out.mesh.F = Eigen::Map<const Triangles>(triangles_.data(), static_cast<Eigen::Index>(kept), 3);
  std::vector<std::int32_t>().swap(triangles_);
  polygons_ = 0;
  return out;
}

}  // namespace shapedb::engine
