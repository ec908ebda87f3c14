// The candidate index against brute force: probing every group it finds each query's nearest
// targets (within float rounding), honours the allowed targets and the geometric tests;
// probing few it returns distinct eligible targets, the same every time; and the votes pick
// candidates as documented.
#include "index/candidate_index.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <set>

#include <gtest/gtest.h>

#include "engine/common/random.h"

namespace shapedb::index {
namespace {

using RowMatrix = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

struct Instance {
  CandidateRows rows;
  std::size_t targets = 0;
  RowMatrix queries;
  std::vector<double> query_radius, query_normal;
};

// Targets with a few rows each, in clusters so that groups are uneven.
Instance Make(std::uint64_t seed, std::size_t targets, int rows_per_target, int d, int queries) {
  engine::Rng rng(seed);
  Instance x;
  x.targets = targets;
  x.rows.rows.resize(static_cast<Eigen::Index>(targets) * rows_per_target, d);
  for (std::size_t t = 0; t < targets; ++t) {
    const double centre = rng.Normal() * 2;
    for (int r = 0; r < rows_per_target; ++r) {
      const auto row = static_cast<Eigen::Index>(t) * rows_per_target + r;
      for (int i = 0; i < d; ++i) x.rows.rows(row, i) = static_cast<float>(centre + rng.Normal());
      x.rows.owner.push_back(static_cast<std::uint32_t>(t));
      x.rows.radius_ratio.push_back(static_cast<float>(rng.Uniform(0.5, 1.5)));
      x.rows.radial_normal.push_back(static_cast<float>(rng.Uniform(0, 1)));
    }
  }
  x.queries.resize(queries, d);
  for (int q = 0; q < queries; ++q) {
    const double centre = rng.Normal() * 2;
    for (int i = 0; i < d; ++i) x.queries(q, i) = static_cast<float>(centre + rng.Normal());
    x.query_radius.push_back(rng.Uniform(0.5, 1.5));
    x.query_normal.push_back(rng.Uniform(0, 1));
  }
  return x;
}

// Per query, every allowed target that has a row passing the tests, by its exact distance.
std::vector<std::vector<std::pair<double, std::uint32_t>>> BruteForce(const Instance& x, const CandidateQuery& q,
                                                                      const std::vector<char>* allowed) {
  std::vector<std::vector<std::pair<double, std::uint32_t>>> out(static_cast<std::size_t>(x.queries.rows()));
  for (Eigen::Index i = 0; i < x.queries.rows(); ++i) {
    std::vector<double> best(x.targets, std::numeric_limits<double>::infinity());
    for (Eigen::Index r = 0; r < x.rows.rows.rows(); ++r) {
      const std::uint32_t t = x.rows.owner[static_cast<std::size_t>(r)];
      if (allowed && !(*allowed)[t]) continue;
      if (q.radius_ratio && (std::abs((*q.radius_ratio)[i] - x.rows.radius_ratio[r]) > q.max_radius ||
                             std::abs((*q.radial_normal)[i] - x.rows.radial_normal[r]) > q.max_normal)) {
        continue;
      }
      best[t] = std::min(best[t], static_cast<double>((x.rows.rows.row(r) - x.queries.row(i)).squaredNorm()));
    }
    for (std::uint32_t t = 0; t < x.targets; ++t) {
      if (std::isfinite(best[t])) out[static_cast<std::size_t>(i)].emplace_back(best[t], t);
    }
    std::sort(out[static_cast<std::size_t>(i)].begin(), out[static_cast<std::size_t>(i)].end());
  }
  return out;
}

void ExpectNearest(const std::vector<std::vector<std::uint32_t>>& got,
                   const std::vector<std::vector<std::pair<double, std::uint32_t>>>& want, std::size_t k) {
  ASSERT_EQ(got.size(), want.size());
  for (std::size_t q = 0; q < got.size(); ++q) {
    ASSERT_EQ(got[q].size(), std::min(k, want[q].size())) << "query " << q;
    std::vector<double> exact(got[q].size());
    for (std::size_t i = 0; i < got[q].size(); ++i) {
      const auto it =
          std::find_if(want[q].begin(), want[q].end(), [&](const auto& w) { return w.second == got[q][i]; });
      ASSERT_NE(it, want[q].end()) << "query " << q << ": target " << got[q][i] << " is not eligible";
      // The i-th target found is as near as the i-th nearest, up to float rounding.
      EXPECT_NEAR(it->first, want[q][i].first, 1e-4 * (1 + want[q][i].first)) << "query " << q << " rank " << i;
    }
  }
}

TEST(CandidateIndexTest, ProbingEveryGroupFindsTheNearestTargets) {
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    const Instance x = Make(seed, 60, 5, 7, 20);
    const CandidateIndex index(x.rows, x.targets);
    EXPECT_GT(index.groups(), 10u);
    CandidateQuery q;
    q.rows = &x.queries;
    ExpectNearest(index.NearestTargets(q, 8, 0, nullptr), BruteForce(x, q, nullptr), 8);
    ExpectNearest(index.NearestTargets(q, 8, static_cast<int>(index.groups()) + 5, nullptr), BruteForce(x, q, nullptr),
                  8);
    // The allowed targets and the geometric tests.
    std::vector<char> allowed(x.targets, 1);
    for (std::size_t t = 0; t < x.targets; t += 3) allowed[t] = 0;
    q.radius_ratio = &x.query_radius;
    q.radial_normal = &x.query_normal;
    q.max_radius = 0.25;
    q.max_normal = 0.3;
    ExpectNearest(index.NearestTargets(q, 6, 0, &allowed), BruteForce(x, q, &allowed), 6);
  }
}

TEST(CandidateIndexTest, ProbingFewGroupsReturnsDistinctEligibleTargetsDeterministically) {
  const Instance x = Make(7, 80, 4, 6, 15);
  const CandidateIndex index(x.rows, x.targets), again(x.rows, x.targets);
  CandidateQuery q;
  q.rows = &x.queries;
  std::vector<char> allowed(x.targets, 1);
  allowed[5] = allowed[17] = 0;
  const auto got = index.NearestTargets(q, 10, 2, &allowed);
  EXPECT_EQ(got, again.NearestTargets(q, 10, 2, &allowed));
  const auto exact = BruteForce(x, q, &allowed);
  for (std::size_t i = 0; i < got.size(); ++i) {
    ASSERT_LE(got[i].size(), 10u);
    EXPECT_EQ(std::set<std::uint32_t>(got[i].begin(), got[i].end()).size(), got[i].size()) << "distinct targets";
    for (std::uint32_t t : got[i]) {
      EXPECT_TRUE(allowed[t]);
      EXPECT_TRUE(std::any_of(exact[i].begin(), exact[i].end(), [&](const auto& w) { return w.second == t; }));
    }
  }
}

TEST(CandidateIndexTest, VotesPickTheMostWeightedTargetsInTargetOrder) {
  const Instance x = Make(11, 40, 3, 5, 12);
  const CandidateIndex a(x.rows, x.targets), b(x.rows, x.targets);
  CandidateQuery q;
  q.rows = &x.queries;
  std::vector<double> votes;
  const std::vector<std::uint32_t> chosen = ProposeCandidates({&a, &b}, {q, q}, x.targets, 4, 0, 7, nullptr, &votes);
  ASSERT_EQ(chosen.size(), 7u);
  EXPECT_TRUE(std::is_sorted(chosen.begin(), chosen.end()));
  // Every query row gave 1 + 1/2 + 1/3 + 1/4 at each of the two scales.
  double total = 0;
  for (double v : votes) total += v;
  EXPECT_NEAR(total, 2 * 12 * (1 + 0.5 + 1.0 / 3 + 0.25), 1e-9);
  // No target outside the choice has more weight than one inside it.
  double least_chosen = std::numeric_limits<double>::infinity();
  for (std::uint32_t t : chosen) least_chosen = std::min(least_chosen, votes[t]);
  for (std::uint32_t t = 0; t < x.targets; ++t) {
    if (!std::binary_search(chosen.begin(), chosen.end(), t)) {
      EXPECT_LE(votes[t], least_chosen);
    }
  }
  // A limit above the voted targets returns exactly those with a vote.
  const std::vector<std::uint32_t> all = ProposeCandidates({&a}, {q}, x.targets, 4, 0, 1000, nullptr, &votes);
  for (std::uint32_t t = 0; t < x.targets; ++t) {
    EXPECT_EQ(std::binary_search(all.begin(), all.end(), t), votes[t] > 0) << "target " << t;
  }
}

// Indexes over parts of the rows with the centroids of the whole (what the shards of a sharded
// database hold) give, merged, exactly the whole index's scored lists: the same targets and
// the same float distances, whatever rows each part holds.
TEST(CandidateIndexTest, PartsWithTheWholeIndexsCentroidsMergeIntoTheWholeIndexsLists) {
  for (std::uint64_t seed : {4u, 5u}) {
    const Instance x = Make(seed, 70, 6, 9, 25);
    const CandidateIndex whole(x.rows, x.targets);
    ASSERT_GT(whole.groups(), 10u);
    // Three parts, by owner modulo 3 (a part's owners keep the whole's positions).
    std::vector<CandidateIndex> parts;
    for (std::uint32_t part = 0; part < 3; ++part) {
      CandidateRows rows;
      std::vector<Eigen::Index> mine;
      for (Eigen::Index r = 0; r < x.rows.rows.rows(); ++r) {
        if (x.rows.owner[static_cast<std::size_t>(r)] % 3 == part) mine.push_back(r);
      }
      rows.rows.resize(static_cast<Eigen::Index>(mine.size()), x.rows.rows.cols());
      for (std::size_t i = 0; i < mine.size(); ++i) {
        rows.rows.row(static_cast<Eigen::Index>(i)) = x.rows.rows.row(mine[i]);
        rows.owner.push_back(x.rows.owner[static_cast<std::size_t>(mine[i])]);
        rows.radius_ratio.push_back(x.rows.radius_ratio[static_cast<std::size_t>(mine[i])]);
        rows.radial_normal.push_back(x.rows.radial_normal[static_cast<std::size_t>(mine[i])]);
      }
      parts.emplace_back(std::move(rows), x.targets, whole.centroids());
      EXPECT_EQ(parts.back().groups(), whole.groups());
    }
    CandidateQuery q;
    q.rows = &x.queries;
    q.radius_ratio = &x.query_radius;
    q.radial_normal = &x.query_normal;
    q.max_radius = 0.4;
    q.max_normal = 0.5;
    std::vector<char> allowed(x.targets, 1);
    allowed[3] = allowed[40] = 0;
    for (int probes : {1, 3, 0}) {
      const int k = 7;
      const auto want = whole.NearestScoredTargets(q, k, probes, &allowed);
      std::vector<std::vector<std::vector<ScoredTarget>>> got;
      for (const CandidateIndex& part : parts) got.push_back(part.NearestScoredTargets(q, k, probes, &allowed));
      std::size_t nonempty = 0;
      for (std::size_t i = 0; i < want.size(); ++i) {
        std::vector<ScoredTarget> merged;
        for (const auto& g : got) merged.insert(merged.end(), g[i].begin(), g[i].end());
        std::sort(merged.begin(), merged.end());
        merged.resize(std::min<std::size_t>(merged.size(), k));
        EXPECT_EQ(merged, want[i]) << "probes " << probes << " query " << i;
        nonempty += !want[i].empty();
      }
      EXPECT_GT(nonempty, want.size() / 2) << "not vacuous";
    }
  }
}

TEST(CandidateIndexTest, TheCentroidSampleIsEveryRowUpToItsCapThenEvenlySpaced) {
  EXPECT_TRUE(CentroidSample(0).empty());
  EXPECT_EQ(CandidateGroups(0), 0u);
  EXPECT_EQ(CandidateGroups(1), 1u);
  EXPECT_EQ(CandidateGroups(10000), 100u);
  const std::vector<std::size_t> small = CentroidSample(5000);
  ASSERT_EQ(small.size(), 5000u);
  for (std::size_t i = 0; i < small.size(); ++i) ASSERT_EQ(small[i], i);
  const std::size_t n = 4'000'000;  // 2,000 groups: a sample of 512,000 rows
  const std::vector<std::size_t> big = CentroidSample(n);
  ASSERT_EQ(big.size(), kCentroidSamplePerGroup * CandidateGroups(n));
  EXPECT_EQ(big.front(), 0u);
  EXPECT_LT(big.back(), n);
  EXPECT_GE(big.back(), n - n / big.size() - 1);
  EXPECT_TRUE(std::adjacent_find(big.begin(), big.end(), std::greater_equal<>()) == big.end()) << "increasing";
}

TEST(CandidateIndexTest, VotingOnFoundListsIsProposing) {
  const Instance x = Make(12, 50, 3, 6, 10);
  const CandidateIndex a(x.rows, x.targets);
  CandidateQuery q;
  q.rows = &x.queries;
  std::vector<double> proposed_votes, voted_votes;
  const auto proposed = ProposeCandidates({&a, &a}, {q, q}, x.targets, 5, 2, 9, nullptr, &proposed_votes);
  const auto lists = a.NearestTargets(q, 5, 2, nullptr);
  EXPECT_EQ(VoteForCandidates({lists, lists}, x.targets, 9, &voted_votes), proposed);
  EXPECT_EQ(voted_votes, proposed_votes);
}

TEST(CandidateIndexTest, AnEmptyIndexProposesNothing) {
  const CandidateIndex empty(CandidateRows{}, 3);
  RowMatrix queries = RowMatrix::Zero(2, 0);
  CandidateQuery q;
  q.rows = &queries;
  EXPECT_EQ(empty.groups(), 0u);
  EXPECT_TRUE(ProposeCandidates({&empty}, {q}, 3, 4, 0, 10, nullptr).empty());
}

}  // namespace
}  // namespace shapedb::index
