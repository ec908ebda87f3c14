#include "engine/pds/descriptor_distance.h"

#include <cmath>
#include <limits>
#include <vector>

#include <gtest/gtest.h>

#include "engine/common/random.h"

namespace shapedb::engine {
namespace {

// The definition written out one component at a time.
float LaneOracle(const std::vector<float>& a, const std::vector<float>& b) {
  float lane[4] = {0, 0, 0, 0};
  for (std::size_t k = 0; k < a.size(); ++k) {
    const float e = a[k] - b[k];
    const float square = e * e;
    lane[k % 4] = lane[k % 4] + square;
  }
  return (lane[0] + lane[1]) + (lane[2] + lane[3]);
}

std::vector<float> RandomVector(Rng& rng, int d) {
  std::vector<float> v(static_cast<std::size_t>(d));
  for (float& x : v) x = static_cast<float>(rng.Normal() * 0.3);
  return v;
}

TEST(DescriptorDistanceTest, EqualsTheLaneDefinitionToTheBit) {
  Rng rng(5);
  for (int d : {0, 1, 3, 4, 5, 15, 16, 17, 31, 32, 37, 51, 64, 100, 130}) {
    for (int trial = 0; trial < 20; ++trial) {
      const std::vector<float> a = RandomVector(rng, d), b = RandomVector(rng, d);
      const float want = LaneOracle(a, b);
      float got = -1;
      ASSERT_TRUE(SquaredDistanceWithin(a.data(), b.data(), d, std::numeric_limits<double>::infinity(), &got));
      EXPECT_EQ(got, want) << "d " << d;
      EXPECT_EQ(DescriptorDistance(a.data(), b.data(), d), std::sqrt(static_cast<double>(want)));
      // And close to the exact distance.
      double exact = 0;
      for (int k = 0; k < d; ++k)
        exact += (static_cast<double>(a[static_cast<std::size_t>(k)]) - b[static_cast<std::size_t>(k)]) *
                 (static_cast<double>(a[static_cast<std::size_t>(k)]) - b[static_cast<std::size_t>(k)]);
      EXPECT_NEAR(DescriptorDistance(a.data(), b.data(), d), std::sqrt(exact), 1e-5 * (1 + std::sqrt(exact)));
    }
  }
}

// Stopping early is only ever right: false means the whole sum exceeds the limit, and a limit
// at or above the sum never stops.
TEST(DescriptorDistanceTest, StopsEarlyOnlyBeyondTheLimit) {
  Rng rng(9);
  int stopped = 0;
  for (int trial = 0; trial < 3000; ++trial) {
    const int d = 16 + static_cast<int>(rng.Uniform(0, 100));
    const std::vector<float> a = RandomVector(rng, d), b = RandomVector(rng, d);
    const float whole = LaneOracle(a, b);
    float got = -1;
    EXPECT_TRUE(SquaredDistanceWithin(a.data(), b.data(), d, whole, &got));
    EXPECT_EQ(got, whole);
    const double limit = whole * rng.Uniform(0, 1.2);
    if (!SquaredDistanceWithin(a.data(), b.data(), d, limit, &got)) {
      ++stopped;
      EXPECT_GT(whole, limit);
    } else {
      EXPECT_EQ(got, whole);
    }
  }
  EXPECT_GT(stopped, 300);  // the early exit is exercised
}

}  // namespace
}  // namespace shapedb::engine
