#include "engine/descriptors/sampling.h"

#include <cmath>

#include <gtest/gtest.h>
#include <Eigen/Geometry>

#include "tests/test_util.h"

namespace shapedb::engine {
namespace {

// Five triangles with areas 1 : 2 : 4 : 8 : 0.25 side by side in the plane z = 0.
Mesh UnequalTriangles() {
  Mesh m;
  const double scale[5] = {1, std::sqrt(2.0), 2, std::sqrt(8.0), 0.5};
  m.V.resize(15, 3);
  m.F.resize(5, 3);
  double x = 0;
  for (int t = 0; t < 5; ++t) {
    const double s = scale[t] * std::sqrt(2.0);  // right triangle of legs s has area s^2 / 2
    m.V.row(3 * t) << x, 0, 0;
    m.V.row(3 * t + 1) << x + s, 0, 0;
    m.V.row(3 * t + 2) << x, s, 0;
    m.F.row(t) << 3 * t, 3 * t + 1, 3 * t + 2;
    x += s + 1;
  }
  return m;
}

double TriangleArea(const Mesh& m, int t) {
  const Eigen::Vector3d a = m.V.row(m.F(t, 0)), b = m.V.row(m.F(t, 1)), c = m.V.row(m.F(t, 2));
  return 0.5 * (b - a).cross(c - a).norm();
}

TEST(SamplingTest, EachTriangleGetsItsShareWithinTwo) {
  const Mesh m = UnequalTriangles();
  double total = 0;
  for (int t = 0; t < 5; ++t) total += TriangleArea(m, t);
  for (int n : {16, 100, 1000}) {
    for (std::uint64_t seed = 0; seed < 20; ++seed) {
      const SurfaceSamples s = SampleSurface(m, n, seed);
      std::vector<int> count(5, 0);
      for (std::int32_t t : s.triangles) ++count[static_cast<std::size_t>(t)];
      for (int t = 0; t < 5; ++t) {
        EXPECT_LT(std::abs(count[static_cast<std::size_t>(t)] - n * TriangleArea(m, t) / total), 2.0) << n << " " << t;
      }
    }
  }
}

TEST(SamplingTest, AreaUniformByChiSquare) {
  // Over many seeds, counts per triangle (and per half of each triangle) follow area.
  const Mesh m = UnequalTriangles();
  double total = 0;
  for (int t = 0; t < 5; ++t) total += TriangleArea(m, t);
  const int n = 37, seeds = 400;
  // Cells: each triangle split in two by the line u = v in barycentric terms (equal halves).
  std::vector<double> observed(10, 0), expected(10, 0);
  for (int t = 0; t < 5; ++t)
    expected[static_cast<std::size_t>(2 * t)] = expected[static_cast<std::size_t>(2 * t + 1)] =
        0.5 * TriangleArea(m, t) / total * n * seeds;
  for (int seed = 0; seed < seeds; ++seed) {
    const SurfaceSamples s = SampleSurface(m, n, static_cast<std::uint64_t>(seed));
    for (int i = 0; i < n; ++i) {
      const int t = s.triangles[static_cast<std::size_t>(i)];
      const Eigen::Vector3d a = m.V.row(m.F(t, 0)), b = m.V.row(m.F(t, 1)), c = m.V.row(m.F(t, 2));
      const Eigen::Vector3d p = s.positions.row(i);
      // Right triangle at a with legs along x and y: the half with (p-a).x > (p-a).y.
      const bool first = (p - a).x() > (p - a).y();
      observed[static_cast<std::size_t>(2 * t + (first ? 0 : 1))] += 1;
      // Inside the triangle.
      const Eigen::Vector3d n1 = (b - a).cross(p - a), n2 = (c - b).cross(p - b), n3 = (a - c).cross(p - c);
      EXPECT_GE(n1.z(), -1e-12);
      EXPECT_GE(n2.z(), -1e-12);
      EXPECT_GE(n3.z(), -1e-12);
    }
  }
  double chi2 = 0;
  for (std::size_t k = 0; k < 10; ++k) chi2 += (observed[k] - expected[k]) * (observed[k] - expected[k]) / expected[k];
  // 9 degrees of freedom: P(chi2 > 27.88) = 0.001. Stratification makes the triangle counts
  // less variable than multinomial, never more, so a fair sampler passes comfortably.
  EXPECT_LT(chi2, 27.88);
}

TEST(SamplingTest, DeterministicBySeedWithUnitNormals) {
  const Mesh m = GenerateShape("airplane", 3).value();
  const SurfaceSamples a = SampleSurface(m, 128, 7), b = SampleSurface(m, 128, 7), c = SampleSurface(m, 128, 8);
  EXPECT_EQ(a.positions, b.positions);
  EXPECT_EQ(a.triangles, b.triangles);
  EXPECT_NE(a.positions, c.positions);
  for (Eigen::Index i = 0; i < a.normals.rows(); ++i) {
    EXPECT_NEAR(a.normals.row(i).norm(), 1.0, 1e-12);
    const int t = a.triangles[static_cast<std::size_t>(i)];
    const Eigen::Vector3d p0 = m.V.row(m.F(t, 0)), p1 = m.V.row(m.F(t, 1)), p2 = m.V.row(m.F(t, 2));
    EXPECT_NEAR(std::abs(a.normals.row(i).dot((p1 - p0).cross(p2 - p0).normalized())), 1.0, 1e-9);
  }
  EXPECT_EQ(GeometryHash(m), GeometryHash(m));
  Mesh moved = m;
  moved.V(0, 0) += 1e-9;
  EXPECT_NE(GeometryHash(m), GeometryHash(moved));
}

}  // namespace
}  // namespace shapedb::engine
