// Icons (engine/eval/icon.h) and the views behind them (engine/eval/render.h).
#include <cmath>

#include <gtest/gtest.h>

#include "engine/eval/icon.h"
#include "engine/eval/render.h"
#include "engine/generator/primitives.h"

namespace shapedb::engine {
namespace {

Mesh Spheres(bool blocker) {
  MeshAssembler a;
  a.AddEllipsoid(Eigen::Vector3d::Zero(), Eigen::Vector3d(1, 1, 1), Eigen::Matrix3d::Identity(), 30, 40);
  // A smaller sphere right in front of the region at (1, 0, 0), along its normal.
  if (blocker)
    a.AddEllipsoid(Eigen::Vector3d(2.2, 0, 0), Eigen::Vector3d(0.5, 0.5, 0.5), Eigen::Matrix3d::Identity(), 20, 30);
  return a.Build();
}

std::vector<Eigen::Vector3d> PointsOf(const Mesh& m, const std::vector<Eigen::Index>& idx) {
  std::vector<Eigen::Vector3d> p;
  for (Eigen::Index i : idx) p.push_back(m.V.row(i).transpose());
  return p;
}

TEST(IconTest, AnOpenRegionIsSeenAlongItsOutwardNormal) {
  const Mesh m = Spheres(false);
  const SurfaceRegion region{Eigen::Vector3d(1, 0, 0), 0.3};
  const IconCamera c = ChooseIconCamera(m, region, 128);
  EXPECT_EQ(c.candidate, 0);
  EXPECT_GT(c.view.direction.normalized().dot(Eigen::Vector3d::UnitX()), 0.99);
  EXPECT_GT(c.visible_fraction, 0.95);
  // The frustum covers exactly the region: its points land in the image, the centre in the middle.
  const Projected mid = Project(c.view, 128, region.center);
  EXPECT_NEAR(mid.x, 64, 1e-9);
  EXPECT_NEAR(mid.y, 64, 1e-9);
  for (const Eigen::Vector3d& p : PointsOf(m, RegionVertices(m, region))) {
    const Projected q = Project(c.view, 128, p);
    EXPECT_TRUE(q.x >= 0 && q.x <= 128 && q.y >= 0 && q.y <= 128) << q.x << " " << q.y;
  }
}

TEST(IconTest, AHiddenRegionIsSeenFromAnotherSide) {
  const Mesh m = Spheres(true);
  const SurfaceRegion region{Eigen::Vector3d(1, 0, 0), 0.3};
  const std::vector<Eigen::Vector3d> points = PointsOf(m, RegionVertices(m, region));
  View straight;
  straight.direction = Eigen::Vector3d::UnitX();
  straight.center = region.center;
  straight.half_extent = region.radius;
  const double blocked = VisibleFraction(m, straight, 128, points);
  EXPECT_LT(blocked, 0.2) << "the small sphere hides the region from +x";
  const IconCamera c = ChooseIconCamera(m, region, 128);
  EXPECT_NE(c.candidate, 0);
  EXPECT_GT(c.visible_fraction, 0.6);
  EXPECT_GT(c.view.direction.normalized().dot(Eigen::Vector3d::UnitX()), 0.0) << "still from the region's side";
}

TEST(IconTest, RenderingIsDeterministicAndColoured) {
  const Mesh m = Spheres(false);
  const SurfaceRegion region{Eigen::Vector3d(1, 0, 0), 0.3};
  const IconCamera c = ChooseIconCamera(m, region, 64);
  std::vector<std::array<std::uint8_t, 3>> red(static_cast<std::size_t>(m.V.rows()), {255, 0, 0});
  const RgbImage a = RenderView(m, c.view, 64, &red);
  EXPECT_EQ(a, RenderView(m, c.view, 64, &red));
  // The region fills the image's centre, in shaded red.
  const std::uint8_t* p = &a.rgb[(32 * 64 + 32) * 3];
  EXPECT_GT(p[0], 100);
  EXPECT_EQ(p[1], 0);
  EXPECT_EQ(p[2], 0);
}

TEST(RenderTest, FitViewShowsTheWholeMesh) {
  const Mesh m = Spheres(true);
  const View v = FitView(m);
  for (Eigen::Index i = 0; i < m.V.rows(); ++i) {
    const Projected q = Project(v, 100, m.V.row(i).transpose());
    EXPECT_TRUE(q.x >= 4.9 && q.x <= 95.1 && q.y >= 4.9 && q.y <= 95.1) << q.x << " " << q.y;
  }
}

}  // namespace
}  // namespace shapedb::engine
