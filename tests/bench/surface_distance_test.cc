// The simplification bench's surface distances (bench/surface_distance.h) against cases with
// known answers.
#include <gtest/gtest.h>

#include "bench/surface_distance.h"
#include "engine/generator/primitives.h"

namespace shapedb::bench {
namespace {

// A flat square [0, 1]^2 at height z, as an n x n grid of quads.
Mesh Square(double z, int n) {
  Mesh m;
  m.V.resize((n + 1) * (n + 1), 3);
  for (int i = 0; i <= n; ++i) {
    for (int j = 0; j <= n; ++j) m.V.row(i * (n + 1) + j) << static_cast<double>(i) / n, static_cast<double>(j) / n, z;
  }
  m.F.resize(2 * n * n, 3);
  int f = 0;
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) {
      const int a = i * (n + 1) + j, b = a + 1, c = a + n + 1, d = c + 1;
      m.F.row(f++) << a, c, b;
      m.F.row(f++) << b, c, d;
    }
  }
  return m;
}

TEST(PointTriangleDistanceTest, EveryRegionOfTheTriangle) {
  const Eigen::Vector3d a(0, 0, 0), b(1, 0, 0), c(0, 1, 0);
  EXPECT_DOUBLE_EQ(PointTriangleDistance({0.2, 0.2, 0.5}, a, b, c), 0.5);     // above the face
  EXPECT_DOUBLE_EQ(PointTriangleDistance({-1, -1, 0}, a, b, c), std::sqrt(2.0));  // vertex a
  EXPECT_DOUBLE_EQ(PointTriangleDistance({2, 0, 0}, a, b, c), 1.0);           // vertex b
  EXPECT_DOUBLE_EQ(PointTriangleDistance({0.5, -2, 0}, a, b, c), 2.0);        // edge ab
  EXPECT_NEAR(PointTriangleDistance({1, 1, 0}, a, b, c), std::sqrt(0.5), 1e-15);  // edge bc
  EXPECT_DOUBLE_EQ(PointTriangleDistance({-3, 0.5, 0}, a, b, c), 3.0);        // edge ca
}

TEST(SurfaceDistanceTest, ParallelSquaresAreTheirOffsetApart) {
  const Mesh low = Square(0, 10), high = Square(0.1, 3);
  const std::vector<char> none(static_cast<std::size_t>(low.V.rows()), 0);
  const SurfaceComparison c = CompareSurfaces(low, none, high, 2000);
  EXPECT_NEAR(c.all.hausdorff, 0.1, 1e-9);
  EXPECT_NEAR(c.all.mean, 0.1, 1e-9);
  EXPECT_EQ(c.distinctive.points, 0u);
  EXPECT_EQ(c.rest.points, c.all.points);
  // A surface against itself.
  const SurfaceComparison same = CompareSurfaces(low, none, low, 2000);
  EXPECT_LT(same.all.hausdorff, 1e-12);
}

TEST(SurfaceDistanceTest, DistancesSplitByRegion) {
  // Half of the square (x < 0.5) is distinctive, and only there the copy is moved up by 0.2.
  const Mesh original = Square(0, 20);
  Mesh moved = original;
  std::vector<char> distinctive(static_cast<std::size_t>(original.V.rows()), 0);
  for (Eigen::Index v = 0; v < original.V.rows(); ++v) {
    if (original.V(v, 0) < 0.45) {
      distinctive[static_cast<std::size_t>(v)] = 1;
      moved.V(v, 2) = 0.2;
    }
  }
  const SurfaceComparison c = CompareSurfaces(original, distinctive, moved, 4000);
  EXPECT_NEAR(c.distinctive.hausdorff, 0.2, 1e-9);
  EXPECT_LT(c.rest.mean, 0.02);
  EXPECT_GT(c.distinctive.mean, 0.15);
}

}  // namespace
}  // namespace shapedb::bench
