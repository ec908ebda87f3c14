// The feature index of priority-driven search (api/feature_index.h), on its own: what it
// loads from a snapshot, when it serves its cache, and the target sets it gives a search.
#include "api/feature_index.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <random>
#include <tuple>
#include <utility>

#include <gtest/gtest.h>

#include "tests/api/built_store.h"

namespace shapedb {
namespace {

// A built store (exact unless asked) and a feature index over it.
class FeatureIndexTest : public ::testing::Test {
 protected:
  void Build(bool maintained = false) {
    b_ = testing::MakeBuiltStore(dir_.File("db"), maintained);
    index_ = std::make_unique<FeatureIndex>(b_.store.get(), &b_.config);
  }
  // Build()'s store's feature sets (HSD) and those of a store of the same meshes built on FSD.
  std::pair<std::shared_ptr<const FeatureSets>, std::shared_ptr<const FeatureSets>> BuildHsdAndFsd() {
    Build();
    const testing::BuiltStore fsd = testing::MakeBuiltStore(dir_.File("fsd"), false, DescriptorType::kFsd);
    const FeatureIndex fsd_index(fsd.store.get(), &fsd.config);
    return {index_->At(*b_.store->GetSnapshot()).value(), fsd_index.At(*fsd.store->GetSnapshot()).value()};
  }
  testing::TempDir dir_;
  testing::BuiltStore b_;
  std::unique_ptr<FeatureIndex> index_;
};

TEST_F(FeatureIndexTest, LoadsEveryMeshsFeaturesFromOneSnapshot) {
  Build();
  const testing::BuiltStore& b = b_;
  const FeatureIndex& index = *index_;
  const auto snap = b.store->GetSnapshot();
  const std::shared_ptr<const FeatureSets> sets = index.At(*snap).value();
  ASSERT_EQ(sets->meshes.size(), 12u);
  EXPECT_TRUE(sets->complete);
  EXPECT_EQ(sets->sequence, snap->sequence());
  EXPECT_EQ(sets->scales, b.config.options.scales);
  for (std::size_t i = 1; i < sets->meshes.size(); ++i) EXPECT_LT(sets->meshes[i - 1].id, sets->meshes[i].id);
  for (std::size_t k = 0; k < sets->scales.size(); ++k) {
    std::size_t listed_rows = 0;
    for (std::size_t i = 0; i < sets->meshes.size(); ++i) {
      const MeshInfo& m = sets->meshes[i];
      ASSERT_NE(sets->full[k][i], nullptr);
      EXPECT_EQ(sets->full[k][i]->size(), b.config.options.points);
      EXPECT_EQ(sets->Find(m.id), static_cast<int>(i));
      // The target features are exactly the stored selection.
      const storage::FeatureRecord f =
          b.store->ReadFeatures(snap.get(), static_cast<std::uint8_t>(k), m.id).value().value();
      EXPECT_EQ(sets->selected[k][i]->source_index, f.indices);
      // Unclassified meshes are prioritised by likelihood, the least likely first; a fast query
      // by id ranks by predicted distinction, as from a file.
      const storage::DistinctionRecord d =
          b.store->ReadDistinction(snap.get(), static_cast<std::uint8_t>(k), m.id).value().value();
      for (std::size_t p = 0; p < d.scores.size(); ++p) {
        EXPECT_EQ(sets->priority[k][i][p], m.class_name.empty() ? -static_cast<double>(d.likelihood[p]) : d.scores[p]);
        EXPECT_EQ(sets->predicted[k][i][p], d.predicted[p]);
        EXPECT_EQ(m.class_name.empty(), std::isnan(d.scores[p]));
      }
      listed_rows += static_cast<std::size_t>(b.config.options.points);
    }
    // A new query's retrieval lists are measured against every mesh, the unclassified one too
    // (it is in the lists).
    EXPECT_EQ(static_cast<std::size_t>(sets->classified[k].features.rows()), listed_rows);
    EXPECT_EQ(sets->classified[k].mesh_count(), 12);
  }
  EXPECT_EQ(sets->Find(999), -1);
}

TEST_F(FeatureIndexTest, ServesTheCacheUntilTheStoreChanges) {
  Build();
  testing::BuiltStore& b = b_;
  const FeatureIndex& index = *index_;
  const auto first = b.store->GetSnapshot();
  const std::shared_ptr<const FeatureSets> a = index.At(*first).value();
  EXPECT_EQ(index.At(*b.store->GetSnapshot()).value(), a) << "nothing changed: the same sets";
  // Any write makes a new state.
  storage::Store::Batch batch;
  batch.PutDistinctionState(b.store->ReadDistinctionState(nullptr).value().value());
  ASSERT_TRUE(b.store->Write(batch, false).ok());
  const auto second = b.store->GetSnapshot();
  const std::shared_ptr<const FeatureSets> c = index.At(*second).value();
  EXPECT_NE(c, a);
  EXPECT_EQ(c->sequence, second->sequence());
  // An older snapshot is served from the store, and does not displace the newer cache.
  const std::shared_ptr<const FeatureSets> old = index.At(*first).value();
  EXPECT_NE(old, c);
  EXPECT_EQ(old->sequence, first->sequence());
  EXPECT_EQ(index.At(*second).value(), c);
}

TEST_F(FeatureIndexTest, NeedsABuild) {
  std::unique_ptr<storage::Store> store = storage::Store::Open(dir_.File("bare"), {}).value();
  const storage::DescriptorConfig config;
  const FeatureIndex index(store.get(), &config);
  const Result<std::shared_ptr<const FeatureSets>> sets = index.At(*store->GetSnapshot());
  ASSERT_FALSE(sets.ok());
  EXPECT_EQ(sets.status().code(), Status::Code::kFailedPrecondition) << sets.status().ToString();
}

// Reselecting the targets with the cap the build used reproduces the stored selection: the
// evaluation's -f<N> variants compare caps on the same footing as the build's own.
TEST_F(FeatureIndexTest, TargetsReselectedWithTheBuildsCapAreTheStoredSelection) {
  Build(/*maintained=*/true);
  const testing::BuiltStore& b = b_;
  const FeatureIndex& index = *index_;
  const std::shared_ptr<const FeatureSets> sets = index.At(*b.store->GetSnapshot()).value();
  const storage::DistinctionState state = b.store->ReadDistinctionState(nullptr).value().value();
  std::vector<std::size_t> targets(sets->meshes.size()), scales(sets->scales.size());
  for (std::size_t i = 0; i < targets.size(); ++i) targets[i] = i;
  for (std::size_t k = 0; k < scales.size(); ++k) scales[k] = k;
  engine::PdsSettings stored, reselected, all, capped;
  reselected.max_target_features = static_cast<int>(state.max_features);
  all.distinct = false;
  capped.max_target_features = 2;
  const TargetFeatures s(*sets, targets, scales, stored), r(*sets, targets, scales, reselected),
      a(*sets, targets, scales, all), c(*sets, targets, scales, capped);
  for (std::size_t k = 0; k < scales.size(); ++k) {
    for (std::size_t t = 0; t < targets.size(); ++t) {
      EXPECT_EQ(&s.At(k, t), sets->selected[k][t].get());
      EXPECT_EQ(&a.At(k, t), sets->full[k][t].get());
      EXPECT_EQ(r.At(k, t).source_index, sets->selected[k][t]->source_index) << "scale " << k << " target " << t;
      EXPECT_LE(c.At(k, t).size(), 2);
      ASSERT_GE(c.At(k, t).size(), 1);
      EXPECT_EQ(c.At(k, t).source_index.front(), sets->selected[k][t]->source_index.front());
    }
  }
}

// RankTargets, the one ranking of a query's targets, against its oracle: the exhaustive
// SearchAndRank of the candidates the stage proposes (all targets but the query when
// exhaustive), ranked by the one ranking rule, then the others by their votes, most first.
TEST_F(FeatureIndexTest, RankTargetsSearchesTheCandidatesAndOrdersTheRestByVotes) {
  const auto [h, f] = BuildHsdAndFsd();
  for (const FeatureSets* sets : {h.get(), f.get()}) {
    std::vector<std::size_t> targets(sets->meshes.size()), scales(sets->scales.size());
    for (std::size_t i = 0; i < targets.size(); ++i) targets[i] = i;
    for (std::size_t k = 0; k < scales.size(); ++k) scales[k] = k;
    for (const bool exhaustive : {true, false}) {
      engine::PdsSettings settings;
      settings.exhaustive = exhaustive;
      settings.candidates = 3;  // of 11: the stage chooses
      settings.candidate_neighbors = 2;
      const TargetFeatures tf(*sets, targets, scales, settings);
      for (int q = 0; q < static_cast<int>(targets.size()); ++q) {
        std::vector<const engine::PdsFeatures*> query;
        std::vector<const std::vector<double>*> predicted;
        for (std::size_t k : scales) {
          query.push_back(sets->full[k][static_cast<std::size_t>(q)].get());
          predicted.push_back(&sets->predicted[k][static_cast<std::size_t>(q)]);
        }
        const TargetSearch candidates = CandidateTargets(*sets, tf, query, q, settings);
        if (exhaustive) {
          EXPECT_EQ(candidates.searched.size(), targets.size() - 1);
        }
        std::vector<engine::ScaleSearch> search(scales.size());
        for (std::size_t s = 0; s < scales.size(); ++s) {
          search[s].query = query[s];
          search[s].query_priority = predicted[s];
          for (std::size_t t : candidates.searched) search[s].targets.push_back(tf.AtScale(s)[t]);
        }
        const engine::RankedTargets ranked = engine::SearchAndRank(search, settings);
        std::vector<std::size_t> want;
        for (std::size_t r : engine::OrderByTally(ranked.tallies, settings.missing_cost)) {
          want.push_back(candidates.searched[r]);
        }
        std::vector<std::tuple<double, std::size_t>> rest;
        for (std::size_t t = 0; t < targets.size(); ++t) {
          if (static_cast<int>(t) != q &&
              !std::binary_search(candidates.searched.begin(), candidates.searched.end(), t)) {
            rest.emplace_back(candidates.votes.empty() ? 0.0 : -candidates.votes[t], t);
          }
        }
        std::sort(rest.begin(), rest.end());
        for (const auto& [vote, t] : rest) want.push_back(t);
        EXPECT_EQ(RankTargets(*sets, tf, query, predicted, q, settings), want)
            << "query " << q << (exhaustive ? " exhaustive" : "");
      }
    }
  }
}

}  // namespace
}  // namespace shapedb

