#include "engine/eval/benchmark.h"

#include <algorithm>
#include <cmath>

#include <gtest/gtest.h>

#include "engine/common/random.h"

namespace shapedb::engine {
namespace {

TEST(ScoreRankedListTest, HandComputedList) {
  // Class of 4 (3 relevant). Results: hit, miss, hit, miss, miss, hit, then misses.
  std::vector<char> rel = {1, 0, 1, 0, 0, 1, 0, 0, 0, 0};
  const RetrievalScores s = ScoreRankedList(rel, 4);
  EXPECT_DOUBLE_EQ(s.nearest_neighbor, 1.0);
  EXPECT_DOUBLE_EQ(s.first_tier, 2.0 / 3.0);  // ranks 1..3 hold 2 hits
  EXPECT_DOUBLE_EQ(s.second_tier, 1.0);       // ranks 1..6 hold all 3 hits
  const double dcg =
      (1.0 + 1.0 / std::log2(3.0) + 1.0 / std::log2(6.0)) / (1.0 + 1.0 / std::log2(2.0) + 1.0 / std::log2(3.0));
  EXPECT_DOUBLE_EQ(s.dcg, dcg);
  const double p = 3.0 / 32, r = 1.0;
  EXPECT_DOUBLE_EQ(s.e_measure, 2.0 / (1 / p + 1 / r));
}

TEST(ScoreRankedListTest, NoHitsAndPerfect) {
  const RetrievalScores none = ScoreRankedList({0, 0, 0, 0, 0}, 3);
  EXPECT_EQ(none.nearest_neighbor, 0);
  EXPECT_EQ(none.e_measure, 0);
  EXPECT_EQ(none.dcg, 0);
  const RetrievalScores perfect = ScoreRankedList({1, 1, 1, 0, 0, 0, 0}, 4);
  EXPECT_DOUBLE_EQ(perfect.nearest_neighbor, 1);
  EXPECT_DOUBLE_EQ(perfect.first_tier, 1);
  EXPECT_DOUBLE_EQ(perfect.second_tier, 1);
  EXPECT_DOUBLE_EQ(perfect.dcg, 1);
}

Classification ThreeClasses() {
  Classification c;
  c.classes.push_back({"a", "", {"1", "2", "3"}});
  c.classes.push_back({"b", "", {"4", "5", "6", "7"}});
  c.classes.push_back({"tiny", "", {"8", "9"}});        // 2 members: never a query
  c.classes.push_back({"-1", "", {"10", "11", "12"}});  // ignored as queries
  return c;
}

TEST(EvaluateDistanceMatrixTest, PerfectMatrixScoresOne) {
  const Classification cla = ThreeClasses();
  const std::vector<std::string> order = cla.ModelOrder();
  const auto cls = cla.ClassOfModel();
  const int n = static_cast<int>(order.size());
  std::vector<float> m(static_cast<std::size_t>(n * n));
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) {
      m[static_cast<std::size_t>(i * n + j)] =
          cls.at(order[static_cast<std::size_t>(i)]) == cls.at(order[static_cast<std::size_t>(j)]) ? 0.1f : 1.0f;
    }
  }
  Result<BenchmarkResult> r = EvaluateDistanceMatrix(m, cla);
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->per_model.size(), 7u);
  EXPECT_EQ(r->per_class.size(), 2u);
  for (const RetrievalScores* s : {&r->micro, &r->macro}) {
    EXPECT_DOUBLE_EQ(s->nearest_neighbor, 1);
    EXPECT_DOUBLE_EQ(s->first_tier, 1);
    EXPECT_DOUBLE_EQ(s->second_tier, 1);
    EXPECT_DOUBLE_EQ(s->dcg, 1);
  }
}

TEST(EvaluateDistanceMatrixTest, TiesBreakByLowerIndex) {
  // All distances equal: model 1's list is 2, 3, 4, ... so its first tier (C-1 = 2) is perfect.
  const Classification cla = ThreeClasses();
  const int n = 12;
  std::vector<float> m(static_cast<std::size_t>(n * n), 1.0f);
  const BenchmarkResult r = EvaluateDistanceMatrix(m, cla).value();
  EXPECT_EQ(r.per_model[0].model, "1");
  EXPECT_DOUBLE_EQ(r.per_model[0].scores.first_tier, 1.0);
  EXPECT_DOUBLE_EQ(r.per_model[0].scores.nearest_neighbor, 1.0);
  // Model 3 (last of class a) ranks 1, 2 first: also perfect. Model 4 ranks 1,2,3 first: NN miss.
  EXPECT_DOUBLE_EQ(r.per_model[3].scores.nearest_neighbor, 0.0);
  EXPECT_EQ(RankByDistance(m.data(), n, 5)[0], 0);
}

TEST(EvaluateDistanceMatrixTest, RandomMatrixIsNearChance) {
  Classification cla;
  const int classes = 10, per = 10;
  for (int c = 0; c < classes; ++c) {
    ClassNode node{"c" + std::to_string(c), "", {}};
    for (int k = 0; k < per; ++k) node.models.push_back(std::to_string(c * per + k));
    cla.classes.push_back(node);
  }
  const int n = classes * per;
  Rng rng(2);
  std::vector<float> m(static_cast<std::size_t>(n * n));
  for (float& v : m) v = static_cast<float>(rng.Uniform());
  const BenchmarkResult r = EvaluateDistanceMatrix(m, cla).value();
  // Chance: 9 of 99 others are relevant.
  EXPECT_NEAR(r.micro.nearest_neighbor, 9.0 / 99, 0.07);
  EXPECT_NEAR(r.micro.first_tier, 9.0 / 99, 0.03);
  EXPECT_NEAR(r.micro.second_tier, 18.0 / 99, 0.04);
  EXPECT_LT(r.micro.dcg, 0.45);
}

