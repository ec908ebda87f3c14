// The feature index of priority-driven search: every mesh's features per scale, as a query
// (all its sample points) and as a target (its selected ones), read from one snapshot, with
// what a query from a file needs besides (the likelihood models, the classified descriptors its
// own retrieval lists are measured against); and the target sets a search or an evaluation
// takes from it.
//
// Locking: FeatureSets is immutable once loaded and shared between readers. FeatureIndex is
// thread-safe; it caches the newest sets it loaded, so that queries on an unchanged database
// share one.
#pragma once

#include <cstdint>
#include <memory>
#include <mutex>
#include <vector>

#include "api/distinction_build.h"
#include "engine/distinction/batch_distinction.h"
#include "engine/pds/features.h"
#include "engine/pds/ranking.h"
#include "engine/pds/settings.h"
#include "index/candidate_index.h"
#include "shapedb/types.h"
#include "storage/store.h"

namespace shapedb {

// Feature sets for priority-driven search, read from one snapshot: per scale and mesh (in id
// order) all sample points as a query and the selected ones as a target; null where a mesh has
// no distinction yet.
struct FeatureSets {
  std::uint64_t generation = 0;
  DescriptorType descriptor = DescriptorType::kHsd;  // what distinction was computed on
  bool complete = false;                             // false: stale (a change since the last build)
  std::vector<double> scales;
  std::vector<MeshInfo> meshes;
  std::vector<std::vector<std::shared_ptr<const engine::PdsFeatures>>> full, selected;
  // Per scale and mesh: the distinction scores (predicted where unclassified) that selected the
  // target features, the predicted ones (what fast mode ranks a query's features by), and the
  // spacing of the selection, so that targets can be reselected with another cap.
  std::vector<std::vector<std::vector<double>>> priority;
  std::vector<std::vector<std::vector<double>>> predicted;
  std::vector<std::vector<double>> min_length;
  // Per scale: the likelihood model (predicts a new query's distinction), and the full
  // descriptors of every mesh of the population distinction is measured over (InLists: every
  // mesh; the classified ones in a state stored before issue 36), the lists a new query's RTDs
  // are measured against.
  std::vector<storage::LikelihoodModel> likelihood;
  std::vector<engine::DescriptorSet> classified;
  // Per position in `meshes`: the mesh's index in `classified` (alike at every scale, which
  // MeasureNewQueryRtds checks), or -1 outside it.
  std::vector<int> population_index;
  // Per scale, the candidate index over every mesh's selected features (owners are positions
  // in `meshes`).
  std::vector<std::shared_ptr<const index::CandidateIndex>> candidates;
  std::uint64_t sequence = 0;  // of the snapshot it was read from
  // Meshes of that population among `meshes`, and among every shard's (what the RTDs of targets
  // are prefixes of): equal with one shard.
  int classified_here = 0;
  int classified_meshes = 0;
  // Distinction was built without labels: every mesh is of the population, and features are
  // selected (a fast query's ranked) by SelectionPriority's unsupervised rule.
  bool unsupervised = false;

  // The position of a mesh in `meshes`, or -1.
  [[nodiscard]] int Find(MeshId id) const;
};

class FeatureIndex {
 public:
  // store and config must outlive this object.
  FeatureIndex(const storage::Store* store, const storage::DescriptorConfig* config);
  FeatureIndex(const FeatureIndex&) = delete;
  FeatureIndex& operator=(const FeatureIndex&) = delete;

  // The feature sets of the state `snap` shows: the cached ones when nothing changed since they
  // were read, else loaded (and cached when newer than the cache). FailedPrecondition before
  // the first distinction build. `classified_total`: the classified meshes of every shard
  // (< 0: of this one, the whole database).
  [[nodiscard]] Result<std::shared_ptr<const FeatureSets>> At(const storage::Store::Snapshot& snap,
                                                              int classified_total = -1) const;
  // The meshes of the population `snap` holds (InLists; from the cached sets when they are of
  // it).
  [[nodiscard]] Result<int> ClassifiedHere(const storage::Store::Snapshot& snap) const;

  // The feature sets of `snap`, read from the store (what At does on a miss).
  [[nodiscard]] Result<std::shared_ptr<const FeatureSets>> Load(const storage::Store::Snapshot& snap,
                                                                int classified_total = -1) const;

