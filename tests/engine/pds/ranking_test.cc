#include "engine/pds/ranking.h"

#include <algorithm>
#include <vector>

#include <gtest/gtest.h>

#include "engine/common/random.h"
#include "tests/engine/pds/pds_test_util.h"

namespace shapedb::engine {
namespace {

using testing::RandomObject;

TargetTally Tally(int matched, double cost) {
  TargetTally t;
  t.matched = matched;
  t.cost = cost;
  return t;
}

TEST(RankingTest, CorrespondencesMatchedComeBeforeCost) {
  // A complete match, however costly, before any partial one; a deeper partial before a
  // shallower one; equal depth by cost.
  EXPECT_TRUE(RanksBefore(Tally(3, 1e8), Tally(2, 0.1)));
  EXPECT_TRUE(RanksBefore(Tally(2, 50), Tally(1, 0.1)));
  EXPECT_TRUE(RanksBefore(Tally(2, 0.5), Tally(2, 0.6)));
  EXPECT_FALSE(RanksBefore(Tally(2, 0.5), Tally(2, 0.5)));
  EXPECT_FALSE(RanksBefore(Tally(1, 0.1), Tally(2, 50)));
}

// Regression: a target with no plausible correspondence at a scale adds nothing to its cost.
// Ranked by summed cost within its number of complete scales, it came before every target with
// a partial match there, so ~80 % of PSB targets were ordered by index (leave-one-out DCG
// 65.7 % instead of 68.5 %).
TEST(RankingTest, NothingFoundRanksAfterAPartialMatch) {
  TargetMatch nothing;  // no correspondence: size 0, cost 0
  TargetMatch partial;
  partial.size = 1;
  partial.cost = 40;
  TargetMatch complete;
  complete.complete = true;
  complete.size = 3;
  complete.cost = 2;
  // Both targets are complete at one scale; at the other, one found nothing.
  TargetTally a, b;
  AddToTally(complete, &a);
  AddToTally(nothing, &a);
  AddToTally(complete, &b);
  AddToTally(partial, &b);
  EXPECT_EQ(a.complete, 1);
  EXPECT_EQ(a.matched, 3);
  EXPECT_EQ(b.matched, 4);
  EXPECT_TRUE(RanksBefore(b, a));
  EXPECT_EQ(RankTargets({a, b}), (std::vector<std::size_t>{1, 0}));
}

TEST(RankingTest, TiesKeepTheirOrder) {
  const std::vector<TargetTally> t = {Tally(1, 5), Tally(3, 9), Tally(1, 5), Tally(3, 9), Tally(0, 0)};
  EXPECT_EQ(RankTargets(t), (std::vector<std::size_t>{1, 3, 0, 2, 4}));
}

// The ranking relies on each incomplete target's best match being its deepest plausible
// partial match, the cheapest of that depth: checked against enumeration of every subset.
TEST(RankingTest, IncompleteTargetsCarryTheirDeepestCheapestPartialMatch) {
  Rng rng(41);
  int partial = 0, complete = 0, nothing = 0;
  for (int trial = 0; trial < 30; ++trial) {
    PdsParams p;
    p.k = 2 + trial % 3;
    // Tight enough that many targets stop short of k, loose enough that most find something.
    p.max_radius = p.max_normal = 0.45;
    p.max_length = 0.35;
    p.max_orient = 0.6;
    p.min_length = 0.2;
    const PdsFeatures query = RandomObject(rng, 7, 3);
    std::vector<PdsFeatures> objects;
    for (int t = 0; t < 6; ++t) objects.push_back(RandomObject(rng, 6, 3));
    // And one whose features are all far out: no correspondence passes the radius test.
    PdsFeatures far = RandomObject(rng, 6, 3);
    far.positions *= 40.0;
    far.ravg = 1.0;
    far.Finish();
    objects.push_back(far);
    std::vector<const PdsFeatures*> targets;
    for (const PdsFeatures& o : objects) targets.push_back(&o);
    p.c = static_cast<int>(targets.size());
    const std::vector<TargetMatch> found = PriorityDrivenSearch(query, targets, p);
    for (std::size_t t = 0; t < objects.size(); ++t) {
      const TargetMatch want = ExhaustiveBestMatch(query, objects[t], p);
      ASSERT_EQ(found[t].size, want.size) << "trial " << trial << " target " << t;
      ASSERT_EQ(found[t].complete, want.complete);
      ASSERT_EQ(want.complete, want.size == p.k);
      if (want.size > 0) {
        EXPECT_NEAR(found[t].cost, want.cost, 1e-9 * (1 + want.cost)) << "trial " << trial << " target " << t;
      }
      EXPECT_EQ(found[t].pairs.size(), static_cast<std::size_t>(want.size));
      (want.size == p.k ? complete : want.size == 0 ? nothing : partial)++;
    }
  }
  // The instances exercise all three cases.
  EXPECT_GT(partial, 10);
  EXPECT_GT(complete, 10);
  EXPECT_GT(nothing, 0);
}

}  // namespace
}  // namespace shapedb::engine
