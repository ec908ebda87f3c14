#include "engine/pds/search.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include <gtest/gtest.h>

#include "engine/common/random.h"
#include "engine/pds/descriptor_distance.h"
#include "tests/engine/pds/pds_test_util.h"

namespace shapedb::engine {
namespace {

using testing::RandomObject;

PdsSettings Loose() {
  PdsSettings p;
  // Loose thresholds so that random objects have many plausible matches to choose among.
  p.max_radius = p.max_normal = 0.6;
  p.max_length = 0.7;
  p.max_orientation = 1.5;
  p.min_length = 0.1;
  return p;
}

// The oracle of PlausibleCorrespondences: every pair through CorrespondenceCost, at the
// distances the search uses, sorted as the search sorts (cost, then indices).
std::vector<Correspondence> EveryPairThroughTheCost(const PdsFeatures& q, const PdsFeatures& t, const PdsSettings& p) {
  std::vector<Correspondence> want;
  for (int i = 0; i < q.size(); ++i) {
    for (int j = 0; j < t.size(); ++j) {
      const double distance = DescriptorDistance(q.descriptors.row(i).data(), t.descriptors.row(j).data(),
                                                 static_cast<int>(q.descriptors.cols()));
      const double cost = CorrespondenceCost(q, i, t, j, distance, p);
      if (cost >= 0) want.push_back({i, j, cost});
    }
  }
  std::sort(want.begin(), want.end(), [](const Correspondence& a, const Correspondence& b) {
    if (a.cost != b.cost) return a.cost < b.cost;
    return a.query != b.query ? a.query < b.query : a.target < b.target;
  });
  return want;
}

// The same correspondences in the same order, costs to the bit.
void ExpectSameCorrespondences(const std::vector<Correspondence>& got, const std::vector<Correspondence>& want,
                               int round) {
  ASSERT_EQ(got.size(), want.size()) << "round " << round;
  for (std::size_t k = 0; k < want.size(); ++k) {
    EXPECT_EQ(got[k].query, want[k].query) << "round " << round;
    EXPECT_EQ(got[k].target, want[k].target) << "round " << round;
    EXPECT_EQ(got[k].cost, want[k].cost) << "round " << round;
  }
}

TEST(PdsCostTest, HandComputedCorrespondenceAndChordCosts) {
  PdsFeatures q, t;
  q.positions.resize(2, 3);
  q.positions << 1, 0, 0, 0, 2, 0;
  q.normals.resize(2, 3);
  q.normals << 1, 0, 0, 0, 0, 1;
  q.ravg = 1.0;
  q.mean_chord = 2.0;
  t = q;
  t.positions << 1.1, 0, 0, 0, 2, 0;
  t.normals << 0.8, 0.6, 0, 0, 0, 1;
  std::vector<float> d = {0.1f, 0.2f, 0.4f};
  q.rtd = {RankToDifference::FromSorted(d.data(), 3), RankToDifference::FromSorted(d.data(), 3)};
  t.rtd = q.rtd;
  q.Finish();
  t.Finish();
  PdsSettings p;
  p.max_radius = p.max_normal = 1;
  p.max_length = p.max_orientation = 2;
  p.min_length = 0;
  // C_radius = |1 - 1.1| = 0.1; C_normal = |1 - 0.8| = 0.2; D = 0.15 -> ranks 1.5 + 1.5 = 3.
  // The default rank cost is linear (gamma_rank 1); §5.2's is the fourth power.
  EXPECT_NEAR(CorrespondenceCost(q, 0, t, 0, 0.15, p), 0.01 * 3.0 + 0.1 * 0.1 + 0.2 * 0.2,
              1e-6);  // RTD distances are float
  p.gamma_rank = 4;
  const double c = CorrespondenceCost(q, 0, t, 0, 0.15, p);
  EXPECT_NEAR(c, 0.01 * std::pow(3.0, 4) + 0.1 * 0.1 + 0.2 * 0.2, 1e-6);
  p.max_radius = 0.05;
  EXPECT_LT(CorrespondenceCost(q, 0, t, 0, 0.15, p), 0);  // the radius threshold rejects it
  p.max_radius = 1;
  p.use_rank = false;
  EXPECT_NEAR(CorrespondenceCost(q, 0, t, 0, 0.15, p), 0.15 + 0.01 + 0.04, 1e-12);
  // Chord between correspondences (0,0) and (1,1): lengths sqrt(5)/2 vs sqrt(5.21)/2.
  const double lq = std::sqrt(5.0) / 2, lt = std::sqrt(1.21 + 4) / 2;
  const double c_length = std::abs(lq - lt) / std::max(lq, lt);
  const Eigen::Vector3d vq = Eigen::Vector3d(-1, 2, 0).normalized(), vt = Eigen::Vector3d(-1.1, 2, 0).normalized();
  const double c_orient = 0 + std::abs(std::abs(vq.x()) - std::abs(vt.dot(Eigen::Vector3d(0.8, 0.6, 0)))) + 0;
  EXPECT_NEAR(ChordCost(q, t, {0, 0, 0}, {1, 1, 0}, p), c_length * c_length + c_orient * c_orient, 1e-12);
  EXPECT_LT(ChordCost(q, t, {0, 0, 0}, {0, 1, 0}, p), 0);  // one query feature used twice
  p.min_length = 10;
  EXPECT_LT(ChordCost(q, t, {0, 0, 0}, {1, 1, 0}, p), 0);  // features closer than min_length
}

// A mesh without retrieval lists of its own (an unclassified one) has no mapping: its side of
// C_rank is the other side's rank, whichever side it is; with neither, the shape term is L2.
TEST(PdsCostTest, AMeshWithoutAMappingTakesTheOtherSidesRank) {
  PdsFeatures q, t;
  q.positions.resize(1, 3);
  q.positions << 1, 0, 0;
  q.normals.resize(1, 3);
  q.normals << 1, 0, 0;
  t = q;
  t.positions << 1.1, 0, 0;
  t.normals << 0.8, 0.6, 0;
  std::vector<float> d = {0.1f, 0.2f, 0.4f};
  q.rtd = {RankToDifference::FromSorted(d.data(), 3)};
  q.Finish();
  t.Finish();
  PdsSettings p;
  p.max_radius = p.max_normal = 1;
  // D = 0.15 is rank 1.5 in the query's list: C_rank = 1.5 + 1.5.
  const double expected = 0.01 * 3.0 + 0.1 * 0.1 + 0.2 * 0.2;
  EXPECT_NEAR(CorrespondenceCost(q, 0, t, 0, 0.15, p), expected, 1e-6);
  EXPECT_NEAR(CorrespondenceCost(t, 0, q, 0, 0.15, p), expected, 1e-6);
  p.max_rank = 2.9;  // the threshold holds the doubled rank
  EXPECT_LT(CorrespondenceCost(q, 0, t, 0, 0.15, p), 0);
  EXPECT_LT(CorrespondenceCost(t, 0, q, 0, 0.15, p), 0);
  q.rtd.clear();
  EXPECT_NEAR(CorrespondenceCost(q, 0, t, 0, 0.15, p), p.alpha_l2 * std::pow(0.15, p.gamma_l2) + 0.01 + 0.04, 1e-12);
}

TEST(PdsCostTest, DistinctionWeightScalesATargetCorrespondenceByOneMinusBetaTimesItsScore) {
  PdsFeatures q, t;
  q.positions.resize(2, 3);
  q.positions << 1, 0, 0, 0, 2, 0;
  q.normals.resize(2, 3);
  q.normals << 1, 0, 0, 0, 0, 1;
  t = q;
  t.positions << 1.1, 0, 0, 0, 2, 0;
  t.normals << 0.8, 0.6, 0, 0, 0, 1;
  q.Finish();
  t.Finish();
  PdsSettings p;
  p.use_rank = false;
  p.max_rank = 0;
  p.max_radius = p.max_normal = 1;
  // Unweighted: L2 0.15 + C_radius^2 0.01 + C_normal^2 0.04 = 0.2.
  EXPECT_NEAR(CorrespondenceCost(q, 0, t, 0, 0.15, p), 0.2, 1e-12);
  p.distinction_weight = 0.5;
  EXPECT_NEAR(CorrespondenceCost(q, 0, t, 0, 0.15, p), 0.2, 1e-12);  // a target without scores
  t.distinction = {0.6, 0.2};
  EXPECT_NEAR(CorrespondenceCost(q, 0, t, 0, 0.15, p), 0.2 * (1 - 0.5 * 0.6), 1e-12);
  q.distinction = {0.0, 0.0};  // the query's scores take no part
  EXPECT_NEAR(CorrespondenceCost(q, 0, t, 0, 0.15, p), 0.14, 1e-12);
  p.distinction_weight = 1;
  t.distinction = {1.7, 0.2};  // scores are clamped to [0, 1]: the cost reaches 0, never below
  EXPECT_NEAR(CorrespondenceCost(q, 0, t, 0, 0.15, p), 0.0, 1e-12);
  t.distinction = {std::numeric_limits<double>::quiet_NaN(), 0.2};  // no score: unweighted
  EXPECT_NEAR(CorrespondenceCost(q, 0, t, 0, 0.15, p), 0.2, 1e-12);
  // The chord terms are not weighted.
  p.min_length = 0;
  p.max_length = p.max_orientation = 2;
  const double chord = ChordCost(q, t, {0, 0, 0}, {1, 1, 0}, p);
  p.distinction_weight = 0;
  EXPECT_EQ(ChordCost(q, t, {0, 0, 0}, {1, 1, 0}, p), chord);
  // A rejected pair stays rejected.
  p.distinction_weight = 0.5;
  p.max_radius = 0.05;
  EXPECT_LT(CorrespondenceCost(q, 0, t, 0, 0.15, p), 0);
  // Subsets carry the scores.
  t.distinction = {0.6, 0.2};
  EXPECT_EQ(SubsetFeatures(t, {1}).distinction, std::vector<double>{0.2});
  EXPECT_TRUE(SubsetFeatures(PdsFeatures(q), {}).distinction.empty());
}

// PlausibleCorrespondences rejects pairs beyond either feature's rank reach before computing
// ranks; its answer equals CorrespondenceCost applied to every pair, for whole-list RTDs and
// for prefixes with an extrapolated tail, at thresholds that reject many or few pairs.
TEST(PdsCostTest, PlausibleCorrespondencesEqualEveryPairThroughTheCost) {
  Rng rng(17);
  for (int round = 0; round < 36; ++round) {
    // Short descriptors, and long ones whose distances can stop early at a reach.
    const int dim = std::vector<int>{6, 37, 51}[static_cast<std::size_t>(round / 12)];
    PdsFeatures q = RandomObject(rng, 20, dim), t = RandomObject(rng, 15, dim);
    if (round % 4 == 3) {  // equal radius ratios and a non-finite one take the other paths
      q.positions.row(3) = q.positions.row(2);
      q.positions.row(4) = q.positions.row(2);
      t.positions.row(5) = q.positions.row(2);
      q.ravg = t.ravg = 1.2;
      q.Finish();
      t.Finish();
      q.radius_ratio[7] = std::numeric_limits<double>::quiet_NaN();
      if (round % 8 == 7) t.radius_ratio[1] = std::numeric_limits<double>::infinity();
    }
    if (round % 2 == 1) {  // maintained prefixes of longer lists: Rank extrapolates a tail
      for (PdsFeatures* f : {&q, &t}) {
        for (RankToDifference& r : f->rtd) {
          std::vector<float> d;
          for (int i = 0; i < 5; ++i) d.push_back(static_cast<float>(0.1 * (i + 1) * (1 + rng.Uniform())));
          std::sort(d.begin(), d.end());
          r = RankToDifference(RtdRanks(16), {d[0], d[1], d[2], d[3], d[4]}, 300);
        }
      }
    }
    // Unclassified meshes have no mapping: the target's side or the query's.
    if (round % 10 == 4) t.rtd.clear();
    if (round % 10 == 9) q.rtd.clear();
    PdsSettings p = Loose();
    p.max_rank = std::vector<double>{3, 8, 20, 64, 256, 0}[static_cast<std::size_t>(round % 6)];
    p.use_rank = round % 3 != 2;
    const std::vector<Correspondence> got = PlausibleCorrespondences(q, t, p);
    ExpectSameCorrespondences(got, EveryPairThroughTheCost(q, t, p), round);
    if (p.max_rank == 8) {
      EXPECT_LT(got.size(), static_cast<std::size_t>(q.size() * t.size()));
    }
  }
}

// ReachWithin bounds where Rank passes a threshold: everything beyond ranks higher.
TEST(PdsCostTest, RankReachBoundsTheRankThreshold) {
  Rng rng(3);
  const RankToDifference whole =
      RankToDifference::FromSorted(std::vector<float>{0.1f, 0.2f, 0.4f, 0.5f, 0.9f}.data(), 5);
  const RankToDifference prefix(RtdRanks(8), {0.1f, 0.15f, 0.3f, 0.45f}, 500);
  for (const RankToDifference* r : {&whole, &prefix}) {
    for (double threshold : {0.5, 1.0, 3.0, 7.9, 8.0, 100.0, 499.0, 500.0, 1e6}) {
      const double reach = r->ReachWithin(threshold);
      for (int s = 0; s < 2000; ++s) {
        const double d = rng.Uniform(0, 5);
        if (d > reach) {
          EXPECT_GT(r->Rank(d), threshold) << "d " << d << " reach " << reach;
        }
      }
    }
  }
  EXPECT_TRUE(std::isinf(whole.ReachWithin(5)));     // the whole list never ranks past its length
  EXPECT_TRUE(std::isinf(prefix.ReachWithin(500)));  // nor a tail past its cap
  EXPECT_FALSE(std::isinf(prefix.ReachWithin(100)));
}

TEST(PdsOptimalityTest, EqualsExhaustiveSearchOnRandomInstances) {
  Rng rng(12);
  for (int trial = 0; trial < 25; ++trial) {
    const int k = 1 + trial % 3;
    PdsSettings p = Loose();
    p.k = k;
    const PdsFeatures query = RandomObject(rng, 6, 4);
    std::vector<PdsFeatures> objects;
    for (int t = 0; t < 5; ++t) objects.push_back(RandomObject(rng, 5, 4));
    if (trial % 2 == 1) {
      // Distinction-weighted costs keep the search optimal.
      p.distinction_weight = 0.8;
      for (PdsFeatures& o : objects) {
        o.distinction.resize(static_cast<std::size_t>(o.size()));
        for (double& d : o.distinction) d = rng.Uniform(0, 1);
      }
    }
    std::vector<const PdsFeatures*> targets;
    for (const PdsFeatures& o : objects) targets.push_back(&o);
    const std::vector<TargetMatch> all = PriorityDrivenSearch(query, targets, p, static_cast<int>(targets.size()));
    double best = INFINITY;
    int best_target = -1;
    for (int t = 0; t < 5; ++t) {
      const TargetMatch ex = ExhaustiveBestMatch(query, objects[static_cast<std::size_t>(t)], p);
      ASSERT_EQ(all[static_cast<std::size_t>(t)].complete, ex.complete) << "trial " << trial << " target " << t;
      if (!ex.complete) continue;
      EXPECT_NEAR(all[static_cast<std::size_t>(t)].cost, ex.cost, 1e-9) << "trial " << trial << " target " << t;
      EXPECT_EQ(all[static_cast<std::size_t>(t)].pairs.size(), static_cast<std::size_t>(k));
      if (ex.cost < best) {
        best = ex.cost;
        best_target = t;
      }
    }
    // With c = 1 the search stops at the overall best target, which it has matched optimally.
    const std::vector<TargetMatch> one = PriorityDrivenSearch(query, targets, p, 1);
    int complete = 0;
    for (int t = 0; t < 5; ++t) {
      if (!one[static_cast<std::size_t>(t)].complete) continue;
      ++complete;
      EXPECT_EQ(t, best_target);
      EXPECT_NEAR(one[static_cast<std::size_t>(t)].cost, best, 1e-9);
    }
    EXPECT_EQ(complete, best_target >= 0 ? 1 : 0);
  }
}

TEST(PdsOptimalityTest, DeterministicAndCompleteMatchesRespectTheRules) {
  Rng rng(3);
  const PdsFeatures query = RandomObject(rng, 20, 6);
  std::vector<PdsFeatures> objects;
  for (int t = 0; t < 8; ++t) objects.push_back(RandomObject(rng, 10, 6));
  std::vector<const PdsFeatures*> targets;
  for (const PdsFeatures& o : objects) targets.push_back(&o);
  PdsSettings p = Loose();
  PdsStats stats;
  const std::vector<TargetMatch> a = PriorityDrivenSearch(query, targets, p, 8, &stats);
  const std::vector<TargetMatch> b = PriorityDrivenSearch(query, targets, p, 8);
  EXPECT_GT(stats.correspondences, 0);
  for (std::size_t t = 0; t < a.size(); ++t) {
    EXPECT_EQ(a[t].cost, b[t].cost);
    if (!a[t].complete) continue;
    double sum = 0;
    for (std::size_t i = 0; i < a[t].pairs.size(); ++i) {
      sum += a[t].pairs[i].cost;
      for (std::size_t j = i + 1; j < a[t].pairs.size(); ++j) {
        const double chord = ChordCost(query, objects[t], a[t].pairs[i], a[t].pairs[j], p);
        ASSERT_GE(chord, 0);
        sum += chord;
      }
    }
    EXPECT_NEAR(sum, a[t].cost, 1e-9);
  }
  // No correspondences at all: nothing complete, nothing crashes.
  PdsFeatures empty;
  empty.Finish();
  const std::vector<TargetMatch> none = PriorityDrivenSearch(empty, targets, p, 8);
  for (const TargetMatch& m : none) EXPECT_FALSE(m.complete);
}

}  // namespace
}  // namespace shapedb::engine
