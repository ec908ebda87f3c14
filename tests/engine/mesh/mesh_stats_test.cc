#include <cmath>

#include <gtest/gtest.h>
#include <Eigen/Geometry>

#include "engine/common/random.h"
#include "tests/test_util.h"

namespace shapedb {
namespace {

TEST(MeshStatsTest, UnitCube) {
  Result<MeshStats> s = ComputeMeshStats(testing::UnitCube());
  ASSERT_TRUE(s.ok());
  EXPECT_NEAR(s->area, 6.0, 1e-12);
  EXPECT_NEAR(s->center.norm(), 0.0, 1e-12);
  EXPECT_NEAR(s->radius, std::sqrt(0.75), 1e-12);
  // A cube's surface has the same variance along every axis: 4 faces at x in [-.5,.5]
  // (variance 1/12) and 2 faces at x = +-.5 (variance 1/4), weighted 4:2 -> 5/36.
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(s->axis_variances[k], 5.0 / 36.0, 1e-12);
  EXPECT_EQ(s->bbox_min, Eigen::Vector3d::Constant(-0.5));
  EXPECT_EQ(s->bbox_max, Eigen::Vector3d::Constant(0.5));
  EXPECT_NEAR(s->axes.determinant(), 1.0, 1e-12);
}

TEST(MeshStatsTest, PrincipalAxesFollowTheLongSide) {
  Mesh box = testing::UnitCube();
  box.V.col(1) *= 5.0;  // long along y
  box.V.col(2) *= 2.0;  // medium along z
  Result<MeshStats> s = ComputeMeshStats(box);
  ASSERT_TRUE(s.ok());
  EXPECT_NEAR(std::abs(s->axes(1, 0)), 1.0, 1e-9);
  EXPECT_NEAR(std::abs(s->axes(2, 1)), 1.0, 1e-9);
  EXPECT_NEAR(std::abs(s->axes(0, 2)), 1.0, 1e-9);
  EXPECT_GT(s->axis_variances[0], s->axis_variances[1]);
  EXPECT_GT(s->axis_variances[1], s->axis_variances[2]);
}

TEST(MeshStatsTest, StatisticsMoveWithARigidTransformAndScale) {
  const Mesh original = GenerateShape("chair", 3, /*random_pose=*/false).value();
  const Eigen::Matrix3d rot = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  const double scale = 2.5;
  const Eigen::Vector3d shift(3, -1, 7);
  Mesh moved = original;
  for (Eigen::Index i = 0; i < moved.V.rows(); ++i) {
    moved.V.row(i) = (scale * rot * original.V.row(i).transpose() + shift).transpose();
  }
  const MeshStats a = ComputeMeshStats(original).value(), b = ComputeMeshStats(moved).value();
  EXPECT_NEAR(b.area, scale * scale * a.area, 1e-9 * b.area);
  EXPECT_NEAR((b.center - (scale * rot * a.center + shift)).norm(), 0.0, 1e-9);
  EXPECT_NEAR(b.radius, scale * a.radius, 1e-9);
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(b.axis_variances[k], scale * scale * a.axis_variances[k], 1e-9);
    // Axes rotate with the mesh, up to sign.
    EXPECT_NEAR(std::abs(b.axes.col(k).dot(rot * a.axes.col(k))), 1.0, 1e-6);
  }
}

TEST(MeshStatsTest, CentreAndVarianceMatchMonteCarloOnTheSurface) {
  const Mesh m = GenerateShape("lamp", 11, false).value();
  const MeshStats s = ComputeMeshStats(m).value();
  // Sample the surface uniformly by area (triangle chosen by area, then barycentric).
  std::vector<double> cumulative;
  double total = 0;
  for (Eigen::Index f = 0; f < m.F.rows(); ++f) {
    const Eigen::Vector3d a = m.V.row(m.F(f, 0)), b = m.V.row(m.F(f, 1)), c = m.V.row(m.F(f, 2));
    total += 0.5 * (b - a).cross(c - a).norm();
    cumulative.push_back(total);
  }
  engine::Rng rng(5);
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  Eigen::Matrix3d second = Eigen::Matrix3d::Zero();
  const int n = 200000;
  for (int i = 0; i < n; ++i) {
    const auto f = static_cast<Eigen::Index>(
        std::lower_bound(cumulative.begin(), cumulative.end(), rng.Uniform() * total) - cumulative.begin());
    double u = rng.Uniform(), v = rng.Uniform();
    if (u + v > 1) {
      u = 1 - u;
      v = 1 - v;
    }
    const Eigen::Vector3d a = m.V.row(m.F(f, 0)), b = m.V.row(m.F(f, 1)), c = m.V.row(m.F(f, 2));
    const Eigen::Vector3d p = a + u * (b - a) + v * (c - a);
    mean += p;
    second += (p - s.center) * (p - s.center).transpose();
  }
  mean /= n;
  second /= n;
  EXPECT_NEAR((mean - s.center).norm(), 0.0, 0.01 * s.radius);
  for (int k = 0; k < 3; ++k) {
    const double var = s.axes.col(k).dot(second * s.axes.col(k));
    EXPECT_NEAR(var, s.axis_variances[k], 0.02 * s.axis_variances[0]);
  }
}

TEST(MeshStatsTest, EmptyMeshIsRefused) { EXPECT_FALSE(ComputeMeshStats(Mesh{}).ok()); }

}  // namespace
}  // namespace shapedb
