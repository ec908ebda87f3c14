#include <algorithm>
#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "engine/common/random.h"
#include "engine/distinction/batch_distinction.h"
#include "engine/distinction/likelihood.h"
#include "engine/distinction/metrics.h"
#include "engine/distinction/rtd.h"
#include "engine/distinction/selection.h"
#include "engine/distinction/vertex_distinction.h"
#include "engine/eval/benchmark.h"
#include "tests/test_util.h"

namespace shapedb::engine {
namespace {

std::vector<char> RelevantFlags(const std::vector<int>& ranks, int n) {
  std::vector<char> f(static_cast<std::size_t>(n), 0);
  for (int r : ranks) f[static_cast<std::size_t>(r - 1)] = 1;
  return f;
}

TEST(MetricsTest, HandComputedValues) {
  // Class of 4 (3 relevant) found at ranks 1, 3 and 6 of 10.
  const std::vector<int> ranks = {1, 3, 6};
  EXPECT_DOUBLE_EQ(ScoreRanks(DistinctionMetric::kNn, ranks, 4), 1.0);
  EXPECT_DOUBLE_EQ(ScoreRanks(DistinctionMetric::kNn3, ranks, 4), (1.0 + 1.0 / 3) / (1.0 + 0.5 + 1.0 / 3));
  EXPECT_DOUBLE_EQ(ScoreRanks(DistinctionMetric::kTopTen, ranks, 4), 1.0);
  EXPECT_DOUBLE_EQ(ScoreRanks(DistinctionMetric::kFirstTier, ranks, 4), 2.0 / 3);
  EXPECT_DOUBLE_EQ(ScoreRanks(DistinctionMetric::kSecondTier, ranks, 4), 1.0);
  EXPECT_DOUBLE_EQ(ScoreRanks(DistinctionMetric::kDcgX1, ranks, 4), (1 + 1.0 / 3 + 1.0 / 6) / (1 + 0.5 + 1.0 / 3));
  EXPECT_DOUBLE_EQ(ScoreRanks(DistinctionMetric::kDcgX2, ranks, 4), (1 + 1.0 / 9 + 1.0 / 36) / (1 + 0.25 + 1.0 / 9));
  EXPECT_DOUBLE_EQ(ScoreRanks(DistinctionMetric::kNn, {2, 3}, 3), 0.0);
  EXPECT_EQ(ScoreRanks(DistinctionMetric::kDcg, {}, 1), 0.0);  // a class of one has nothing relevant
}

// DCG scores come from a table of weights and ideal sums (maintained inserts rescore tens of
// thousands of lists); they equal the sums written out, bit for bit, on both sides of the
// table's end.
TEST(MetricsTest, TabulatedDcgEqualsTheSumsWrittenOut) {
  for (int c : {2, 3, 17, 128, 4096, 4097, 4098, 5000}) {
    std::vector<int> ranks;
    for (int rank = 1; rank <= 2 * c + 3; rank += 1 + rank % 5) ranks.push_back(rank);
    double got = 0, ideal = 0;
    for (int rank : ranks) got += rank <= 1 ? 1.0 : 1.0 / std::log2(static_cast<double>(rank));
    for (int j = 1; j <= c - 1; ++j) ideal += j <= 1 ? 1.0 : 1.0 / std::log2(static_cast<double>(j));
    EXPECT_EQ(ScoreRanks(DistinctionMetric::kDcg, ranks, c), got / ideal) << "class size " << c;
  }
}

TEST(MetricsTest, AgreeWithTheBenchmarkScorer) {
  Rng rng(5);
  for (int trial = 0; trial < 200; ++trial) {
    const int n = static_cast<int>(rng.UniformInt(5, 120));
    const int c = static_cast<int>(rng.UniformInt(2, n));
    std::vector<int> ranks;
    for (int r = 1; r <= n && static_cast<int>(ranks.size()) < c - 1; ++r) {
      if (rng.Uniform() < 0.3) ranks.push_back(r);
    }
    const RetrievalScores b = ScoreRankedList(RelevantFlags(ranks, n), c);
    EXPECT_NEAR(ScoreRanks(DistinctionMetric::kDcg, ranks, c), b.dcg, 1e-12);
    EXPECT_NEAR(ScoreRanks(DistinctionMetric::kNn, ranks, c), b.nearest_neighbor, 1e-12);
    EXPECT_NEAR(ScoreRanks(DistinctionMetric::kFirstTier, ranks, c), b.first_tier, 1e-12);
    EXPECT_NEAR(ScoreRanks(DistinctionMetric::kSecondTier, ranks, c), b.second_tier, 1e-12);
    EXPECT_NEAR(ScoreRanks(DistinctionMetric::kEMeasure, ranks, c), b.e_measure, 1e-12);
  }
}

TEST(MetricsTest, TruncatedDcgApproachesTheFullValueFromBelow) {
  const std::vector<int> ranks = {2, 5, 9, 17, 40, 80, 150};
  for (DistinctionMetric m : {DistinctionMetric::kDcg, DistinctionMetric::kDcgX1, DistinctionMetric::kDcgX2}) {
    const double full = ScoreRanks(m, ranks, 8);
    double last = 0;
    for (int r : {1, 2, 4, 8, 16, 32, 64, 128, 256}) {
      const double t = ScoreRanks(m, ranks, 8, r);
      EXPECT_LE(t, full + 1e-15);
      EXPECT_GE(t, last - 1e-15);
      last = t;
    }
    EXPECT_DOUBLE_EQ(last, full);
  }
  // The faster a weight decays, the closer a short list gets.
  EXPECT_GT(ScoreRanks(DistinctionMetric::kDcgX2, ranks, 8, 16) / ScoreRanks(DistinctionMetric::kDcgX2, ranks, 8),
            ScoreRanks(DistinctionMetric::kDcg, ranks, 8, 16) / ScoreRanks(DistinctionMetric::kDcg, ranks, 8));
}

// A score kept as its gain (a maintained state's, issue 37) reads back as the score: for every
// metric that is a gain over the class's ideal, ScoreRanks is exactly the gain over the ideal,
// the ideal is the gain of the ideal list, and the gain does not move with the class's size.
TEST(MetricsTest, GainMetricsAreTheirGainOverTheClassIdeal) {
  Rng rng(37);
  int gain_metrics = 0;
  for (int mi = 0; mi < kDistinctionMetricCount; ++mi) {
    const auto m = static_cast<DistinctionMetric>(mi);
    const bool gain = ScoreIsGainOverIdeal(m);
    gain_metrics += gain ? 1 : 0;
    if (!gain) {
      // Their cutoff or recall is over the class's size: no gain to keep.
      EXPECT_TRUE(std::isnan(RankGain(m, {1, 2}))) << MetricName(m);
      continue;
    }
    for (int trial = 0; trial < 300; ++trial) {
      const int n = static_cast<int>(rng.UniformInt(1, 300));
      const int c = static_cast<int>(rng.UniformInt(1, 5000));
      const int truncation = trial % 3 == 0 ? 0 : static_cast<int>(rng.UniformInt(1, 200));
      std::vector<int> ranks;
      for (int r = 1; r <= n; ++r) {
        if (rng.Uniform() < 0.3) ranks.push_back(r);
      }
      const double g = RankGain(m, ranks, truncation);
      EXPECT_EQ(ScoreRanks(m, ranks, c, truncation), NormalizeGain(m, g, c)) << MetricName(m) << " class " << c;
      EXPECT_GE(g, 0.0);
    }
    for (int c : {1, 2, 3, 4, 11, 12, 100, 4097, 4200}) {
      std::vector<int> ideal;
      for (int r = 1; r < c; ++r) ideal.push_back(r);
      EXPECT_DOUBLE_EQ(RankGain(m, ideal), IdealGain(m, c)) << MetricName(m) << " class " << c;
      if (c > 1) EXPECT_DOUBLE_EQ(ScoreRanks(m, ideal, c), 1.0) << MetricName(m);
    }
    EXPECT_EQ(IdealGain(m, 1), 0.0);
    EXPECT_EQ(NormalizeGain(m, 0.0, 1), 0.0);  // a class of one scores 0, as ScoreRanks says
  }
  EXPECT_EQ(gain_metrics, kDistinctionMetricCount - 3);  // all but the two tiers and E
  EXPECT_TRUE(ScoreIsGainOverIdeal(DistinctionMetric::kDcg));  // the default
}

TEST(RtdTest, RanksAndMonotoneInterpolation) {
  EXPECT_EQ(RtdRanks(1), std::vector<int>{1});
  EXPECT_EQ(RtdRanks(8), (std::vector<int>{1, 2, 4, 8}));
  EXPECT_EQ(RtdRanks(903), (std::vector<int>{1, 2, 4, 8, 16, 32, 64, 128, 256, 512, 903}));
  std::vector<float> sorted(20);
  for (int i = 0; i < 20; ++i) sorted[static_cast<std::size_t>(i)] = 0.1f * static_cast<float>(i + 1);
  const RankToDifference rtd = RankToDifference::FromSorted(sorted.data(), 20);
  EXPECT_EQ(rtd.distances().size(), rtd.ranks().size());
  EXPECT_DOUBLE_EQ(rtd.Rank(0.0), 0.0);
  EXPECT_NEAR(rtd.Rank(0.1), 1.0, 1e-6);  // the best match's distance is rank 1
  EXPECT_NEAR(rtd.Rank(0.05), 0.5, 1e-6);
  EXPECT_NEAR(rtd.Rank(0.4), 4.0, 1e-5);
  EXPECT_NEAR(rtd.Rank(0.6), 6.0, 1e-5);   // linear between ranks 4 and 8
  EXPECT_DOUBLE_EQ(rtd.Rank(99.0), 20.0);  // beyond the worst match: the number of meshes
  double last = -1;
  for (double d = 0; d < 2.5; d += 0.01) {
    const double r = rtd.Rank(d);
    EXPECT_GE(r, last);
    last = r;
  }
}

// A maintained prefix (ranks up to L of a longer list) extrapolates beyond the L-th distance:
// exactly, when the list follows a power law; continuously and monotonically; capped at the
// length of the whole list. A whole list keeps its step to n.
TEST(RtdTest, UnitWeightsGiveExactlyTheSortedList) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> u(0.f, 3.f);
  for (int n : {1, 2, 3, 7, 64, 100, 1000}) {
    std::vector<float> sorted(static_cast<std::size_t>(n)), ones(static_cast<std::size_t>(n), 1.f);
    for (float& d : sorted) d = u(rng);
    std::sort(sorted.begin(), sorted.end());
    const RankToDifference exact = RankToDifference::FromSorted(sorted.data(), n);
    const RankToDifference weighted = RankToDifference::FromWeighted(sorted.data(), ones.data(), n, n);
    EXPECT_EQ(weighted.ranks(), exact.ranks()) << n;
    EXPECT_EQ(weighted.distances(), exact.distances()) << n;
  }
}

// A stratified sample of a list (its first 32 distances exactly, every 10th of the rest
// standing for 10) maps distances to ranks close to the whole list's, and stays monotone.
TEST(RtdTest, AStratifiedSampleApproximatesTheWholeList) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> u(0.f, 1.f);
  constexpr int kN = 3232;
  std::vector<float> sorted(kN);
  for (float& d : sorted) d = 2.f * std::sqrt(u(rng));  // denser far away, as lists are
  std::sort(sorted.begin(), sorted.end());
  std::vector<float> sample, weight;
  for (int i = 0; i < 32; ++i) sample.push_back(sorted[i]), weight.push_back(1.f);
  for (int i = 32 + 5; i < kN; i += 10) sample.push_back(sorted[i]), weight.push_back(10.f);
  const RankToDifference exact = RankToDifference::FromSorted(sorted.data(), kN);
  const RankToDifference sampled =
      RankToDifference::FromWeighted(sample.data(), weight.data(), static_cast<int>(sample.size()), kN);
  ASSERT_EQ(sampled.ranks(), exact.ranks());
  for (std::size_t j = 0; j < exact.ranks().size(); ++j) {
    if (exact.ranks()[j] <= 32) {
      EXPECT_EQ(sampled.distances()[j], exact.distances()[j]) << "rank " << exact.ranks()[j];  // measured exactly
    }
    if (j > 0) EXPECT_GE(sampled.distances()[j], sampled.distances()[j - 1]);
  }
  for (int r : {40, 100, 300, 1000, 3000}) {
    const double d = sorted[static_cast<std::size_t>(r - 1)];
    EXPECT_NEAR(sampled.Rank(d), exact.Rank(d), 0.05 * r + 10) << "rank " << r;
  }
}

