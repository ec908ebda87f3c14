// The feature index of priority-driven search (api/feature_index.h), on its own: what it
// loads from a snapshot, when it serves its cache, and the target sets it gives a search.
#include "api/feature_index.h"

#include <algorithm>
#include <cmath>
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
    std::size_t classified_rows = 0;
    for (std::size_t i = 0; i < sets->meshes.size(); ++i) {
      const MeshInfo& m = sets->meshes[i];
      ASSERT_NE(sets->full[k][i], nullptr);
      EXPECT_EQ(sets->full[k][i]->size(), b.config.options.points);
      EXPECT_EQ(sets->Find(m.id), static_cast<int>(i));
      // The target features are exactly the stored selection.
      const storage::FeatureRecord f =
          b.store->ReadFeatures(snap.get(), static_cast<std::uint8_t>(k), m.id).value().value();
      EXPECT_EQ(sets->selected[k][i]->source_index, f.indices);
      // Unclassified meshes are prioritised by predicted distinction.
      const storage::DistinctionRecord d =
          b.store->ReadDistinction(snap.get(), static_cast<std::uint8_t>(k), m.id).value().value();
      for (std::size_t p = 0; p < d.scores.size(); ++p) {
        EXPECT_EQ(sets->priority[k][i][p], m.class_name.empty() ? d.predicted[p] : d.scores[p]);
        EXPECT_EQ(m.class_name.empty(), std::isnan(d.scores[p]));
      }
      if (!m.class_name.empty()) classified_rows += static_cast<std::size_t>(b.config.options.points);
    }
    // A new query's retrieval lists are measured against the classified meshes only.
    EXPECT_EQ(static_cast<std::size_t>(sets->classified[k].features.rows()), classified_rows);
    EXPECT_EQ(sets->classified[k].mesh_count(), 11);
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

// A query ranked over HSD and FSD together (issue 20's combination per target) against the
// oracle: each descriptor's exhaustive SearchAndRank over the same targets, its tallies summed
// by hand, ranked by the one ranking rule. With the candidate stage, the searched targets are
// the union of each descriptor's candidates, tallied with both, and the others follow by their
// summed votes. With one descriptor it is RankTargets.
TEST_F(FeatureIndexTest, RankingOverTwoDescriptorsSumsTheirTalliesPerTarget) {
  const auto [h, f] = BuildHsdAndFsd();
  EXPECT_EQ(h->descriptor, DescriptorType::kHsd);
  EXPECT_EQ(f->descriptor, DescriptorType::kFsd);
  ASSERT_EQ(h->meshes.size(), f->meshes.size());
  std::vector<std::size_t> targets(h->meshes.size()), scales(h->scales.size());
  for (std::size_t i = 0; i < targets.size(); ++i) targets[i] = i;
  for (std::size_t k = 0; k < scales.size(); ++k) scales[k] = k;
  for (const bool exhaustive : {true, false}) {
    engine::PdsSettings settings;
    settings.exhaustive = exhaustive;
    settings.candidates = 3;  // of 11: the stage chooses
    settings.candidate_neighbors = 2;
    const TargetFeatures th(*h, targets, scales, settings), tf(*f, targets, scales, settings);
    for (int q = 0; q < static_cast<int>(targets.size()); ++q) {
      std::vector<DescriptorSearch> both(2);
      both[0] = {h.get(), &th, {}, {}};
      both[1] = {f.get(), &tf, {}, {}};
      for (DescriptorSearch& d : both) {
        for (std::size_t k : scales) {
          d.query.push_back(d.sets->full[k][static_cast<std::size_t>(q)].get());
          d.predicted.push_back(&d.sets->predicted[k][static_cast<std::size_t>(q)]);
        }
      }
      // The oracle's searched targets, tallies and votes.
      std::vector<std::size_t> searched;
      std::vector<double> votes(targets.size(), 0.0);
      for (const DescriptorSearch& d : both) {
        const TargetSearch one = CandidateTargets(*d.sets, *d.targets, d.query, q, settings);
        searched.insert(searched.end(), one.searched.begin(), one.searched.end());
        for (std::size_t i = 0; i < one.votes.size(); ++i) votes[i] += one.votes[i];
      }
      std::sort(searched.begin(), searched.end());
      searched.erase(std::unique(searched.begin(), searched.end()), searched.end());
      if (exhaustive) {
        EXPECT_EQ(searched.size(), targets.size() - 1);
      }
      std::vector<engine::TargetTally> sum(searched.size());
      for (const DescriptorSearch& d : both) {
        std::vector<engine::ScaleSearch> search(scales.size());
        for (std::size_t s = 0; s < scales.size(); ++s) {
          search[s].query = d.query[s];
          search[s].query_priority = d.predicted[s];
          for (std::size_t t : searched) search[s].targets.push_back(d.targets->AtScale(s)[t]);
        }
        const engine::RankedTargets one = engine::SearchAndRank(search, settings);
        for (std::size_t i = 0; i < searched.size(); ++i) {
          sum[i].matched += one.tallies[i].matched;
          sum[i].complete += one.tallies[i].complete;
          sum[i].cost += one.tallies[i].cost;
          sum[i].credit += one.tallies[i].credit;
        }
      }
      std::vector<std::size_t> want;
      for (std::size_t r : engine::RankTargets(sum, settings.missing_cost)) want.push_back(searched[r]);
      std::vector<std::tuple<double, std::size_t>> rest;
      for (std::size_t t = 0; t < targets.size(); ++t) {
        if (static_cast<int>(t) != q && !std::binary_search(searched.begin(), searched.end(), t)) {
          rest.emplace_back(-votes[t], t);
        }
      }
      std::sort(rest.begin(), rest.end());
      for (const auto& [vote, t] : rest) want.push_back(t);
      EXPECT_EQ(RankTargetsOver(both, q, settings), want) << "query " << q << (exhaustive ? " exhaustive" : "");
      // One descriptor alone is RankTargets.
      EXPECT_EQ(RankTargetsOver({both[1]}, q, settings), RankTargets(*f, tf, both[1].query, both[1].predicted, q, settings));
    }
  }
}