 private:
  const storage::Store* store_;
  const storage::DescriptorConfig* config_;
  mutable std::mutex mu_;
  mutable std::shared_ptr<const FeatureSets> cache_;  // guarded by mu_
};

// The features each of some meshes brings as a target, per scale, under the settings: its
// stored selection, that selection made again with settings.max_target_features as the cap,
// or all its points (settings.distinct false).
class TargetFeatures {
 public:
  // `targets` are positions in sets.meshes, `scales` scale indices; every target must have
  // features at every one of those scales. sets must outlive this object.
  TargetFeatures(const FeatureSets& sets, std::vector<std::size_t> targets, std::vector<std::size_t> scales,
                 const engine::PdsSettings& settings);

  [[nodiscard]] const std::vector<std::size_t>& targets() const { return targets_; }
  [[nodiscard]] const std::vector<std::size_t>& scales() const { return scales_; }
  // Target t's (index into targets()) features at the s-th scale searched.
  [[nodiscard]] const engine::PdsFeatures& At(std::size_t s, std::size_t t) const { return *features_[s][t]; }
  [[nodiscard]] const std::vector<const engine::PdsFeatures*>& AtScale(std::size_t s) const { return features_[s]; }

 private:
  std::vector<std::size_t> targets_, scales_;
  std::vector<std::vector<const engine::PdsFeatures*>> features_;  // per scale searched, per target
  std::vector<std::unique_ptr<engine::PdsFeatures>> reselected_;   // what those point to when made here
};

// The candidate index's rows at scale k: every mesh's selected features, in position order
// (owners are positions in sets.meshes), with their geometric terms.
[[nodiscard]] index::CandidateRows CandidateRowsAt(const FeatureSets& sets, std::size_t k);

// A query's features (one per scale searched) as the candidate index compares them, with the
// settings' geometric thresholds: the queries' rows are referenced, not copied.
[[nodiscard]] std::vector<index::CandidateQuery> CandidateQueries(const std::vector<const engine::PdsFeatures*>& query,
                                                                  const engine::PdsSettings& settings);

// The targets priority-driven search runs on for a query: unless settings.exhaustive or there
// are no more eligible targets than settings.candidates, the candidates the index proposes
// among the `eligible` ones (positions in sets.meshes, ascending) for the query's features at
// the scales searched; in position order. `votes` (if given) receives every position's vote.
[[nodiscard]] std::vector<std::size_t> SearchedTargets(const FeatureSets& sets,
                                                       const std::vector<std::size_t>& eligible,
                                                       const std::vector<const engine::PdsFeatures*>& query,
                                                       const std::vector<std::size_t>& scales,
                                                       const engine::PdsSettings& settings,
                                                       std::vector<double>* votes = nullptr);

// The targets a query searches, as indices into targets.targets() (ascending): the candidates
// SearchedTargets proposes among every target but `query_position` (or all of them); and every
// position's vote (empty when no candidate stage ran).
struct TargetSearch {
  std::vector<std::size_t> searched;
  std::vector<double> votes;
};
[[nodiscard]] TargetSearch CandidateTargets(const FeatureSets& sets, const TargetFeatures& targets,
                                            const std::vector<const engine::PdsFeatures*>& query, int query_position,
                                            const engine::PdsSettings& settings);

// Per entry of `searched` (indices into targets.targets()), that target's tally over
// targets.scales(): engine::SearchAndRank of the query (features `query`, predicted distinction
// `predicted`, one per scale searched) against those targets.
[[nodiscard]] std::vector<engine::TargetTally> TallyTargets(const TargetFeatures& targets,
                                                            const std::vector<const engine::PdsFeatures*>& query,
                                                            const std::vector<const std::vector<double>*>& predicted,
                                                            const std::vector<std::size_t>& searched,
                                                            const engine::PdsSettings& settings);

// The ranked list: the searched targets by their tallies (engine::OrderByTally, the one order
// of targets, under missing_cost), then the targets that were not searched, most votes first,
// then in order; `query_position` left out. Indices into targets.targets().
[[nodiscard]] std::vector<std::size_t> OrderTargets(const TargetFeatures& targets, const TargetSearch& search,
                                                    const std::vector<engine::TargetTally>& tallies, int query_position,
                                                    double missing_cost);

// The evaluation's full ranking of targets.targets() (all but `query_position`, when that is one
// of them) for a query with features `query` and predicted distinction `predicted` at
// targets.scales(): CandidateTargets, TallyTargets, OrderTargets. Database::Query takes only the
// top of the same candidates (engine::SearchTop), in the same order: its first `top` are this
// list's (tests hold them equal). Indices into targets.targets().
[[nodiscard]] std::vector<std::size_t> RankTargets(const FeatureSets& sets, const TargetFeatures& targets,
                                                   const std::vector<const engine::PdsFeatures*>& query,
                                                   const std::vector<const std::vector<double>*>& predicted,
                                                   int query_position, const engine::PdsSettings& settings);

// The feature sets of distinction computed in memory on `snap` (ComputeDistinction), as Load
// would read them had it been written, with its meshes' classes: what cross-validation and an
// evaluation under another classification search.
[[nodiscard]] Result<std::shared_ptr<FeatureSets>> FeatureSetsOf(const storage::Store& store,
                                                                 const storage::Store::Snapshot& snap,
                                                                 const storage::DescriptorConfig& config,
                                                                 const ComputedDistinction& computed);

// The random priorities of a mesh's `points` descriptors at a scale: the one rule of the random
// selections the evaluation compares distinction with (local-l2-random, pds-random).
[[nodiscard]] std::vector<double> RandomPriorityOf(MeshId mesh, std::size_t scale, int points);

// Selections the evaluation compares distinction's with: random priorities (RandomPriorityOf);
// by likelihood under the scale's Gaussian (§7): the least likely descriptors first, or those
// nearest the mesh's median likelihood; or every mesh by its predicted distinction (§7.2.3,
// what an unclassified mesh selects by).
enum class TargetSelection { kRandom, kUnlikely, kMidLikely, kPredicted };

// The same feature sets with every mesh's selected features replaced by a selection of as many
// features, spaced as its own, by `selection`, and its priorities (those a reselection and a
// fast query rank by) that selection's: pds-random, pds-unlikely, pds-midlikely, pds-predicted.
[[nodiscard]] std::shared_ptr<FeatureSets> Reselected(const FeatureSets& sets, TargetSelection selection);

// A query's own retrieval lists against every classified mesh of `classified`, one
// rank-to-difference mapping per row of `descriptors`: what a query from a file (or a held-out
// mesh) brings to the rank cost.
[[nodiscard]] std::vector<engine::RankToDifference> QueryRankToDifference(const engine::DescriptorSet& classified,
                                                                          const engine::RowMatrixXf& descriptors);
// The same lists as a stratified sample (QueryOptions::rtd_sample): measured exactly against
// the meshes `exact` of the population (indices into it: the query's candidates) and against
// `sample` meshes spread evenly over the others, each of those standing for (others / sample)
// of them (engine::RankToDifference::FromWeighted). Exactly QueryRankToDifference when sample
// is 0 or exact and sample together reach every mesh.
[[nodiscard]] std::vector<engine::RankToDifference> SampledQueryRankToDifference(
    const engine::DescriptorSet& population, const engine::RowMatrixXf& descriptors, const std::vector<int>& exact,
    int sample);
// A new query's (a file's, or a held-out mesh's) RTDs at every scale, by the one rule of
// QueryOptions::rtd_sample_from and rtd_sample: every mesh of the population up to
// rtd_sample_from, else sampled around the candidates the candidate stage proposes for it
// among the population. `features` (per scale of sets) gets its rtd and is Finish()ed. One
// database; FailedPrecondition when the population is empty.
// Whether MeasureNewQueryRtds samples (the population is larger than rtd_sample_from and
// rtd_sample > 0): the one rule, which what caches a new query's RTDs keys by too.
[[nodiscard]] bool SamplesNewQueryRtds(const FeatureSets& sets, const engine::PdsSettings& settings);
[[nodiscard]] Status MeasureNewQueryRtds(const FeatureSets& sets,
                                         const std::vector<std::shared_ptr<engine::PdsFeatures>>& features,
                                         const engine::PdsSettings& settings);

// Leave-one-out PDS among meshes: row q holds each other mesh's position (1 = best) in the list
// that Database::Query would rank for q among `meshes` (the same candidates and the same
// search, engine::SearchAndRank; the meshes that were no candidates follow, most votes first);
// the diagonal is 0. Positions rather than costs: the order may be lexicographic
// (correspondences matched, then cost, with missing_cost 0), which float costs would not keep.
[[nodiscard]] Result<std::vector<float>> PdsDistanceMatrix(const FeatureSets& sets, const std::vector<MeshId>& meshes,
                                                           const engine::PdsSettings& settings);

}  // namespace shapedb
