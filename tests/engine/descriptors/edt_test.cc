#include "engine/descriptors/edt.h"

#include <gtest/gtest.h>

#include "engine/common/random.h"

namespace shapedb::engine {
namespace {

std::vector<float> RandomSites(Rng& rng, std::size_t n, double density) {
  std::vector<float> g(n, kEdtInfinity);
  for (float& v : g) {
    if (rng.Uniform() < density) v = 0.0f;
  }
  return g;
}

TEST(EdtTest, ExactAgainstBruteForceOnRandomGrids) {
  Rng rng(11);
  for (int trial = 0; trial < 40; ++trial) {
    const std::size_t nx = static_cast<std::size_t>(rng.UniformInt(1, 13)),
                      ny = static_cast<std::size_t>(rng.UniformInt(1, 11)),
                      nz = static_cast<std::size_t>(rng.UniformInt(1, 9));
    const double density = trial % 4 == 0 ? 0.002 : rng.Uniform(0.01, 0.3);
    std::vector<float> grid = RandomSites(rng, nx * ny * nz, density);
    const std::vector<float> expected = SquaredDistance3DBruteForce(grid, nx, ny, nz);
    SquaredDistance3D(grid, nx, ny, nz);
    ASSERT_EQ(grid, expected) << nx << "x" << ny << "x" << nz << " trial " << trial;
  }
}

TEST(EdtTest, NoSitesStaysInfiniteAndOneSiteGivesSquaredDistances) {
  std::vector<float> empty(4 * 5 * 6, kEdtInfinity);
  SquaredDistance3D(empty, 4, 5, 6);
  for (float v : empty) EXPECT_EQ(v, kEdtInfinity);
  std::vector<float> one(9 * 9 * 9, kEdtInfinity);
  one[(4 * 9 + 4) * 9 + 4] = 0.0f;
  SquaredDistance3D(one, 9, 9, 9);
  for (int z = 0; z < 9; ++z) {
    for (int y = 0; y < 9; ++y) {
      for (int x = 0; x < 9; ++x) {
        EXPECT_EQ(one[static_cast<std::size_t>((z * 9 + y) * 9 + x)],
                  static_cast<float>((x - 4) * (x - 4) + (y - 4) * (y - 4) + (z - 4) * (z - 4)));
      }
    }
  }
}

TEST(EdtTest, OneDimensionalTransformOfASampledFunction) {
  // min_j (i - j)^2 + f(j) for a general f, not only 0/infinity.
  std::vector<float> f = {5, kEdtInfinity, 1, 9, kEdtInfinity, 0, 7};
  std::vector<float> expected(f.size());
  for (std::size_t i = 0; i < f.size(); ++i) {
    float best = kEdtInfinity;
    for (std::size_t j = 0; j < f.size(); ++j) {
      if (f[j] < kEdtInfinity)
        best = std::min(best, static_cast<float>((static_cast<double>(i) - static_cast<double>(j)) *
                                                 (static_cast<double>(i) - static_cast<double>(j))) +
                                  f[j]);
    }
    expected[i] = best;
  }
  std::vector<int> v(f.size());
  std::vector<double> z(f.size() + 1);
  std::vector<float> tmp(f.size());
  SquaredDistance1D(f.data(), f.size(), 1, v.data(), z.data(), tmp.data());
  EXPECT_EQ(f, expected);
}

}  // namespace
}  // namespace shapedb::engine