TEST(RtdTest, PrefixOfALongerListExtrapolatesAPowerLawTail) {
  constexpr int n = 900, m = 12;  // rank i at distance i^(1/m): the tail exponent is m
  std::vector<float> sorted(n);
  for (int i = 0; i < n; ++i) sorted[static_cast<std::size_t>(i)] = static_cast<float>(std::pow(i + 1.0, 1.0 / m));
  for (int L : {16, 32, 128}) {
    const std::vector<int> ranks = RtdRanks(L);
    std::vector<float> prefix;
    for (int r : ranks) prefix.push_back(sorted[static_cast<std::size_t>(r - 1)]);
    const RankToDifference closed(ranks, prefix);
    const RankToDifference open(ranks, prefix, n);
    EXPECT_EQ(closed.tail_exponent(), 0.0);
    EXPECT_NEAR(open.tail_exponent(), m, 1e-3 * m);
    EXPECT_DOUBLE_EQ(closed.Rank(sorted[n - 1]), L);  // no tail: saturates at L
    for (int t : {2 * L, 4 * L, 600})
      EXPECT_NEAR(open.Rank(sorted[static_cast<std::size_t>(t - 1)]), t, 1e-2 * t) << L << " " << t;
    EXPECT_DOUBLE_EQ(open.Rank(100.0), n);           // capped at the whole list's length
    EXPECT_NEAR(open.Rank(prefix.back()), L, 1e-9);  // continuous at the last stored rank
    double last = -1;
    for (double d = 0; d < 2.0; d += 0.001) {
      const double r = open.Rank(d);
      EXPECT_GE(r, last);
      EXPECT_EQ(r, closed.Rank(d) > L - 1e-9 ? r : closed.Rank(d));  // identical within the prefix
      last = r;
    }
  }
  // A list as long as it ranks is whole: no tail. Equal distances give no fit: a step to n.
  const std::vector<int> r8 = RtdRanks(8);
  EXPECT_EQ(RankToDifference(r8, {1, 2, 3, 4}, 8).tail_exponent(), 0.0);
  const RankToDifference flat(r8, {1, 1, 1, 1}, 50);
  EXPECT_EQ(flat.tail_exponent(), RankToDifference::kMaxTailExponent);
  EXPECT_DOUBLE_EQ(flat.Rank(1.5), 50.0);
  const RankToDifference zero(r8, {0, 0, 0, 0}, 50);
  EXPECT_DOUBLE_EQ(zero.Rank(0.5), 50.0);
}

