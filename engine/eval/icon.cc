#include "engine/eval/icon.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>

namespace shapedb::engine {
namespace {

Eigen::Vector3d Centroid(const Mesh& mesh) {
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  double total = 0;
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f) {
    const Eigen::Vector3d a = mesh.V.row(mesh.F(f, 0)), b = mesh.V.row(mesh.F(f, 1)), d = mesh.V.row(mesh.F(f, 2));
    const double area = 0.5 * (b - a).cross(d - a).norm();
    c += area * (a + b + d) / 3.0;
    total += area;
  }
  return total > 0 ? Eigen::Vector3d(c / total) : Eigen::Vector3d(mesh.V.colwise().mean().transpose());
}

// The mesh's vertex covariance eigenvectors, largest variance first.
Eigen::Matrix3d PrincipalAxes(const Mesh& mesh, const Eigen::Vector3d& centroid) {
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (Eigen::Index i = 0; i < mesh.V.rows(); ++i) {
    const Eigen::Vector3d d = mesh.V.row(i).transpose() - centroid;
    cov += d * d.transpose();
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
  Eigen::Matrix3d axes;
  for (int k = 0; k < 3; ++k) axes.col(k) = eig.eigenvectors().col(2 - k);
  return axes;
}

// d rotated by angle toward `toward` (in the plane of the two); d when they are parallel.
Eigen::Vector3d TiltToward(const Eigen::Vector3d& d, const Eigen::Vector3d& toward, double angle) {
  const Eigen::Vector3d perp = toward - toward.dot(d) * d;
  if (perp.norm() < 1e-9) return d;
  return (std::cos(angle) * d + std::sin(angle) * perp.normalized()).normalized();
}

}  // namespace

std::vector<Eigen::Index> RegionVertices(const Mesh& mesh, const SurfaceRegion& region) {
  std::vector<Eigen::Index> in;
  Eigen::Index nearest = 0;
  double best = HUGE_VAL;
  for (Eigen::Index i = 0; i < mesh.V.rows(); ++i) {
    const double d = (mesh.V.row(i).transpose() - region.center).norm();
    if (d <= region.radius) in.push_back(i);
    if (d < best) {
      best = d;
      nearest = i;
    }
  }
  if (in.empty() && mesh.V.rows() > 0) in.push_back(nearest);
  return in;
}

double VisibleFraction(const Mesh& mesh, const View& view, int size, const std::vector<Eigen::Vector3d>& points) {
  if (points.empty()) return 0;
  const std::vector<double> depth = DepthBuffer(mesh, view, size);
  const double tolerance = 0.01 * 2 * view.half_extent;
  std::size_t seen = 0;
  for (const Eigen::Vector3d& p : points) {
    const Projected q = Project(view, size, p);
    const int x = static_cast<int>(std::floor(q.x)), y = static_cast<int>(std::floor(q.y));
    if (x < 0 || y < 0 || x >= size || y >= size) continue;
    // Within the tolerance of the nearest surface on its pixel (or on a neighbouring one: a
    // vertex sits on the edges of its faces, where coverage is decided by pixel centres).
    double nearest = -HUGE_VAL;
    for (int dy = -1; dy <= 1; ++dy) {
      for (int dx = -1; dx <= 1; ++dx) {
        const int xx = x + dx, yy = y + dy;
        if (xx < 0 || yy < 0 || xx >= size || yy >= size) continue;
        nearest = std::max(nearest, depth[static_cast<std::size_t>(yy) * size + xx]);
      }
    }
    if (!std::isfinite(nearest) || q.depth >= nearest - tolerance) ++seen;
  }
  return static_cast<double>(seen) / static_cast<double>(points.size());
}

IconCamera ChooseIconCamera(const Mesh& mesh, const SurfaceRegion& region, int size) {
  const std::vector<Eigen::Index> in = RegionVertices(mesh, region);
  std::vector<Eigen::Vector3d> points;
  points.reserve(in.size());
  std::vector<char> inside(static_cast<std::size_t>(mesh.V.rows()), 0);
  for (Eigen::Index i : in) {
    points.push_back(mesh.V.row(i).transpose());
    inside[static_cast<std::size_t>(i)] = 1;
  }
  const Eigen::Vector3d centroid = Centroid(mesh);
  Eigen::Vector3d outward = region.center - centroid;
  if (outward.norm() < 1e-12) outward = Eigen::Vector3d::UnitZ();
  outward.normalize();
  // 1. The outward normal.
  Eigen::Vector3d n = Eigen::Vector3d::Zero();
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f) {
    if (!inside[static_cast<std::size_t>(mesh.F(f, 0))] && !inside[static_cast<std::size_t>(mesh.F(f, 1))] &&
        !inside[static_cast<std::size_t>(mesh.F(f, 2))]) {
      continue;
    }
    const Eigen::Vector3d a = mesh.V.row(mesh.F(f, 0)), b = mesh.V.row(mesh.F(f, 1)), c = mesh.V.row(mesh.F(f, 2));
    Eigen::Vector3d fn = (b - a).cross(c - a);  // |fn| = 2 x area
    // Orient each face by itself: a soup's faces disagree, the direction from the centroid not.
    if (fn.dot(outward) < 0) fn = -fn;
    n += fn;
  }
  n = n.norm() > 1e-12 ? Eigen::Vector3d(n.normalized()) : outward;
  // 2. The candidates.
  std::vector<Eigen::Vector3d> candidates = {n};
  const Eigen::Matrix3d axes = PrincipalAxes(mesh, centroid);
  const double tilt = 30.0 * M_PI / 180.0;
  for (int k = 0; k < 2; ++k) {
    candidates.push_back(TiltToward(n, axes.col(k), tilt));
    candidates.push_back(TiltToward(n, -axes.col(k), tilt));
  }
  for (int x = -1; x <= 1; ++x) {
    for (int y = -1; y <= 1; ++y) {
      for (int z = -1; z <= 1; ++z) {
        if (x != 0 || y != 0 || z != 0) candidates.push_back(Eigen::Vector3d(x, y, z).normalized());
      }
    }
  }
  // 3. Visibility, then nearness to n.
  std::vector<double> visible(candidates.size());
  const auto view_from = [&](const Eigen::Vector3d& d) {
    View v;
    v.direction = d;
    v.up = axes.col(0).cross(d).norm() > 1e-6 ? Eigen::Vector3d(axes.col(0)) : Eigen::Vector3d(axes.col(1));
    v.center = region.center;
    v.half_extent = region.radius;
    return v;
  };
  for (std::size_t i = 0; i < candidates.size(); ++i) {
    visible[i] = VisibleFraction(mesh, view_from(candidates[i]), std::min(size, 128), points);
  }
  const double best = *std::max_element(visible.begin(), visible.end());
  std::size_t chosen = 0;
  double nearest = -2;
  for (std::size_t i = 0; i < candidates.size(); ++i) {
    if (visible[i] < best - kIconVisibilitySlack) continue;
    const double along = candidates[i].dot(n);
    if (along > nearest + 1e-12) {
      nearest = along;
      chosen = i;
    }
  }
  return IconCamera{view_from(candidates[chosen]), visible[chosen], static_cast<int>(chosen)};
}

}  // namespace shapedb::engine
