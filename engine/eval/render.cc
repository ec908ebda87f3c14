#include "engine/eval/render.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Geometry>

namespace shapedb::engine {

RgbImage RenderThumbnail(const Mesh& mesh, int size) {
  RgbImage img(size, size);
  if (mesh.V.rows() == 0 || mesh.F.rows() == 0) return img;
  // Camera: looking down -w from the direction (1, 0.8, 1.3), y up.
  const Eigen::Vector3d w = Eigen::Vector3d(1.0, 0.8, 1.3).normalized();
  const Eigen::Vector3d u = Eigen::Vector3d::UnitY().cross(w).normalized();
  const Eigen::Vector3d v = w.cross(u);
  const Eigen::Vector3d light = (w + 0.5 * v).normalized();
  Eigen::MatrixXd p(mesh.V.rows(), 3);
  for (Eigen::Index i = 0; i < mesh.V.rows(); ++i) {
    const Eigen::Vector3d x = mesh.V.row(i);
    p.row(i) << x.dot(u), x.dot(v), x.dot(w);
  }
  const Eigen::Vector2d lo = p.leftCols(2).colwise().minCoeff(), hi = p.leftCols(2).colwise().maxCoeff();
  const double extent = std::max(hi.x() - lo.x(), hi.y() - lo.y());
  const double scale = extent > 0 ? 0.9 * size / extent : 1.0;
  const Eigen::Vector2d mid = 0.5 * (lo + hi);
  const auto sx = [&](double x) { return (x - mid.x()) * scale + size / 2.0; };
  const auto sy = [&](double y) { return size / 2.0 - (y - mid.y()) * scale; };
  std::vector<double> depth(static_cast<std::size_t>(size) * size, -std::numeric_limits<double>::infinity());
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f) {
    const Eigen::Vector3d a3 = mesh.V.row(mesh.F(f, 0)), b3 = mesh.V.row(mesh.F(f, 1)), c3 = mesh.V.row(mesh.F(f, 2));
    const Eigen::Vector3d n = (b3 - a3).cross(c3 - a3);
    const double nn = n.norm();
    if (nn == 0) continue;
    const auto shade = static_cast<std::uint8_t>(std::lround(60 + 170 * std::abs(n.dot(light)) / nn));
    const double ax = sx(p(mesh.F(f, 0), 0)), ay = sy(p(mesh.F(f, 0), 1)), az = p(mesh.F(f, 0), 2);
    const double bx = sx(p(mesh.F(f, 1), 0)), by = sy(p(mesh.F(f, 1), 1)), bz = p(mesh.F(f, 1), 2);
    const double cx = sx(p(mesh.F(f, 2), 0)), cy = sy(p(mesh.F(f, 2), 1)), cz = p(mesh.F(f, 2), 2);
    const double area = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax);
    if (std::abs(area) < 1e-12) continue;
    const int x0 = std::max(0, static_cast<int>(std::floor(std::min({ax, bx, cx}))));
    const int x1 = std::min(size - 1, static_cast<int>(std::ceil(std::max({ax, bx, cx}))));
    const int y0 = std::max(0, static_cast<int>(std::floor(std::min({ay, by, cy}))));
    const int y1 = std::min(size - 1, static_cast<int>(std::ceil(std::max({ay, by, cy}))));
    for (int y = y0; y <= y1; ++y) {
      for (int x = x0; x <= x1; ++x) {
        const double px = x + 0.5, py = y + 0.5;
        const double l0 = ((bx - px) * (cy - py) - (by - py) * (cx - px)) / area;
        const double l1 = ((cx - px) * (ay - py) - (cy - py) * (ax - px)) / area;
        const double l2 = 1 - l0 - l1;
        if (l0 < 0 || l1 < 0 || l2 < 0) continue;
        const double z = l0 * az + l1 * bz + l2 * cz;
        double& d = depth[static_cast<std::size_t>(y) * size + x];
        if (z <= d) continue;
        d = z;
        img.Set(x, y, shade, shade, static_cast<std::uint8_t>(std::min(255, shade + 20)));
      }
    }
  }
  return img;
}

}  // namespace shapedb::engine