DescriptorSet RandomSet(int meshes, int rows_per_mesh, int dim, int classes, std::uint64_t seed) {
  Rng rng(seed);
  DescriptorSet s;
  s.features.resize(meshes * rows_per_mesh, dim);
  for (Eigen::Index i = 0; i < s.features.size(); ++i) s.features.data()[i] = static_cast<float>(rng.Normal());
  for (int m = 0; m <= meshes; ++m) s.first_row.push_back(m * rows_per_mesh);
  for (int m = 0; m < meshes; ++m) s.class_of_mesh.push_back(m % classes);
  return s;
}

TEST(BatchDistinctionTest, MatrixProductDistancesEqualANaiveLoop) {
  DescriptorSet s = RandomSet(9, 5, 7, 3, 1);
  s.class_of_mesh[4] = -1;
  const RowMatrixXf d = MinDistanceToMeshes(s, s.features, true, 12);
  for (Eigen::Index q = 0; q < s.features.rows(); ++q) {
    for (int m = 0; m < 9; ++m) {
      if (m == 4) {
        EXPECT_TRUE(std::isinf(d(q, m)));
        continue;
      }
      float best = INFINITY;
      for (int r = s.first_row[m]; r < s.first_row[m + 1]; ++r)
        best = std::min(best, (s.features.row(q) - s.features.row(r)).norm());
      EXPECT_NEAR(d(q, m), best, 1e-5f * (1 + best));  // exact even for a descriptor's own mesh (0)
    }
  }
}

