#include "engine/distinction/vertex_distinction.h"

#include <algorithm>
#include <cmath>

#include <tbb/parallel_for.h>

namespace shapedb::engine {

std::vector<double> VertexDistinction(const Mesh& mesh, const PointMatrix& points, const std::vector<float>& scores,
                                      double sigma) {
  std::vector<double> out(static_cast<std::size_t>(mesh.V.rows()), 0.0);
  const double inv = 1.0 / (2.0 * sigma * sigma);
  tbb::parallel_for(Eigen::Index{0}, mesh.V.rows(), [&](Eigen::Index v) {
    double num = 0, den = 0, nearest = HUGE_VAL;
    std::size_t nearest_i = 0;
    for (Eigen::Index p = 0; p < points.rows(); ++p) {
      const double d2 = (points.row(p) - mesh.V.row(v)).squaredNorm();
      const double w = std::exp(-d2 * inv);
      num += w * scores[static_cast<std::size_t>(p)];
      den += w;
      if (d2 < nearest) {
        nearest = d2;
        nearest_i = static_cast<std::size_t>(p);
      }
    }
    out[static_cast<std::size_t>(v)] = den > 1e-300 ? num / den : scores[nearest_i];
  });
  return out;
}

std::array<std::uint8_t, 3> HeatColor(double t) {
  t = std::clamp(t, 0.0, 1.0);
  // Piecewise linear through blue, cyan, green, yellow, red.
  static constexpr double kStops[5][3] = {{0, 0, 1}, {0, 1, 1}, {0, 1, 0}, {1, 1, 0}, {1, 0, 0}};
  const double x = t * 4;
  const int i = std::min(3, static_cast<int>(x));
  const double f = x - i;
  std::array<std::uint8_t, 3> c{};
  for (int k = 0; k < 3; ++k) {
    c[static_cast<std::size_t>(k)] =
        static_cast<std::uint8_t>(std::lround(255 * (kStops[i][k] + f * (kStops[i + 1][k] - kStops[i][k]))));
  }
  return c;
}

std::vector<std::array<std::uint8_t, 3>> HeatColors(const std::vector<double>& scores) {
  std::vector<std::array<std::uint8_t, 3>> out;
  if (scores.empty()) return out;
  const auto [lo, hi] = std::minmax_element(scores.begin(), scores.end());
  const double span = *hi - *lo;
  out.reserve(scores.size());
  for (double s : scores) out.push_back(HeatColor(span > 0 ? (s - *lo) / span : 0.5));
  return out;
}

}  // namespace shapedb::engine
