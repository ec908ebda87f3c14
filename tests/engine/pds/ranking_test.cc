#include "engine/pds/ranking.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "engine/common/random.h"
#include "engine/distinction/selection.h"
#include "tests/engine/pds/pds_test_util.h"

namespace shapedb::engine {
namespace {

using testing::RandomObject;

TargetTally Tally(int matched, double cost) {
  TargetTally t;
  t.matched = matched;
  t.credit = matched;
  t.cost = cost;
  return t;
}

// A scale's weight multiplies its match's cost and correspondences in the tally (not the
// correspondence and complete-scale counts a match reports), and the ranking counts the
// weighted correspondences.
TEST(RankingTest, AScalesWeightMultipliesItsCostAndCorrespondences) {
  TargetMatch two;  // a partial match of 2 correspondences costing 0.5
  two.size = 2;
  two.cost = 0.5;
  TargetMatch three;  // a complete match of 3 costing 0.25
  three.size = 3;
  three.complete = true;
  three.cost = 0.25;
  TargetTally t;
  AddToTally(two, &t, 2.0);
  AddToTally(three, &t, 0.5);
  EXPECT_EQ(t.matched, 5);
  EXPECT_EQ(t.complete, 1);
  EXPECT_DOUBLE_EQ(t.cost, 2.0 * 0.5 + 0.5 * 0.25);
  EXPECT_DOUBLE_EQ(t.credit, 2.0 * 2 + 0.5 * 3);
  // With a price of 0.7: 1.125 - 0.7 x 5.5 = -2.725, against an unweighted tally of the same
  // matches, 0.75 - 0.7 x 5 = -2.75.
  EXPECT_DOUBLE_EQ(PenalizedCost(t, 0.7), 1.125 - 0.7 * 5.5);
  TargetTally plain;
  AddToTally(two, &plain);
  AddToTally(three, &plain);
  EXPECT_DOUBLE_EQ(plain.credit, 5);
  EXPECT_TRUE(RanksBefore(plain, t, 0.7));
  // Matched first, the weighted count decides: 5.5 before 5 although 5 costs less.
  EXPECT_TRUE(RanksBefore(t, plain, 0));
  // Weight 0: the scale adds nothing to the cost or the credit.
  TargetTally none;
  AddToTally(two, &none, 0.0);
  EXPECT_EQ(none.cost, 0);
  EXPECT_EQ(none.credit, 0);
  EXPECT_EQ(none.matched, 2);
}

// The score results report is the cost plus the price of each correspondence missing from k at
// every scale, so it orders targets as the penalized cost does; with no price it is the cost.
TEST(RankingTest, TheReportedScoreIsTheCostPlusThePriceOfWhatIsMissing) {
  const TargetTally a = Tally(9, 1.75), b = Tally(6, 0.25);
  // k = 3 at 4 scales: 12 correspondences in all; a lacks 3, b lacks 6.
  EXPECT_DOUBLE_EQ(RankingScore(a, 0.7, 12), 1.75 + 0.7 * 3);
  EXPECT_DOUBLE_EQ(RankingScore(b, 0.7, 12), 0.25 + 0.7 * 6);
  EXPECT_TRUE(RanksBefore(a, b, 0.7));
  EXPECT_LT(RankingScore(a, 0.7, 12), RankingScore(b, 0.7, 12));
  EXPECT_NEAR(RankingScore(a, 0.7, 12) - RankingScore(b, 0.7, 12), PenalizedCost(a, 0.7) - PenalizedCost(b, 0.7),
              1e-12);
  EXPECT_EQ(RankingScore(b, 0, 12), 0.25);
}

TEST(RankingTest, CorrespondencesMatchedComeBeforeCost) {
  // A complete match, however costly, before any partial one; a deeper partial before a
  // shallower one; equal depth by cost.
  EXPECT_TRUE(RanksBefore(Tally(3, 1e8), Tally(2, 0.1), 0));
  EXPECT_TRUE(RanksBefore(Tally(2, 50), Tally(1, 0.1), 0));
  EXPECT_TRUE(RanksBefore(Tally(2, 0.5), Tally(2, 0.6), 0));
  EXPECT_FALSE(RanksBefore(Tally(2, 0.5), Tally(2, 0.5), 0));
  EXPECT_FALSE(RanksBefore(Tally(1, 0.1), Tally(2, 50), 0));
}

TEST(RankingTest, AMissingCostRanksByCostPlusItsPriceForEachCorrespondenceMissing) {
  // With a missing correspondence priced at 1, a complete 3-match costing 2.5 (2.5 + 0 missing)
  // ranks after a 2-match costing 1 (1 + 1 x 1 missing), before one costing 1.6 (2.6), and ties
  // with one costing 1.5.
  EXPECT_DOUBLE_EQ(PenalizedCost(Tally(3, 2.5), 1), -0.5);
  EXPECT_TRUE(RanksBefore(Tally(2, 1.0), Tally(3, 2.5), 1));
  EXPECT_FALSE(RanksBefore(Tally(3, 2.5), Tally(2, 1.0), 1));
  EXPECT_TRUE(RanksBefore(Tally(3, 2.5), Tally(2, 1.6), 1));
  EXPECT_FALSE(RanksBefore(Tally(3, 2.5), Tally(2, 1.5), 1));
  EXPECT_FALSE(RanksBefore(Tally(2, 1.5), Tally(3, 2.5), 1));
  // Nothing found (0, 0) ranks after a 1-match cheaper than the price, before a dearer one.
  EXPECT_TRUE(RanksBefore(Tally(1, 0.4), Tally(0, 0), 1));
  EXPECT_TRUE(RanksBefore(Tally(0, 0), Tally(1, 1.4), 1));
  // A price above every cost difference is the matched-first order.
  const std::vector<TargetTally> t = {Tally(1, 0.2), Tally(3, 9), Tally(2, 0.5), Tally(3, 4), Tally(0, 0)};
  EXPECT_EQ(OrderByTally(t, 1e6), OrderByTally(t, 0));
  EXPECT_EQ(OrderByTally(t, 0), (std::vector<std::size_t>{3, 1, 2, 0, 4}));
  // At 1 the penalized costs are -0.8, 6, -1.5, 1, 0.
  EXPECT_EQ(OrderByTally(t, 1), (std::vector<std::size_t>{2, 0, 4, 3, 1}));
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
  EXPECT_TRUE(RanksBefore(b, a, 0));
  EXPECT_EQ(OrderByTally({a, b}, 0), (std::vector<std::size_t>{1, 0}));
}

TEST(RankingTest, TiesKeepTheirOrder) {
  const std::vector<TargetTally> t = {Tally(1, 5), Tally(3, 9), Tally(1, 5), Tally(3, 9), Tally(0, 0)};
  EXPECT_EQ(OrderByTally(t, 0), (std::vector<std::size_t>{1, 3, 0, 2, 4}));
}

// The ranking relies on each incomplete target's best match being its deepest plausible
// partial match, the cheapest of that depth: checked against enumeration of every subset.
TEST(RankingTest, IncompleteTargetsCarryTheirDeepestCheapestPartialMatch) {
  Rng rng(41);
  int partial = 0, complete = 0, nothing = 0;
  for (int trial = 0; trial < 30; ++trial) {
    PdsSettings p;
    p.k = 2 + trial % 3;
    // Tight enough that many targets stop short of k, loose enough that most find something.
    p.max_radius = p.max_normal = 0.45;
    p.max_length = 0.35;
    p.max_orientation = 0.6;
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
    const std::vector<TargetMatch> found = PriorityDrivenSearch(query, targets, p, static_cast<int>(targets.size()));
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

// A few random objects searched at two scales, loose enough that targets are complete,
// partial and empty.
struct TwoScales {
  std::vector<PdsFeatures> query;                 // per scale
  std::vector<std::vector<double>> priority;      // per scale, per query feature
  std::vector<std::vector<PdsFeatures>> targets;  // per scale, per target
  PdsSettings settings;

  std::vector<ScaleSearch> Search() const {
    std::vector<ScaleSearch> out(query.size());
    for (std::size_t s = 0; s < query.size(); ++s) {
      out[s].query = &query[s];
      out[s].query_priority = &priority[s];
      for (const PdsFeatures& t : targets[s]) out[s].targets.push_back(&t);
    }
    return out;
  }
};

TwoScales RandomTwoScales(std::uint64_t seed, int n_targets) {
  Rng rng(seed);
  TwoScales x;
  x.settings.k = 2;
  x.settings.max_radius = x.settings.max_normal = 0.45;
  x.settings.max_length = 0.4;
  x.settings.max_orientation = 0.7;
  x.settings.min_length = 0.2;
  for (int s = 0; s < 2; ++s) {
    x.query.push_back(RandomObject(rng, 12, 3));
    std::vector<double> prio;
    for (int i = 0; i < 12; ++i) prio.push_back(rng.Uniform());
    x.priority.push_back(prio);
    std::vector<PdsFeatures> targets;
    for (int t = 0; t < n_targets; ++t) targets.push_back(RandomObject(rng, 6, 3));
    x.targets.push_back(std::move(targets));
  }
  return x;
}

// SearchAndRank is the one ranking path of Query and the evaluation: it must be exactly the
// per-scale searches to the end, tallied in scale order and ranked by RankTargets.
TEST(SearchAndRankTest, EqualsPerScaleSearchesTalliedAndRanked) {
  for (std::uint64_t seed = 1; seed <= 6; ++seed) {
    const TwoScales x = RandomTwoScales(seed, 9);
    const RankedTargets got = SearchAndRank(x.Search(), x.settings);
    std::vector<TargetTally> want(9);
    for (std::size_t s = 0; s < 2; ++s) {
      std::vector<const PdsFeatures*> t;
      for (const PdsFeatures& f : x.targets[s]) t.push_back(&f);
      const std::vector<TargetMatch> m = PriorityDrivenSearch(x.query[s], t, x.settings, 9);
      for (std::size_t i = 0; i < m.size(); ++i) {
        AddToTally(m[i], &want[i]);
        EXPECT_EQ(got.matches[s][i].cost, m[i].cost);
        EXPECT_EQ(got.matches[s][i].size, m[i].size);
      }
    }
    EXPECT_EQ(got.order, OrderByTally(want, x.settings.missing_cost)) << "seed " << seed;
    for (std::size_t i = 0; i < want.size(); ++i) {
      EXPECT_EQ(got.tallies[i].matched, want[i].matched);
      EXPECT_EQ(got.tallies[i].cost, want[i].cost);
    }
  }
}

// Excluding a target (the query itself) is the same as leaving it out of the list.
TEST(SearchAndRankTest, AnExcludedTargetIsNeitherSearchedNorRanked) {
  const TwoScales x = RandomTwoScales(11, 8);
  for (std::size_t excluded = 0; excluded < 8; ++excluded) {
    const RankedTargets got = SearchAndRank(x.Search(), x.settings, excluded);
    TwoScales without = x;
    for (auto& t : without.targets) t.erase(t.begin() + static_cast<std::ptrdiff_t>(excluded));
    const RankedTargets want = SearchAndRank(without.Search(), without.settings);
    ASSERT_EQ(got.order.size(), 7u);
    for (std::size_t r = 0; r < 7; ++r) {
      const std::size_t w = want.order[r];
      EXPECT_EQ(got.order[r], w < excluded ? w : w + 1) << "excluded " << excluded << " rank " << r;
    }
    EXPECT_EQ(got.tallies[excluded].matched, 0);
    EXPECT_TRUE(got.matches[0][excluded].pairs.empty());
  }
}

// Fast mode searches only the query's most distinctive features, spaced min_length x RAVG;
// the correspondences it reports still index the query's full feature set.
TEST(SearchAndRankTest, FastModeSearchesTheQuerysTopFeaturesAndReportsFullIndices) {
  TwoScales x = RandomTwoScales(5, 7);
  x.settings.fast = true;
  x.settings.fast_features = 5;
  const RankedTargets got = SearchAndRank(x.Search(), x.settings);
  int pairs = 0;
  for (std::size_t s = 0; s < 2; ++s) {
    const std::vector<int> rows =
        SelectSpread(x.query[s].positions, x.priority[s], x.settings.min_length * x.query[s].ravg, 5);
    ASSERT_LE(rows.size(), 5u);
    const PdsFeatures subset = SubsetFeatures(x.query[s], rows);
    std::vector<const PdsFeatures*> t;
    for (const PdsFeatures& f : x.targets[s]) t.push_back(&f);
    const std::vector<TargetMatch> want = PriorityDrivenSearch(subset, t, x.settings, 7);
    for (std::size_t i = 0; i < want.size(); ++i) {
      ASSERT_EQ(got.matches[s][i].pairs.size(), want[i].pairs.size());
      EXPECT_EQ(got.matches[s][i].cost, want[i].cost);
      for (std::size_t j = 0; j < want[i].pairs.size(); ++j) {
        EXPECT_EQ(got.matches[s][i].pairs[j].query, rows[static_cast<std::size_t>(want[i].pairs[j].query)]);
        EXPECT_EQ(got.matches[s][i].pairs[j].target, want[i].pairs[j].target);
        ++pairs;
      }
    }
  }
  EXPECT_GT(pairs, 0);
}

// Scale weights: the tallies are the per-scale matches weighted and summed, ranked by
// RankTargets; a weight of 0 ranks as searching without the scale does; weights of 1 are no
// weights.
TEST(SearchAndRankTest, ScaleWeightsWeighEachScalesMatchesInTheTally) {
  int changed = 0;  // weightings that changed an order
  for (std::uint64_t seed = 1; seed <= 6; ++seed) {
    for (double missing_cost : {0.0, 0.2}) {
      TwoScales x = RandomTwoScales(seed, 10);
      x.settings.missing_cost = missing_cost;
      const RankedTargets plain = SearchAndRank(x.Search(), x.settings);
      std::vector<ScaleSearch> ones = x.Search();
      for (ScaleSearch& s : ones) s.weight = 1;
      EXPECT_EQ(SearchAndRank(ones, x.settings).order, plain.order);
      std::vector<ScaleSearch> weighted = x.Search();
      weighted[0].weight = 3.0;
      weighted[1].weight = 0.25;
      const RankedTargets got = SearchAndRank(weighted, x.settings);
      std::vector<TargetTally> want(10);
      for (std::size_t s = 0; s < 2; ++s) {
        for (std::size_t t = 0; t < 10; ++t) AddToTally(plain.matches[s][t], &want[t], weighted[s].weight);
      }
      for (std::size_t t = 0; t < 10; ++t) {
        EXPECT_DOUBLE_EQ(got.tallies[t].cost, 3.0 * plain.matches[0][t].cost + 0.25 * plain.matches[1][t].cost);
        EXPECT_DOUBLE_EQ(got.tallies[t].credit, 3.0 * plain.matches[0][t].size + 0.25 * plain.matches[1][t].size);
        EXPECT_EQ(got.tallies[t].matched, plain.tallies[t].matched);
      }
      EXPECT_EQ(got.order, OrderByTally(want, missing_cost));
      changed += got.order != plain.order ? 1 : 0;
      // Weight 0 on the second scale: the first scale's ranking alone.
      std::vector<ScaleSearch> first_only = x.Search();
      first_only[1].weight = 0;
      std::vector<ScaleSearch> one_scale = x.Search();
      one_scale.pop_back();
      EXPECT_EQ(SearchAndRank(first_only, x.settings).order, SearchAndRank(one_scale, x.settings).order)
          << "seed " << seed;
    }
  }
  EXPECT_GT(changed, 2) << "the weights never changed an order";
}

TEST(SearchAndRankTest, ScaleWeightsAreOnePerScaleOfTheDatabase) {
  PdsSettings s;
  const std::vector<double> db = {0.25, 0.5, 1.0, 2.0};
  s.scale_weights = {1, 2, 0};
  const Result<std::vector<std::size_t>> short_list = ScalesToSearch(db, s);
  ASSERT_FALSE(short_list.ok());
  EXPECT_TRUE(short_list.status().IsInvalidArgument());
  EXPECT_NE(short_list.status().message().find("scale_weights"), std::string::npos);
  s.scale_weights = {1, 2, 0, 0.5};
  s.scales = {0.5, 2.0};
  EXPECT_EQ(ScalesToSearch(db, s).value(), (std::vector<std::size_t>{1, 3}));
  EXPECT_EQ(ScaleWeight(s, 1), 2);
  EXPECT_EQ(ScaleWeight(s, 3), 0.5);
  s.scale_weights.clear();
  EXPECT_EQ(ScaleWeight(s, 3), 1);
}

TEST(SearchAndRankTest, ScalesToSearchPicksTheRequestedOnesOrAll) {
  PdsSettings s;
  const std::vector<double> db = {0.25, 0.5, 1.0, 2.0};
  EXPECT_EQ(ScalesToSearch(db, s).value(), (std::vector<std::size_t>{0, 1, 2, 3}));
  s.scales = {2.0, 0.5, 3.0};  // 3.0 is not the database's: ignored
  EXPECT_EQ(ScalesToSearch(db, s).value(), (std::vector<std::size_t>{1, 3}));
  s.scales = {3.0};
  const Result<std::vector<std::size_t>> none = ScalesToSearch(db, s);
  ASSERT_FALSE(none.ok());
  EXPECT_TRUE(none.status().IsInvalidArgument());
  EXPECT_NE(none.status().message().find("0.25, 0.5, 1, 2"), std::string::npos) << none.status().ToString();
}

// Every public query option reaches the settings unchanged, and the fixed weights keep the
// base configuration's values.
TEST(PdsSettingsTest, SettingsOfCarriesEveryQueryOptionAndTheBaseWeights) {
  // Every number a query sets, each given a value no default has.
  double QueryOptions::*const reals[] = {
      &QueryOptions::max_rank,        &QueryOptions::alpha_rank, &QueryOptions::gamma_rank,
      &QueryOptions::max_radius,      &QueryOptions::max_normal, &QueryOptions::max_length,
      &QueryOptions::max_orientation, &QueryOptions::min_length, &QueryOptions::missing_cost};
  int QueryOptions::*const ints[] = {&QueryOptions::top, &QueryOptions::k, &QueryOptions::fast_features,
                                     &QueryOptions::max_target_features};
  bool QueryOptions::*const flags[] = {&QueryOptions::fast, &QueryOptions::use_rank, &QueryOptions::distinct};
  QueryOptions o;
  double value = 0.125;
  for (auto field : reals) o.*field = (value += 0.5);
  int n = 2;
  for (auto field : ints) o.*field = ++n;
  for (auto field : flags) o.*field = !(o.*field);
  o.scales = {0.5};
  const PdsSettings s = SettingsOf(o);
  for (auto field : reals) EXPECT_EQ(s.*field, o.*field);
  for (auto field : ints) EXPECT_EQ(s.*field, o.*field);
  for (auto field : flags) EXPECT_EQ(s.*field, o.*field);
  EXPECT_EQ(s.scales, o.scales);
  // The fixed weights keep the base configuration's values (§5.2).
  EXPECT_EQ(s.alpha_radius, 1);
  EXPECT_EQ(s.gamma_radius, 2);
  EXPECT_EQ(s.alpha_orient, 1);
  EXPECT_EQ(s.gamma_orient, 2);
  EXPECT_TRUE(ValidateSettings(s).ok());
}

TEST(PdsSettingsTest, ValidateSettingsNamesTheFieldOutOfRange) {
  const struct {
    void (*change)(PdsSettings&);
    const char* field;
  } cases[] = {
      {[](PdsSettings& s) { s.top = 0; }, "top"},
      {[](PdsSettings& s) { s.k = 0; }, "k"},
      {[](PdsSettings& s) { s.k = 17; }, "k"},
      {[](PdsSettings& s) { s.fast = true, s.fast_features = 0; }, "fast_features"},
      {[](PdsSettings& s) { s.max_target_features = -2; }, "max_target_features"},
      {[](PdsSettings& s) { s.max_rank = -1; }, "max_rank"},
      {[](PdsSettings& s) { s.max_radius = std::nan(""); }, "max_radius"},
      {[](PdsSettings& s) { s.min_length = -0.1; }, "min_length"},
      {[](PdsSettings& s) { s.distinction_weight = -0.1; }, "distinction_weight"},
      {[](PdsSettings& s) { s.distinction_weight = 1.01; }, "distinction_weight"},
      {[](PdsSettings& s) { s.missing_cost = -0.5; }, "missing_cost"},
      {[](PdsSettings& s) { s.missing_cost = std::nan(""); }, "missing_cost"},
      {[](PdsSettings& s) {
         s.scale_weights = {1, -0.5};
       },
       "scale_weights"},
      {[](PdsSettings& s) {
         s.scale_weights = {std::nan(""), 1};
       },
       "scale_weights"},
      {[](PdsSettings& s) { s.scale_weights = {std::numeric_limits<double>::infinity()}; }, "scale_weights"},
  };
  for (const auto& c : cases) {
    PdsSettings s;
    c.change(s);
    const Status st = ValidateSettings(s);
    EXPECT_TRUE(st.IsInvalidArgument()) << c.field;
    EXPECT_NE(st.message().find(c.field), std::string::npos) << st.ToString();
  }
  PdsSettings s;
  s.max_rank = std::numeric_limits<double>::infinity();  // no threshold at all is allowed
  EXPECT_TRUE(ValidateSettings(s).ok());
}

// SearchTop searches targets in the order of their bounds and stops early, yet its top is
// exactly SearchAndRank's, ties included, and never more targets are searched than exist.
// With a missing cost too (then bounded by BoundMatch's penalized cost), at prices that make
// cheap partial matches overtake deeper ones.
TEST(SearchAndRankTest, SearchTopIsTheTopOfTheFullRanking) {
  std::size_t searched_for_one = 0;
  int reordered = 0;  // searches whose order a missing cost changed
  for (std::uint64_t seed = 1; seed <= 8; ++seed) {
    for (double missing_cost : {0.0, 0.02, 0.2, 2.0}) {
      TwoScales x = RandomTwoScales(seed, 12);
      x.settings.fast = seed % 2 == 0;
      x.settings.fast_features = 6;
      x.settings.missing_cost = missing_cost;
      // Every third seed weighs its scales (the bounds weighted as the tallies are).
      const auto search = [&] {
        std::vector<ScaleSearch> out = x.Search();
        if (seed % 3 == 0) out[0].weight = 2.5, out[1].weight = 0.5;
        if (seed % 3 == 1 && seed > 1) out[0].weight = 0;
        return out;
      };
      const RankedTargets all = SearchAndRank(search(), x.settings);
      if (missing_cost > 0) {
        PdsSettings matched_first = x.settings;
        matched_first.missing_cost = 0;
        reordered += SearchAndRank(search(), matched_first).order != all.order ? 1 : 0;
      }
      for (std::size_t top : {std::size_t{1}, std::size_t{3}, std::size_t{12}, std::size_t{20}}) {
        std::size_t searched = 0;
        const RankedTargets got = SearchTop(search(), x.settings, top, &searched);
        const std::size_t n = std::min<std::size_t>(top, 12);
        ASSERT_EQ(got.order.size(), n) << "seed " << seed << " top " << top;
        EXPECT_LE(searched, 12u);
        if (top == 1 && missing_cost == 0) searched_for_one += searched;
        for (std::size_t r = 0; r < n; ++r) {
          const std::size_t t = all.order[r];
          EXPECT_EQ(got.order[r], t) << "seed " << seed << " top " << top << " rank " << r;
          EXPECT_EQ(got.tallies[t].matched, all.tallies[t].matched);
          EXPECT_EQ(got.tallies[t].cost, all.tallies[t].cost);
          for (std::size_t s = 0; s < 2; ++s) {
            ASSERT_EQ(got.matches[s][t].pairs.size(), all.matches[s][t].pairs.size());
            for (std::size_t p = 0; p < got.matches[s][t].pairs.size(); ++p) {
              EXPECT_EQ(got.matches[s][t].pairs[p].query, all.matches[s][t].pairs[p].query);
              EXPECT_EQ(got.matches[s][t].pairs[p].target, all.matches[s][t].pairs[p].target);
            }
          }
        }
      }
    }
  }
  EXPECT_LT(searched_for_one, 8u * 12u) << "the bounds never stopped a search early";
  EXPECT_GT(reordered, 4) << "the missing costs never changed an order";
}

// The bounds hold: no target's best match has more correspondences than BoundMatch allows, nor,
// holding that many, less cost.
TEST(SearchAndRankTest, BoundMatchBoundsEveryTargetsBestMatch) {
  int tight = 0;
  int penalized_negative = 0;
  for (std::uint64_t seed = 1; seed <= 6; ++seed) {
    const TwoScales x = RandomTwoScales(seed, 10);
    for (std::size_t s = 0; s < 2; ++s) {
      const std::vector<double> reach = RankReach(x.query[s], x.settings);
      for (const PdsFeatures& t : x.targets[s]) {
        const MatchBound b = BoundMatch(x.query[s], t, x.settings, reach);
        const TargetMatch m = ExhaustiveBestMatch(x.query[s], t, x.settings);
        EXPECT_LE(m.size, b.size);
        PdsSettings unpriced = x.settings;
        unpriced.missing_cost = 0;
        EXPECT_EQ(BoundMatch(x.query[s], t, unpriced, reach).penalized, 0);
        for (double missing_cost : {0.01, 0.1, 1.0}) {
          PdsSettings priced = x.settings;
          priced.missing_cost = missing_cost;
          const double least = BoundMatch(x.query[s], t, priced, reach).penalized;
          EXPECT_GE(m.cost - missing_cost * m.size, least - 1e-9 * (1 + std::abs(least)));
          penalized_negative += least < 0 ? 1 : 0;
        }
        if (m.size == b.size && b.size > 0) {
          EXPECT_GE(m.cost, b.cost - 1e-9 * (1 + b.cost));
          ++tight;
        }
      }
    }
  }
  EXPECT_GT(tight, 20);
  EXPECT_GT(penalized_negative, 20);
}

}  // namespace
}  // namespace shapedb::engine
