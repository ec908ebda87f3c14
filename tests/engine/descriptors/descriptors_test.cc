// Properties of the local and global descriptors: nesting and lower bounds, normalization,
// rotation and scale invariance, determinism.
#include <cmath>
#include <utility>

#include <gtest/gtest.h>
#include <Eigen/Geometry>

#include "engine/common/random.h"
#include "engine/descriptors/region_descriptors.h"
#include "engine/descriptors/sampling.h"
#include "shapedb/descriptors.h"
#include "tests/test_util.h"

namespace shapedb {
namespace {

DescriptorOptions Small() {
  DescriptorOptions o;
  o.points = 24;
  return o;
}

Mesh Transformed(const Mesh& m, const Eigen::Matrix3d& rot, double scale, const Eigen::Vector3d& shift) {
  Mesh out = m;
  for (Eigen::Index i = 0; i < m.V.rows(); ++i)
    out.V.row(i) = (scale * rot * m.V.row(i).transpose() + shift).transpose();
  return out;
}

// A uniformly random rotation and a shift within [-3, 3]^3.
std::pair<Eigen::Matrix3d, Eigen::Vector3d> RandomRigidMotion(engine::Rng& rng) {
  Eigen::Quaterniond q(rng.Normal(), rng.Normal(), rng.Normal(), rng.Normal());
  q.normalize();
  return {q.toRotationMatrix(), Eigen::Vector3d(rng.Uniform(-3, 3), rng.Uniform(-3, 3), rng.Uniform(-3, 3))};
}

PointMatrix TransformPoints(const PointMatrix& p, const Eigen::Matrix3d& rot, double scale,
                            const Eigen::Vector3d& shift) {
  PointMatrix out = p;
  for (Eigen::Index i = 0; i < p.rows(); ++i) out.row(i) = (scale * rot * p.row(i).transpose() + shift).transpose();
  return out;
}

double MeanRowDistance(const DescriptorMatrix& a, const DescriptorMatrix& b) { return (a - b).rowwise().norm().mean(); }

// Mean distance from each row of a to every row of b.
double MeanCrossDistance(const DescriptorMatrix& a, const DescriptorMatrix& b) {
  double sum = 0;
  for (Eigen::Index i = 0; i < a.rows(); ++i) sum += (b.rowwise() - a.row(i)).rowwise().norm().mean();
  return sum / static_cast<double>(a.rows());
}

TEST(DescriptorsTest, ShapesAndNestedTypes) {
  const Mesh m = GenerateShape("chair", 1).value();
  Result<ShapeDescription> d = Describe(m, Small());
  ASSERT_TRUE(d.ok()) << d.status().ToString();
  ASSERT_EQ(d->scales.size(), 4u);
  EXPECT_EQ(d->positions.rows(), 24);
  for (std::size_t k = 0; k < 4; ++k) {
    ASSERT_EQ(d->sd[k].cols(), 32);
    ASSERT_EQ(d->hsd[k].cols(), 512);
    ASSERT_EQ(d->fsd[k].cols(), 4352);
    for (Eigen::Index r = 0; r < 24; ++r) {
      EXPECT_NEAR(d->hsd[k].row(r).norm(), 1.0, 1e-5);
      EXPECT_NEAR(d->fsd[k].row(r).norm(), 1.0, 1e-4);
      for (int s = 0; s < 32; ++s) {
        // SD is the l = 0 column of HSD; each FSD degree block has the HSD value as norm.
        EXPECT_NEAR(d->sd[k](r, s), d->hsd[k](r, s * 16), 1e-7);
        for (int l = 0; l < 16; ++l) {
          EXPECT_NEAR(d->fsd[k].row(r).segment(s * 136 + l * (l + 1) / 2, l + 1).norm(), d->hsd[k](r, s * 16 + l),
                      1e-5);
        }
      }
      EXPECT_GE(d->hsd[k].row(r).minCoeff(), 0.0f);
    }
  }
  EXPECT_GT(d->mean_distance, 0);
  EXPECT_LT(d->mean_distance, d->radius);
}

TEST(DescriptorsTest, DistancesAreNestedLowerBounds) {
  const Mesh a = GenerateShape("mug", 2).value(), b = GenerateShape("lamp", 5).value();
  const ShapeDescription da = Describe(a, Small()).value(), db = Describe(b, Small()).value();
  for (std::size_t k = 0; k < 4; ++k) {
    for (Eigen::Index i = 0; i < 24; ++i) {
      for (const ShapeDescription* other : {&da, &db}) {
        for (Eigen::Index j = 0; j < 24; ++j) {
          const float sd = (da.sd[k].row(i) - other->sd[k].row(j)).norm();
          const float hsd = (da.hsd[k].row(i) - other->hsd[k].row(j)).norm();
          const float fsd = (da.fsd[k].row(i) - other->fsd[k].row(j)).norm();
          ASSERT_LE(sd, hsd + 1e-5f);
          ASSERT_LE(hsd, fsd + 1e-5f);
        }
      }
    }
  }
}

TEST(DescriptorsTest, RotationAndTranslationInvariant) {
  engine::Rng rng(8);
  for (const char* cls : {"airplane", "chair", "table"}) {
    const Mesh m = GenerateShape(cls, 4, false).value();
    const Mesh other = GenerateShape(std::string(cls) == "airplane" ? "car" : "airplane", 9, false).value();
    const auto [rot, shift] = RandomRigidMotion(rng);
    const ShapeDescription d = Describe(m, Small()).value();
    const Mesh moved = Transformed(m, rot, 1.0, shift);
    const ShapeDescription dm = DescribeAt(moved, TransformPoints(d.positions, rot, 1.0, shift),
                                           TransformPoints(d.normals, rot, 1.0, Eigen::Vector3d::Zero()), Small())
                                    .value();
    const ShapeDescription dother = Describe(other, Small()).value();
    for (std::size_t k = 0; k < 4; ++k) {
      for (DescriptorType t : {DescriptorType::kSd, DescriptorType::kHsd}) {
        const double same = MeanRowDistance(d.Get(t, k), dm.Get(t, k));
        const double different = MeanCrossDistance(d.Get(t, k), dother.Get(t, k));
        const double within = MeanCrossDistance(d.Get(t, k), d.Get(t, k));
        EXPECT_LT(same, 0.25 * different) << cls << " scale " << d.scales[k] << " " << DescriptorTypeName(t);
        EXPECT_LT(same, 0.5 * within) << cls << " scale " << d.scales[k] << " " << DescriptorTypeName(t);
      }
    }
  }
}

// FSDs are invariant only to rotations about the grid's pole: on the principal axes a rotated
// mesh's FSDs are its own, while on the file's axes they are not.
TEST(DescriptorsTest, FsdOnPrincipalAxesIsRotationInvariant) {
  engine::Rng rng(21);
  int grid_worse = 0;
  for (const char* cls : {"airplane", "chair", "lamp"}) {
    const Mesh m = GenerateShape(cls, 4, false).value();
    const Mesh other = GenerateShape(std::string(cls) == "airplane" ? "car" : "airplane", 9, false).value();
    const auto [rot, shift] = RandomRigidMotion(rng);
    const Mesh moved = Transformed(m, rot, 1.0, shift);
    for (DescriptorFrame frame : {DescriptorFrame::kPrincipalAxes, DescriptorFrame::kGrid}) {
      DescriptorOptions o = Small();
      o.frame = frame;
      const ShapeDescription d = Describe(m, o).value();
      const ShapeDescription dm = DescribeAt(moved, TransformPoints(d.positions, rot, 1.0, shift),
                                             TransformPoints(d.normals, rot, 1.0, Eigen::Vector3d::Zero()), o)
                                      .value();
      const ShapeDescription dother = Describe(other, o).value();
      for (std::size_t k = 0; k < 4; ++k) {
        const double same = MeanRowDistance(d.fsd[k], dm.fsd[k]);
        const double different = MeanCrossDistance(d.fsd[k], dother.fsd[k]);
        if (frame == DescriptorFrame::kPrincipalAxes) {
          EXPECT_LT(same, 0.25 * different) << cls << " scale " << d.scales[k];
        } else if (same > 0.25 * different) {
          ++grid_worse;
        }
      }
    }
  }
  // The frame is what makes the difference: on the file's axes most scales fail the same bound.
  EXPECT_GE(grid_worse, 6);
}

TEST(DescriptorsTest, ScaleInvariantAfterNormalization) {
  const Mesh m = GenerateShape("bottle", 6, false).value();
  const ShapeDescription d = Describe(m, Small()).value();
  const Eigen::Vector3d shift(10, -2, 0.5);
  const double scale = 3.7;
  const Mesh big = Transformed(m, Eigen::Matrix3d::Identity(), scale, shift);
  const ShapeDescription db =
      DescribeAt(big, TransformPoints(d.positions, Eigen::Matrix3d::Identity(), scale, shift), d.normals, Small())
          .value();
  EXPECT_NEAR(db.radius, scale * d.radius, 1e-9 * db.radius);
  EXPECT_NEAR(db.mean_distance, scale * d.mean_distance, 1e-9 * db.radius);
  for (std::size_t k = 0; k < 4; ++k) {
    EXPECT_LT((d.hsd[k] - db.hsd[k]).cwiseAbs().maxCoeff(), 2e-3) << k;
    EXPECT_LT((d.fsd[k] - db.fsd[k]).cwiseAbs().maxCoeff(), 2e-3) << k;
  }
}

TEST(DescriptorsTest, DeterministicBySeed) {
  const Mesh m = GenerateShape("tree", 2).value();
  const ShapeDescription a = Describe(m, Small()).value(), b = Describe(m, Small()).value();
  EXPECT_EQ(a.positions, b.positions);
  for (std::size_t k = 0; k < 4; ++k) EXPECT_EQ(a.fsd[k], b.fsd[k]);
  DescriptorOptions other = Small();
  other.seed = 99;
  EXPECT_NE(Describe(m, other).value().positions, a.positions);
}

TEST(DescriptorsTest, OptionsAreValidated) {
  const Mesh m = testing::UnitCube();
  DescriptorOptions o;
  o.points = 8;
  EXPECT_TRUE(Describe(m, o).status().IsInvalidArgument());
  o.points = 5000;
  EXPECT_TRUE(Describe(m, o).status().IsInvalidArgument());
  o = DescriptorOptions{};
  o.scales = {0.5, -1};
  EXPECT_TRUE(Describe(m, o).status().IsInvalidArgument());
  o.scales = {};
  EXPECT_TRUE(Describe(m, o).status().IsInvalidArgument());
  o = DescriptorOptions{};
  o.points = 16;
  o.fsd = false;
  o.sd = false;
  const ShapeDescription d = Describe(m, o).value();
  EXPECT_EQ(d.fsd[0].size(), 0);
  EXPECT_EQ(d.hsd[0].rows(), 16);
}

TEST(GlobalDescriptorsTest, UnitNormInvariantToRotationScaleAndTranslation) {
  const Mesh m = GenerateShape("car", 3, false).value();
  const Eigen::Matrix3d rot = Eigen::AngleAxisd(1.1, Eigen::Vector3d(0.3, -1, 2).normalized()).toRotationMatrix();
  const Mesh moved = Transformed(m, rot, 2.5, Eigen::Vector3d(4, 4, -4));
  const Mesh other = GenerateShape("lamp", 3, false).value();
  const GlobalDescriptors a = DescribeGlobal(m).value(), b = DescribeGlobal(moved).value(),
                          c = DescribeGlobal(other).value();
  EXPECT_EQ(a.ghsd.size(), 512);
  EXPECT_EQ(a.d2.size(), 64);
  EXPECT_EQ(a.shells.size(), 64);
  for (const GlobalDescriptors* g : {&a, &b}) {
    EXPECT_NEAR(g->ghsd.norm(), 1.0f, 1e-5f);
    EXPECT_NEAR(g->d2.norm(), 1.0f, 1e-5f);
    EXPECT_NEAR(g->shells.norm(), 1.0f, 1e-5f);
  }
  EXPECT_LT((a.ghsd - b.ghsd).norm(), 0.3f * (a.ghsd - c.ghsd).norm());
  EXPECT_LT((a.d2 - b.d2).norm(), 0.3f * (a.d2 - c.d2).norm());
  EXPECT_LT((a.shells - b.shells).norm(), 0.3f * (a.shells - c.shells).norm());
}

}  // namespace
}  // namespace shapedb