namespace shapedb {
namespace {

// A population of `meshes` random meshes of `rows` descriptors each.
engine::DescriptorSet RandomPopulation(int meshes, int rows, int dim, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> g;
  engine::DescriptorSet set;
  set.features.resize(static_cast<Eigen::Index>(meshes) * rows, dim);
  for (Eigen::Index i = 0; i < set.features.size(); ++i) set.features.data()[i] = g(rng);
  set.first_row.push_back(0);
  for (int m = 0; m < meshes; ++m) {
    set.first_row.push_back(set.first_row.back() + rows);
    set.class_of_mesh.push_back(0);
  }
  return set;
}

TEST(SampledQueryRtdTest, ASampleReachingEveryMeshIsTheExactListAndASmallOneIsCloseToIt) {
  const engine::DescriptorSet population = RandomPopulation(600, 8, 6, 3);
  const engine::DescriptorSet queries = RandomPopulation(1, 16, 6, 4);
  const std::vector<engine::RankToDifference> exact = QueryRankToDifference(population, queries.features);
  // The oracle: a sample that reaches every mesh, or none, is the exact list.
  for (const auto& [near, sample] : std::vector<std::pair<std::vector<int>, int>>{{{}, 600}, {{1, 2, 3}, 597}, {{5}, 0}}) {
    const std::vector<engine::RankToDifference> same =
        SampledQueryRankToDifference(population, queries.features, near, sample);
    ASSERT_EQ(same.size(), exact.size());
    for (std::size_t p = 0; p < exact.size(); ++p) {
      EXPECT_EQ(same[p].ranks(), exact[p].ranks());
      EXPECT_EQ(same[p].distances(), exact[p].distances());
    }
  }
  // Each row's 40 nearest meshes measured exactly (what a query's candidates stand for) and 100
  // of the other 560: the first ranks are exact, the rest within the sample's resolution.
  const engine::RowMatrixXf dist = engine::MinDistanceToMeshes(population, queries.features, false);
  for (Eigen::Index p = 0; p < dist.rows(); ++p) {
    std::vector<int> order(600);
    std::iota(order.begin(), order.end(), 0);
    std::sort(order.begin(), order.end(), [&](int a, int b) { return dist(p, a) < dist(p, b); });
    const std::vector<int> near(order.begin(), order.begin() + 40);
    const engine::RankToDifference sampled =
        SampledQueryRankToDifference(population, queries.features.middleRows(p, 1), near, 100).front();
    const engine::RankToDifference& whole = exact[static_cast<std::size_t>(p)];
    ASSERT_EQ(sampled.ranks(), whole.ranks());
    for (std::size_t j = 0; j < whole.ranks().size() && whole.ranks()[j] <= 32; ++j) {
      EXPECT_EQ(sampled.distances()[j], whole.distances()[j]) << "rank " << whole.ranks()[j];
    }
    for (int r : {64, 128, 256, 512}) {
      const double d = dist(p, order[static_cast<std::size_t>(r - 1)]);
      EXPECT_NEAR(sampled.Rank(d), whole.Rank(d), 0.25 * r + 12) << "row " << p << " rank " << r;
    }
  }
}

// Through the feature sets: a sampled query's RTDs are the exact ones when the sample reaches
// every mesh, and rtd_sample_from keeps small populations exact.
TEST_F(FeatureIndexTest, ANewQuerysRtdsAreSampledOnlyAboveTheSize) {
  Build();
  const std::shared_ptr<const FeatureSets> sets = index_->At(*b_.store->GetSnapshot()).value();
  const auto copy = [&](std::size_t mesh) {
    std::vector<std::shared_ptr<engine::PdsFeatures>> f;
    for (std::size_t k = 0; k < sets->scales.size(); ++k) {
      f.push_back(std::make_shared<engine::PdsFeatures>(*sets->full[k][mesh]));
      f.back()->rtd.clear();
    }
    return f;
  };
  const std::vector<std::shared_ptr<engine::PdsFeatures>> exact = copy(0);
  engine::PdsSettings settings = engine::SettingsOf(QueryOptions{});
  ASSERT_OK(MeasureNewQueryRtds(*sets, exact, settings));
  const std::vector<std::shared_ptr<engine::PdsFeatures>> sampled = copy(0);
  settings.rtd_sample_from = 0;
  settings.rtd_sample = 3;
  settings.candidates = 4;
  ASSERT_OK(MeasureNewQueryRtds(*sets, sampled, settings));
  const std::vector<std::shared_ptr<engine::PdsFeatures>> everything = copy(0);
  settings.rtd_sample = 100;
  ASSERT_OK(MeasureNewQueryRtds(*sets, everything, settings));
  bool any_differs = false;
  for (std::size_t k = 0; k < sets->scales.size(); ++k) {
    ASSERT_EQ(exact[k]->rtd.size(), static_cast<std::size_t>(exact[k]->size()));
    for (std::size_t p = 0; p < exact[k]->rtd.size(); ++p) {
      EXPECT_EQ(exact[k]->rtd[p].ranks(), engine::RtdRanks(12));  // every mesh of the population
      EXPECT_EQ(everything[k]->rtd[p].distances(), exact[k]->rtd[p].distances());
      EXPECT_EQ(sampled[k]->rtd[p].ranks(), exact[k]->rtd[p].ranks());
      any_differs = any_differs || sampled[k]->rtd[p].distances() != exact[k]->rtd[p].distances();
    }
  }
  EXPECT_TRUE(any_differs);  // 4 candidates and 3 of the other 8 do not make every list
}

}  // namespace
}  // namespace shapedb
