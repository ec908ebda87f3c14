// Property tests of the pseudo-classes (engine/distinction/pseudo_classes.h).
#include "engine/distinction/pseudo_classes.h"

#include <set>

#include <gtest/gtest.h>

#include "engine/common/random.h"

namespace shapedb::engine {
namespace {

// `groups` well separated blobs of `per` rows each in `cols` dimensions, blob g around g * 100.
RowMatrixXf Blobs(int groups, int per, int cols, std::uint64_t seed) {
  Rng rng(seed);
  RowMatrixXf rows(groups * per, cols);
  for (int g = 0; g < groups; ++g) {
    for (int i = 0; i < per; ++i) {
      for (int c = 0; c < cols; ++c) {
        rows(g * per + i, c) = static_cast<float>((c == g % cols ? 100.0 * (1 + g / cols) : 0.0) + rng.Normal());
      }
    }
  }
  return rows;
}

TEST(PseudoClassesTest, CountFollowsTheMeanGroupSizeWithinBounds) {
  PseudoClassOptions o;
  EXPECT_EQ(PseudoClassCount(904, o), 90);
  EXPECT_EQ(PseudoClassCount(3, o), 2);  // at least two
  o.max_classes = 50;
  EXPECT_EQ(PseudoClassCount(100000, o), 50);
  o.meshes_per_class = 4;
  EXPECT_EQ(PseudoClassCount(40, o), 10);
}

TEST(PseudoClassesTest, SeparatedGroupsAreRecoveredDeterministically) {
  const RowMatrixXf rows = Blobs(5, 10, 8, 7);
  PseudoClassOptions o;
  o.meshes_per_class = 10;  // five groups
  const RowMatrixXf centroids = FitPseudoClasses(rows, o);
  ASSERT_EQ(centroids.rows(), 5);
  ASSERT_EQ(centroids.cols(), 8);
  std::set<int> used;
  for (int g = 0; g < 5; ++g) {
    const int first = NearestPseudoClass(centroids, rows.row(g * 10).data(), rows.cols());
    used.insert(first);
    for (int i = 1; i < 10; ++i) EXPECT_EQ(NearestPseudoClass(centroids, rows.row(g * 10 + i).data(), 8), first);
  }
  EXPECT_EQ(used.size(), 5u);  // one group per blob
  EXPECT_EQ(FitPseudoClasses(rows, o), centroids);  // the same seed, the same groups
}

TEST(PseudoClassesTest, NearestIsTheArgminWithTiesToTheLowerIndex) {
  RowMatrixXf centroids(3, 2);
  centroids << 0, 0, 2, 0, 2, 0;  // 1 and 2 coincide
  const float a[] = {1.6f, 0.1f}, b[] = {0.4f, 0.0f};
  EXPECT_EQ(NearestPseudoClass(centroids, a, 2), 1);
  EXPECT_EQ(NearestPseudoClass(centroids, b, 2), 0);
  EXPECT_EQ(NearestPseudoClass(centroids, a, 3), -1);           // another width
  EXPECT_EQ(NearestPseudoClass(RowMatrixXf(0, 2), a, 2), -1);  // no centroids
}

TEST(PseudoClassesTest, DegenerateInputs) {
  PseudoClassOptions o;
  EXPECT_EQ(FitPseudoClasses(RowMatrixXf(1, 4), o).rows(), 0);  // one row: nothing to group
  // Identical rows: k centroids still, all at the row.
  RowMatrixXf same = RowMatrixXf::Ones(6, 3);
  o.meshes_per_class = 2;
  const RowMatrixXf c = FitPseudoClasses(same, o);
  EXPECT_EQ(c.rows(), 3);
  EXPECT_TRUE((c.array() == 1.0f).all());
  // More groups asked than rows: at most one per row.
  o.meshes_per_class = 0.1;
  EXPECT_EQ(FitPseudoClasses(Blobs(1, 3, 2, 1), o).rows(), 3);
}

}  // namespace
}  // namespace shapedb::engine