// Row r's retrieval list by brute force: (distance to each mesh's nearest row, mesh) of every
// mesh but `own` and `skip`, ascending.
std::vector<std::pair<float, int>> BruteForceList(const DescriptorSet& s, Eigen::Index r, int own, int skip = -1) {
  std::vector<std::pair<float, int>> list;
  for (int m = 0; m < s.mesh_count(); ++m) {
    if (m == own || m == skip) continue;
    float best = INFINITY;
    for (int k = s.first_row[m]; k < s.first_row[m + 1]; ++k)
      best = std::min(best, (s.features.row(r) - s.features.row(k)).norm());
    list.emplace_back(best, m);
  }
  std::sort(list.begin(), list.end());
  return list;
}

TEST(BatchDistinctionTest, ScoresMatchABruteForceRetrievalList) {
  DescriptorSet s = RandomSet(14, 4, 6, 4, 2);
  s.class_of_mesh[3] = -1;  // unclassified: no score, not in anyone's list
  const BatchDistinction b = ComputeBatchDistinction(s, {.query_block = 5, .target_block = 9}).value();
  EXPECT_EQ(b.other_meshes, 12);
  std::vector<int> class_size(4, 0);
  for (int c : s.class_of_mesh)
    if (c >= 0) ++class_size[static_cast<std::size_t>(c)];
  for (Eigen::Index r = 0; r < s.features.rows(); ++r) {
    const int own = static_cast<int>(r / 4);
    if (own == 3) {
      EXPECT_TRUE(std::isnan(b.score[static_cast<std::size_t>(r)]));
      continue;
    }
    const std::vector<std::pair<float, int>> list = BruteForceList(s, r, own, 3);
    std::vector<int> ranks;
    for (std::size_t i = 0; i < list.size(); ++i) {
      if (s.class_of_mesh[static_cast<std::size_t>(list[i].second)] == s.class_of_mesh[static_cast<std::size_t>(own)])
        ranks.push_back(static_cast<int>(i) + 1);
    }
    EXPECT_NEAR(b.score[static_cast<std::size_t>(r)],
                ScoreRanks(DistinctionMetric::kDcg, ranks,
                           class_size[static_cast<std::size_t>(s.class_of_mesh[static_cast<std::size_t>(own)])]),
                1e-5);
    const std::vector<float>& rtd = b.rtd[static_cast<std::size_t>(r)];
    ASSERT_EQ(rtd.size(), b.rtd_ranks.size());
    for (std::size_t k = 0; k < rtd.size(); ++k) {
      EXPECT_NEAR(rtd[k], list[static_cast<std::size_t>(b.rtd_ranks[k] - 1)].first, 1e-4);
      if (k) {
        EXPECT_GE(rtd[k], rtd[k - 1]);
      }
    }
  }
}

