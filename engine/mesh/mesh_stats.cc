// Validation of in-memory meshes and the normalization statistics of SPEC 1.2.
#include <Eigen/Geometry>
#include <cmath>
#include <vector>

#include <Eigen/Eigenvalues>

#include "engine/mesh/mesh_builder.h"
#include "shapedb/mesh.h"

namespace shapedb {

Result<std::uint64_t> ValidateMesh(Mesh& mesh, std::string_view source) {
  const std::string src(source);
  if (mesh.V.rows() == 0) return Status::InvalidArgument(src + ": empty mesh: no vertices");
  if (mesh.F.rows() == 0) return Status::InvalidArgument(src + ": empty mesh: no triangles");
  for (Eigen::Index i = 0; i < mesh.V.rows(); ++i) {
    for (int a = 0; a < 3; ++a) {
      if (!std::isfinite(mesh.V(i, a))) {
        return Status::InvalidArgument(src + ": vertex " + std::to_string(i) + " has a non-finite " +
                                       std::string(1, static_cast<char>('x' + a)) + " coordinate");
      }
    }
  }
  const auto nv = static_cast<std::int64_t>(mesh.V.rows());
  Eigen::Index kept = 0;
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f) {
    for (int k = 0; k < 3; ++k) {
      if (mesh.F(f, k) < 0 || mesh.F(f, k) >= nv) {
        return Status::InvalidArgument(src + ": triangle " + std::to_string(f) + " has vertex index " +
                                       std::to_string(mesh.F(f, k)) + ", out of range [0, " + std::to_string(nv - 1) +
                                       "]");
      }
    }
    const auto a = mesh.F(f, 0), b = mesh.F(f, 1), c = mesh.F(f, 2);
    if (a == b || b == c || a == c ||
        engine::IsDegenerateTriangle(mesh.V.row(a).transpose(), mesh.V.row(b).transpose(), mesh.V.row(c).transpose())) {
      continue;
    }
    mesh.F.row(kept++) = mesh.F.row(f);
  }
  const auto dropped = static_cast<std::uint64_t>(mesh.F.rows() - kept);
  if (kept == 0) {
    return Status::InvalidArgument(src + ": zero-area mesh: all " + std::to_string(mesh.F.rows()) +
                                   " triangles are degenerate");
  }
  mesh.F.conservativeResize(kept, 3);
  return dropped;
}

Result<MeshStats> ComputeMeshStats(const Mesh& mesh) {
  if (mesh.V.rows() == 0 || mesh.F.rows() == 0) {
    return Status::InvalidArgument("cannot compute statistics of an empty mesh");
  }
  MeshStats s;
  Eigen::Vector3d weighted = Eigen::Vector3d::Zero();
  const auto corner = [&](Eigen::Index f, int k) -> Eigen::Vector3d { return mesh.V.row(mesh.F(f, k)).transpose(); };
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f) {
    const Eigen::Vector3d a = corner(f, 0), b = corner(f, 1), c = corner(f, 2);
    const double area = 0.5 * (b - a).cross(c - a).norm();
    s.area += area;
    weighted += area * (a + b + c) / 3.0;
  }
  if (!(s.area > 0) || !std::isfinite(s.area)) {
    return Status::InvalidArgument("mesh has no positive, finite surface area");
  }
  s.center = weighted / s.area;

  // Exact second moment of each triangle about the centre: A/12 (sum v v^T + S S^T).
  Eigen::Matrix3d moment = Eigen::Matrix3d::Zero();
  s.bbox_min = Eigen::Vector3d::Constant(HUGE_VAL);
  s.bbox_max = Eigen::Vector3d::Constant(-HUGE_VAL);
  double r2 = 0;
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f) {
    const Eigen::Vector3d a = corner(f, 0) - s.center, b = corner(f, 1) - s.center, c = corner(f, 2) - s.center;
    const double area = 0.5 * (b - a).cross(c - a).norm();
    const Eigen::Vector3d sum = a + b + c;
    moment += (area / 12.0) * (a * a.transpose() + b * b.transpose() + c * c.transpose() + sum * sum.transpose());
    for (const Eigen::Vector3d* p : {&a, &b, &c}) {
      // The farthest point of a triangle from any point is one of its corners.
      r2 = std::max(r2, p->squaredNorm());
      s.bbox_min = s.bbox_min.cwiseMin(*p + s.center);
      s.bbox_max = s.bbox_max.cwiseMax(*p + s.center);
    }
  }
  s.radius = std::sqrt(r2);
  const Eigen::Matrix3d covariance = moment / s.area;
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(covariance);
  // Eigen sorts ascending; we want decreasing variance. Signs are fixed deterministically
  // (largest component positive) and the third axis completes a right-handed frame.
  for (int k = 0; k < 3; ++k) {
    s.axes.col(k) = eig.eigenvectors().col(2 - k);
    s.axis_variances[k] = std::max(0.0, eig.eigenvalues()[2 - k]);
  }
  for (int k = 0; k < 2; ++k) {
    Eigen::Index big = 0;
    s.axes.col(k).cwiseAbs().maxCoeff(&big);
    if (s.axes(big, k) < 0) s.axes.col(k) = -s.axes.col(k);
  }
  s.axes.col(2) = s.axes.col(0).cross(s.axes.col(1)).normalized();
  return s;
}

}  // namespace shapedb