// CombineFeatureSets: every feature carries the other sets' rows and mappings of its own sample
// point (a target's selection stays the first sets'); combined with themselves, the sets rank
// every query exactly as alone (a mean of two equal rank sums is that sum, to the bit); and
// combined with another descriptor's they rank differently somewhere.
TEST_F(FeatureIndexTest, DescriptorsCombinedPerCorrespondenceCarryTheSameSamplePoints) {
  const auto [h, f] = BuildHsdAndFsd();
  const std::shared_ptr<FeatureSets> fh = CombineFeatureSets(*f, {h.get()}).value();
  const std::shared_ptr<FeatureSets> ff = CombineFeatureSets(*f, {f.get()}).value();
  ASSERT_EQ(fh->meshes.size(), f->meshes.size());
  EXPECT_EQ(fh->descriptor, DescriptorType::kFsd);
  for (std::size_t k = 0; k < f->scales.size(); ++k) {
    for (std::size_t i = 0; i < f->meshes.size(); ++i) {
      const engine::PdsFeatures& full = *fh->full[k][i];
      const engine::PdsFeatures& sel = *fh->selected[k][i];
      ASSERT_EQ(full.combined.size(), 1u);
      EXPECT_EQ(full.descriptors, f->full[k][i]->descriptors);
      EXPECT_EQ(full.combined[0].descriptors, h->full[k][i]->descriptors);
      EXPECT_EQ(sel.source_index, f->selected[k][i]->source_index) << "the first sets' selection";
      ASSERT_EQ(sel.combined.size(), 1u);
      ASSERT_EQ(sel.combined[0].rtd.size(), static_cast<std::size_t>(sel.size()));
      for (int r = 0; r < sel.size(); ++r) {
        const int source = sel.source_index[static_cast<std::size_t>(r)];
        EXPECT_EQ(sel.combined[0].descriptors.row(r), h->full[k][i]->descriptors.row(source));
        EXPECT_EQ(sel.combined[0].rtd[static_cast<std::size_t>(r)].Rank(0.3),
                  h->full[k][i]->rtd[static_cast<std::size_t>(source)].Rank(0.3));
      }
    }
  }
  std::vector<std::size_t> targets(f->meshes.size()), scales(f->scales.size());
  for (std::size_t i = 0; i < targets.size(); ++i) targets[i] = i;
  for (std::size_t k = 0; k < scales.size(); ++k) scales[k] = k;
  bool differs = false;
  for (const bool exhaustive : {true, false}) {
    engine::PdsSettings settings;
    settings.exhaustive = exhaustive;
    settings.candidates = 3;  // of 11: the stage chooses
    settings.candidate_neighbors = 2;
    const TargetFeatures tf(*f, targets, scales, settings), tff(*ff, targets, scales, settings),
        tfh(*fh, targets, scales, settings);
    for (int q = 0; q < static_cast<int>(targets.size()); ++q) {
      const auto rank = [&](const FeatureSets& sets, const TargetFeatures& t) {
        std::vector<const engine::PdsFeatures*> query;
        std::vector<const std::vector<double>*> predicted;
        for (std::size_t k : scales) {
          query.push_back(sets.full[k][static_cast<std::size_t>(q)].get());
          predicted.push_back(&sets.predicted[k][static_cast<std::size_t>(q)]);
        }
        return RankTargets(sets, t, query, predicted, q, settings);
      };
      const std::vector<std::size_t> alone = rank(*f, tf);
      EXPECT_EQ(rank(*ff, tff), alone) << "query " << q;
      differs = differs || rank(*fh, tfh) != alone;
    }
  }
  EXPECT_TRUE(differs) << "HSD's ranks change some list";
  // A weight reaches every feature; sets of other meshes and weights not above 0 are refused.
  const std::shared_ptr<FeatureSets> weighted = CombineFeatureSets(*f, {h.get()}, 0.25).value();
  EXPECT_EQ(weighted->full[0][0]->combined[0].weight, 0.25);
  EXPECT_EQ(weighted->selected[0][0]->combined[0].weight, 0.25);
  FeatureSets fewer;
  fewer.scales = f->scales;
  EXPECT_FALSE(CombineFeatureSets(*f, {&fewer}).ok());
  EXPECT_FALSE(CombineFeatureSets(*f, {h.get()}, 0).ok());
  EXPECT_FALSE(CombineFeatureSets(*f, {h.get()}, -1).ok());
}

}  // namespace
}  // namespace shapedb