TEST(MetricsTest, UnclassifiedEntriesAreNeitherHitsNorMisses) {
  // Classes of a list's entries, -1 unclassified: the ranks are those of the same list with the
  // unclassified entries taken out.
  const std::vector<int> classes = {-1, 2, -1, -1, 1, 2, -1, 2};
  std::vector<int> ranks;
  RelevantRanks(classes.size(), 2, [&](std::size_t i) { return classes[i]; }, &ranks);
  EXPECT_EQ(ranks, (std::vector<int>{1, 3, 4}));
  RelevantRanks(5, 2, [&](std::size_t i) { return classes[i]; }, &ranks);  // the first five entries
  EXPECT_EQ(ranks, (std::vector<int>{1}));
  RelevantRanks(classes.size(), 1, [&](std::size_t i) { return classes[i]; }, &ranks);
  EXPECT_EQ(ranks, (std::vector<int>{2}));
}

TEST(BatchDistinctionTest, ListedUnclassifiedMeshesHaveListsAndLeaveScoresAsTheyWere) {
  DescriptorSet s = RandomSet(16, 4, 6, 3, 5);
  for (int m : {1, 6, 7, 12}) s.class_of_mesh[static_cast<std::size_t>(m)] = -1;
  const BatchDistinction apart = ComputeBatchDistinction(s, {.query_block = 7}).value();
  s.unclassified_listed = true;
  const BatchDistinction listed = ComputeBatchDistinction(s, {.query_block = 7}).value();
  EXPECT_EQ(apart.other_meshes, 11);
  EXPECT_EQ(listed.other_meshes, 15);  // every mesh but the descriptor's own
  for (Eigen::Index r = 0; r < s.features.rows(); ++r) {
    const int own = static_cast<int>(r / 4);
    const auto row = static_cast<std::size_t>(r);
    // Every row has an RTD over all the other meshes: its list's distances at the ranks.
    const std::vector<std::pair<float, int>> all = BruteForceList(s, r, own);
    ASSERT_EQ(listed.rtd[row].size(), listed.rtd_ranks.size());
    for (std::size_t k = 0; k < listed.rtd_ranks.size(); ++k) {
      EXPECT_NEAR(listed.rtd[row][k], all[static_cast<std::size_t>(listed.rtd_ranks[k] - 1)].first, 1e-4);
    }
    if (s.class_of_mesh[static_cast<std::size_t>(own)] < 0) {
      EXPECT_TRUE(std::isnan(listed.score[row]));
      EXPECT_TRUE(apart.rtd[row].empty());
      continue;
    }
    // Unclassified meshes in the full lists change no classified descriptor's score.
    EXPECT_EQ(listed.score[row], apart.score[row]) << "row " << r;
  }
  // With a truncation, a score reads the first R entries of the whole list.
  const BatchDistinction truncated = ComputeBatchDistinction(s, {.truncation = 3}).value();
  for (Eigen::Index r = 0; r < s.features.rows(); ++r) {
    const int own = static_cast<int>(r / 4);
    const int cls = s.class_of_mesh[static_cast<std::size_t>(own)];
    if (cls < 0) continue;
    const std::vector<std::pair<float, int>> list = BruteForceList(s, r, own);
    std::vector<int> ranks;
    int rank = 0;
    for (std::size_t i = 0; i < 3; ++i) {
      const int c = s.class_of_mesh[static_cast<std::size_t>(list[i].second)];
      if (c < 0) continue;
      ++rank;
      if (c == cls) ranks.push_back(rank);
    }
    int size = 0;
    for (int c : s.class_of_mesh) size += c == cls ? 1 : 0;
    EXPECT_NEAR(truncated.score[static_cast<std::size_t>(r)], ScoreRanks(DistinctionMetric::kDcg, ranks, size, 3),
                1e-6);
  }
}

