#include "engine/eval/render.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Geometry>

namespace shapedb::engine {
namespace {

// Rasterizes every face of mesh, calling shade_pixel(x, y, face, l0, l1, l2) for each pixel
// where the face is the nearest so far (barycentric weights of its corners 0, 1, 2).
template <class PixelFn>
void Rasterize(const Mesh& mesh, const View& view, int size, std::vector<double>& depth, PixelFn&& shade_pixel) {
  std::vector<Projected> p(static_cast<std::size_t>(mesh.V.rows()));
  for (Eigen::Index i = 0; i < mesh.V.rows(); ++i) {
    p[static_cast<std::size_t>(i)] = Project(view, size, mesh.V.row(i).transpose());
  }
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f) {
    const Projected& a = p[static_cast<std::size_t>(mesh.F(f, 0))];
    const Projected& b = p[static_cast<std::size_t>(mesh.F(f, 1))];
    const Projected& c = p[static_cast<std::size_t>(mesh.F(f, 2))];
    const double area = (b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x);
    if (std::abs(area) < 1e-12) continue;
    const int x0 = std::max(0, static_cast<int>(std::floor(std::min({a.x, b.x, c.x}))));
    const int x1 = std::min(size - 1, static_cast<int>(std::ceil(std::max({a.x, b.x, c.x}))));
    const int y0 = std::max(0, static_cast<int>(std::floor(std::min({a.y, b.y, c.y}))));
    const int y1 = std::min(size - 1, static_cast<int>(std::ceil(std::max({a.y, b.y, c.y}))));
    for (int y = y0; y <= y1; ++y) {
      for (int x = x0; x <= x1; ++x) {
        const double px = x + 0.5, py = y + 0.5;
        const double l0 = ((b.x - px) * (c.y - py) - (b.y - py) * (c.x - px)) / area;
        const double l1 = ((c.x - px) * (a.y - py) - (c.y - py) * (a.x - px)) / area;
        const double l2 = 1 - l0 - l1;
        if (l0 < 0 || l1 < 0 || l2 < 0) continue;
        const double z = l0 * a.depth + l1 * b.depth + l2 * c.depth;
        double& d = depth[static_cast<std::size_t>(y) * size + x];
        if (z <= d) continue;
        d = z;
        shade_pixel(x, y, f, l0, l1, l2);
      }
    }
  }
}

}  // namespace

ViewFrame FrameOf(const View& view) {
  ViewFrame f;
  f.w = view.direction.normalized();
  Eigen::Vector3d up = view.up;
  if (up.cross(f.w).squaredNorm() < 1e-12)
    up = std::abs(f.w.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitZ();
  f.u = up.cross(f.w).normalized();
  f.v = f.w.cross(f.u);
  return f;
}

Projected Project(const View& view, int size, const Eigen::Vector3d& p) {
  const ViewFrame f = FrameOf(view);
  const Eigen::Vector3d d = p - view.center;
  const double scale = size / (2.0 * view.half_extent);
  return Projected{d.dot(f.u) * scale + size / 2.0, size / 2.0 - d.dot(f.v) * scale, d.dot(f.w)};
}

View FitView(const Mesh& mesh, const Eigen::Vector3d& direction) {
  View view;
  view.direction = direction.normalized();
  if (mesh.V.rows() == 0) return view;
  const ViewFrame f = FrameOf(view);
  Eigen::Vector2d lo(HUGE_VAL, HUGE_VAL), hi(-HUGE_VAL, -HUGE_VAL);
  for (Eigen::Index i = 0; i < mesh.V.rows(); ++i) {
    const Eigen::Vector3d x = mesh.V.row(i).transpose();
    const Eigen::Vector2d q(x.dot(f.u), x.dot(f.v));
    lo = lo.cwiseMin(q);
    hi = hi.cwiseMax(q);
  }
  const Eigen::Vector2d mid = 0.5 * (lo + hi);
  const double extent = std::max(hi.x() - lo.x(), hi.y() - lo.y());
  view.center = mid.x() * f.u + mid.y() * f.v;
  view.half_extent = extent > 0 ? extent / (2 * 0.9) : 1.0;
  return view;
}

std::vector<double> DepthBuffer(const Mesh& mesh, const View& view, int size) {
  std::vector<double> depth(static_cast<std::size_t>(size) * size, -std::numeric_limits<double>::infinity());
  Rasterize(mesh, view, size, depth, [](int, int, Eigen::Index, double, double, double) {});
  return depth;
}

RgbImage RenderView(const Mesh& mesh, const View& view, int size,
                    const std::vector<std::array<std::uint8_t, 3>>* colors) {
  RgbImage img(size, size);
  if (mesh.V.rows() == 0 || mesh.F.rows() == 0) return img;
  const ViewFrame frame = FrameOf(view);
  const Eigen::Vector3d light = (frame.w + 0.5 * frame.v).normalized();
  std::vector<double> depth(static_cast<std::size_t>(size) * size, -std::numeric_limits<double>::infinity());
  std::vector<double> lambert(static_cast<std::size_t>(mesh.F.rows()), 0.0);
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f) {
    const Eigen::Vector3d a = mesh.V.row(mesh.F(f, 0)), b = mesh.V.row(mesh.F(f, 1)), c = mesh.V.row(mesh.F(f, 2));
    const Eigen::Vector3d n = (b - a).cross(c - a);
    const double nn = n.norm();
    lambert[static_cast<std::size_t>(f)] = nn > 0 ? std::abs(n.dot(light)) / nn : 0.0;
  }
  Rasterize(mesh, view, size, depth, [&](int x, int y, Eigen::Index f, double l0, double l1, double l2) {
    const double light_amount = lambert[static_cast<std::size_t>(f)];
    if (colors == nullptr) {
      const auto shade = static_cast<std::uint8_t>(std::lround(60 + 170 * light_amount));
      img.Set(x, y, shade, shade, static_cast<std::uint8_t>(std::min(255, shade + 20)));
      return;
    }
    const double k = 0.35 + 0.65 * light_amount;
    std::array<std::uint8_t, 3> rgb{};
    for (std::size_t ch = 0; ch < 3; ++ch) {
      const double c = l0 * (*colors)[static_cast<std::size_t>(mesh.F(f, 0))][ch] +
                       l1 * (*colors)[static_cast<std::size_t>(mesh.F(f, 1))][ch] +
                       l2 * (*colors)[static_cast<std::size_t>(mesh.F(f, 2))][ch];
      rgb[ch] = static_cast<std::uint8_t>(std::clamp(std::lround(k * c), 0L, 255L));
    }
    img.Set(x, y, rgb[0], rgb[1], rgb[2]);
  });
  return img;
}

RgbImage RenderThumbnail(const Mesh& mesh, int size) { return RenderView(mesh, FitView(mesh), size); }

}  // namespace shapedb::engine