TEST(EvaluateDistanceMatrixTest, BadMatricesAreRefused) {
  const Classification cla = ThreeClasses();
  EXPECT_TRUE(EvaluateDistanceMatrix(std::vector<float>(10, 1.0f), cla).status().IsInvalidArgument());
  std::vector<float> m(144, 1.0f);
  m[5] = -1;
  EXPECT_TRUE(EvaluateDistanceMatrix(m, cla).status().IsInvalidArgument());
  m[5] = std::nanf("");
  EXPECT_TRUE(EvaluateDistanceMatrix(m, cla).status().IsInvalidArgument());
}

// EvaluateRankings is the one scorer: with every other model in each list it is the matrix's
// score, and with a subset it counts C from the list (1 + the members of the query's class in it).
TEST(EvaluateRankingsTest, FullListsScoreAsTheMatrix) {
  const Classification cla = ThreeClasses();
  const int n = 12;
  Rng rng(7);
  std::vector<float> m(static_cast<std::size_t>(n * n));
  for (float& v : m) v = static_cast<float>(rng.Uniform());
  std::vector<std::vector<int>> ranked(n);
  for (int q = 0; q < n; ++q) ranked[static_cast<std::size_t>(q)] = RankByDistance(m.data() + q * n, n, q);
  const BenchmarkResult a = EvaluateDistanceMatrix(m, cla).value(), b = EvaluateRankings(ranked, cla).value();
  ASSERT_EQ(a.per_model.size(), b.per_model.size());
  for (std::size_t i = 0; i < a.per_model.size(); ++i) EXPECT_EQ(a.per_model[i].scores.dcg, b.per_model[i].scores.dcg);
  EXPECT_EQ(a.micro.dcg, b.micro.dcg);
  EXPECT_EQ(a.macro.nearest_neighbor, b.macro.nearest_neighbor);
}

TEST(EvaluateRankingsTest, HeldOutListsCountTheirOwnClassMembers) {
  const Classification cla = ThreeClasses();
  std::vector<std::vector<int>> ranked(12);
  // Model "4" (index 3, class b of 4) against 5 targets holding 2 of its class, at ranks 2 and 4.
  ranked[3] = {0, 4, 1, 5, 9};
  const BenchmarkResult r = EvaluateRankings(ranked, cla).value();
  ASSERT_EQ(r.per_model.size(), 1u);
  const RetrievalScores want = ScoreRankedList({0, 1, 0, 1, 0}, 3);  // C = 1 + 2 members
  EXPECT_EQ(r.per_model[0].scores.dcg, want.dcg);
  EXPECT_EQ(r.per_model[0].scores.first_tier, want.first_tier);
  // A list without a member of the query's class is no query; nor is one of a 2-member class.
  ranked[3] = {0, 1, 2};
  ranked[7] = {0, 8};
  EXPECT_TRUE(EvaluateRankings(ranked, cla).status().IsInvalidArgument());
  // Repeats, the query itself and indices out of range are refused.
  for (const std::vector<int>& bad : std::vector<std::vector<int>>{{4, 4}, {3, 4}, {12}, {-1}}) {
    ranked[3] = bad;
    EXPECT_TRUE(EvaluateRankings(ranked, cla).status().IsInvalidArgument());
  }
  EXPECT_TRUE(EvaluateRankings(std::vector<std::vector<int>>(3), cla).status().IsInvalidArgument());
}

TEST(StratifiedFoldsTest, EveryClassSpreadAndFoldsBalanced) {
  Classification cla;
  Rng sizes(3);
  int total = 0;
  for (int c = 0; c < 40; ++c) {
    ClassNode node{"c" + std::to_string(c), "", {}};
    const auto size = static_cast<int>(sizes.UniformInt(1, 23));
    for (int k = 0; k < size; ++k) node.models.push_back(std::to_string(total++));
    cla.classes.push_back(node);
  }
  for (int folds : {2, 5, 7}) {
    const std::vector<int> f = StratifiedFolds(cla, folds, 11).value();
    ASSERT_EQ(f.size(), static_cast<std::size_t>(total));
    std::vector<int> size(static_cast<std::size_t>(folds), 0);
    std::size_t at = 0;
    for (const ClassNode& c : cla.classes) {
      std::vector<int> in_class(static_cast<std::size_t>(folds), 0);
      for (std::size_t k = 0; k < c.models.size(); ++k, ++at) {
        ASSERT_GE(f[at], 0);
        ASSERT_LT(f[at], folds);
        ++in_class[static_cast<std::size_t>(f[at])];
        ++size[static_cast<std::size_t>(f[at])];
      }
      // Within a class the folds' shares differ by at most one.
      EXPECT_LE(*std::max_element(in_class.begin(), in_class.end()) -
                    *std::min_element(in_class.begin(), in_class.end()),
                1)
          << c.name;
    }
    EXPECT_LE(*std::max_element(size.begin(), size.end()) - *std::min_element(size.begin(), size.end()), 1);
    EXPECT_EQ(StratifiedFolds(cla, folds, 11).value(), f);  // deterministic
  }
  EXPECT_NE(StratifiedFolds(cla, 5, 11).value(), StratifiedFolds(cla, 5, 12).value());
  EXPECT_TRUE(StratifiedFolds(cla, 1, 0).status().IsInvalidArgument());
}

}  // namespace
}  // namespace shapedb::engine