TEST(BatchDistinctionTest, SeparatedClassesAreFullyDistinctive) {
  // Two tight clusters far apart: every descriptor's list holds its own class first.
  DescriptorSet s = RandomSet(10, 3, 4, 2, 3);
  for (int m = 0; m < 10; ++m) {
    for (int r = s.first_row[m]; r < s.first_row[m + 1]; ++r) {
      s.features.row(r) *= 0.01f;
      s.features(r, 0) += static_cast<float>(m % 2) * 10.0f;
    }
  }
  const BatchDistinction b = ComputeBatchDistinction(s, {}).value();
  for (float v : b.score) EXPECT_NEAR(v, 1.0f, 1e-6);
  EXPECT_TRUE(ComputeBatchDistinction(RandomSet(1, 3, 2, 1, 1), {}).status().code() ==
              Status::Code::kFailedPrecondition);
}

TEST(SelectionTest, RespectsMinlengthAndPriority) {
  Rng rng(4);
  PointMatrix p(200, 3);
  for (Eigen::Index i = 0; i < p.size(); ++i) p.data()[i] = rng.Uniform();
  const std::vector<double> prio = RandomPriorities(200, 9);
  const std::vector<int> kept = SelectSpread(p, prio, 0.3);
  ASSERT_FALSE(kept.empty());
  EXPECT_EQ(kept.front(), static_cast<int>(std::max_element(prio.begin(), prio.end()) - prio.begin()));
  for (std::size_t i = 0; i < kept.size(); ++i) {
    for (std::size_t j = i + 1; j < kept.size(); ++j) EXPECT_GE((p.row(kept[i]) - p.row(kept[j])).norm(), 0.3);
    if (i) {
      EXPECT_GE(prio[static_cast<std::size_t>(kept[i - 1])], prio[static_cast<std::size_t>(kept[i])]);
    }
  }
  // Every point left out is within minlength of a kept point of higher priority.
  for (int i = 0; i < 200; ++i) {
    if (std::find(kept.begin(), kept.end(), i) != kept.end()) continue;
    bool covered = false;
    for (int k : kept)
      covered |=
          (p.row(i) - p.row(k)).norm() < 0.3 && prio[static_cast<std::size_t>(k)] >= prio[static_cast<std::size_t>(i)];
    EXPECT_TRUE(covered) << i;
  }
  EXPECT_EQ(SelectSpread(p, prio, 0.3, 2).size(), 2u);
}

TEST(LikelihoodTest, GaussianLikelihoodOrdersOutliersLast) {
  Rng rng(6);
  RowMatrixXf x(500, 5);
  for (Eigen::Index i = 0; i < x.size(); ++i) x.data()[i] = static_cast<float>(rng.Normal());
  const GaussianModel g = FitGaussian(x).value();
  EXPECT_LT(g.mean.norm(), 0.3);
  RowMatrixXf probe(2, 5);
  probe << 0, 0, 0, 0, 0, 4, 4, 4, 4, 4;
  const Eigen::VectorXd p = g.LogLikelihood(probe);
  EXPECT_GT(p[0], p[1]);
  EXPECT_NEAR(p[0], 0.0, 0.1);
  EXPECT_NEAR(p[1], -0.5 * 80, 15);
  // Degenerate data (a constant column) stays invertible through regularization.
  x.col(2).setConstant(1.0f);
  EXPECT_TRUE(FitGaussian(x).ok());
}

TEST(VertexDistinctionTest, GaussianWeightedMeanAndHeatColours) {
  Mesh m = testing::UnitCube();
  PointMatrix pts(2, 3);
  pts << -0.5, -0.5, -0.5, 0.5, 0.5, 0.5;
  const std::vector<double> v = VertexDistinction(m, pts, {0.0f, 1.0f}, 0.1);
  EXPECT_NEAR(v[0], 0.0, 1e-12);
  EXPECT_NEAR(v[7], 1.0, 1e-12);
  const std::vector<double> wide = VertexDistinction(m, pts, {0.0f, 1.0f}, 100.0);
  EXPECT_NEAR(wide[1], 0.5, 1e-4);  // equidistant: the mean
  EXPECT_EQ(HeatColor(0.0), (std::array<std::uint8_t, 3>{0, 0, 255}));
  EXPECT_EQ(HeatColor(1.0), (std::array<std::uint8_t, 3>{255, 0, 0}));
  EXPECT_EQ(HeatColor(0.5), (std::array<std::uint8_t, 3>{0, 255, 0}));
  const auto colors = HeatColors(v);
  EXPECT_EQ(colors[0], HeatColor(0.0));
  EXPECT_EQ(colors[7], HeatColor(1.0));
}

}  // namespace
}  // namespace shapedb::engine
