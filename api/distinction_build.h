// Batch distinction (SPEC 1.6-1.9): every descriptor's retrieval list over the other classified
// meshes (exact, or R-truncated and maintained), its score, RTD, the per-scale likelihood
// models with their predictions, and every mesh's selected features, computed from one snapshot
// (what Build writes, and what the deep check compares the stored records with).
#pragma once

#include <map>
#include <memory>
#include <optional>
#include <string>
#include <unordered_map>
#include <vector>

#include "api/maintained_distinction.h"
#include "api/shards.h"
#include "shapedb/database.h"
#include "storage/store.h"

namespace shapedb {

// Everything a distinction build computes from one snapshot, before it is written.
struct ComputedDistinction {
  storage::DistinctionState state;
  std::vector<MeshInfo> meshes;                  // in id order, with their distinction classes
  // The meshes (of every shard) in the lists (InLists): each of them has lists over the others.
  std::uint64_t population = 0;
  std::vector<storage::LikelihoodModel> models;  // per scale
  // Per scale and mesh.
  std::vector<std::vector<storage::DistinctionRecord>> dist;
  std::vector<std::vector<storage::RtdRecord>> rtds;
  std::vector<std::vector<storage::FeatureRecord>> features;
  // Maintained: the in-memory state the records came from, whose lists (MaintainedList) are
  // the R-lists to store; null in exact mode.
  std::unique_ptr<MaintainedState> maintained;
  double distinction_seconds = 0, model_seconds = 0;

  // Whether there was anything to compute (two meshes or more).
  [[nodiscard]] bool computed() const { return !dist.empty(); }
};

// The classes distinction is computed under when not the stored ones (cross-validation, or an
// evaluation against another classification): per mesh id its class; a mesh it does not name
// is unclassified. Under such classes the likelihood Gaussians are fitted on the descriptors of
// the meshes in the lists only (InLists), so that where the state lists classified meshes only,
// an unclassified (held-out) mesh takes no part in anything but its own predictions.
using ClassOverride = std::unordered_map<MeshId, std::string>;

// Every distinction record from the snapshot's compressed descriptors (of state's type), with
// the state's metric, truncation, mode and selection parameters. `models` (per scale) are used
// as they are when given, otherwise fitted. With fewer than two classified meshes, distinction
// is unsupervised: measured against pseudo-classes of the meshes' GHSDs (the result's
// state.pseudo_classes), every mesh in the lists; with fewer than two meshes nothing is
// computed (computed() is false; state.classified_meshes says how many are classified). With
// `classes`, the meshes' class names in the result are those classes; the result's class names
// are the distinction classes (the pseudo-classes when unsupervised). On shards (`shards` given, a collective) each computes
// the records of its own meshes, with lists, class sizes and models over every shard's, exactly
// as one database of all of them would; only maintained distinction (NotSupported otherwise).
// A maintained computation on one process over at least state.approximate_lists_from listed
// meshes finds its lists' meshes through an HNSW graph (the result's state says so). With
// `stored_lists` (the deep check of approximate lists, which no computation reproduces) the
// lists are the snapshot's stored ones, loaded as a reopen loads them (a malformed one is
// Corruption), and every other record is computed from them.
[[nodiscard]] Result<ComputedDistinction> ComputeDistinction(
    const storage::Store& store, const storage::Store::Snapshot* snap, const storage::DescriptorConfig& config,
    const storage::DistinctionState& state, const std::vector<storage::LikelihoodModel>* models,
    const ClassOverride* classes = nullptr, Shards* shards = nullptr, bool stored_lists = false);

// What a build computes (BuildDistinction, and cross-validation's folds): ComputeDistinction,
// and where `predict_classes`, the state is maintained and labeled and lists unclassified
// meshes, a class predicted for each unclassified mesh from the labeled meshes its lists
// retrieve (PredictClasses in the .cc), the distinction computed again with each of them
// measured against its class, and the predictions in the result's state. A collective on shards.
[[nodiscard]] Result<ComputedDistinction> ComputeBuildDistinction(
    const storage::Store& store, const storage::Store::Snapshot* snap, const storage::DescriptorConfig& config,
    const storage::DistinctionState& state, bool predict_classes, const ClassOverride* classes = nullptr,
    Shards* shards = nullptr);

// The class a mesh's distinction is measured against under `state`: its own class; for an
// unclassified mesh of a labeled state, the class the build predicted for it (empty: none);
// in an unsupervised state the pseudo-class nearest its GHSD (`ghsd`, `columns` wide; read
// from the store by the second form). The one rule for builds, maintenance, the
// feature index and the deep check.
[[nodiscard]] std::string DistinctionClassOf(const storage::DistinctionState& state, const MeshInfo& mesh,
                                             const float* ghsd, Eigen::Index columns);
[[nodiscard]] Result<std::string> DistinctionClassOf(const storage::Store& store, const storage::Store::Snapshot* snap,
                                                     const storage::DistinctionState& state, const MeshInfo& mesh);

// How many meshes each distinction class has (DistinctionClassOf; the meshes of no class are not
// counted), over every shard (a collective: every shard calls it, and a failure on one is every
// shard's): what a score kept as a gain (storage::DistinctionState::score_gains) is divided by
// the ideal of when it is read. A scan of the mesh records (and, unsupervised, of their GHSDs).
[[nodiscard]] Result<std::map<std::string, int>> DistinctionClassSizes(const storage::Store& store,
                                                                       const storage::Store::Snapshot* snap,
                                                                       const storage::DistinctionState& state,
                                                                       Shards& shards);

// Whether a mesh whose distinction class is `distinction_class` (empty: none) has lists and
// an RTD and is ranked in the lists of `state`: a classified mesh always, an unclassified one
// when the state lists every mesh (storage::DistinctionState::lists_every_mesh). The one rule
// of who is in the lists, for builds, maintenance, the feature index and the deep check.
[[nodiscard]] bool InLists(const storage::DistinctionState& state, const std::string& distinction_class);

// What a scale's likelihood model says of descriptors (§7): each row's log-likelihood and the
// distinction predicted from it. The one definition of prediction: stored meshes keep both
// rounded to float, a query's features use them as they are.
struct Prediction {
  Eigen::VectorXd likelihood;
  std::vector<double> predicted;
};
[[nodiscard]] Prediction Predict(const storage::LikelihoodModel& model, const engine::RowMatrixXf& rows);
// The same from log-likelihoods already computed (a build fits its predictor on them first).
[[nodiscard]] Prediction Predict(const storage::LikelihoodModel& model, Eigen::VectorXd likelihood);

// The priority a stored mesh's descriptor is selected by (§5.1.2): its distinction where it
// was measured against labels (`score`, NaN where not), otherwise - an unclassified mesh, or
// any mesh of an unsupervised state - its negated log-likelihood, the least likely first (§7's
// likelihood-based selection). Why not the distinction predicted from likelihood, nor the
// pseudo-classes' distinction: on the PSB training half, an unlabeled fold beside four labeled
// ones (eval --folds 5 --protocol unlabeled-fold) retrieved DCG 60.2 selecting by prediction,
// 60.6 least likely first (the default since) and 60.9 at random; with every label hidden the pseudo-classes'
// distinction retrieved 1.0 DCG worse than random (bench/run_no_label_table.py).
[[nodiscard]] double SelectionPriority(bool unsupervised, float score, double likelihood);
// The priority a query's descriptor (no score) is ranked by in a fast query: its predicted
// distinction, or in an unsupervised state its negated log-likelihood.
[[nodiscard]] double QueryPriority(bool unsupervised, double likelihood, double predicted);
// QueryPriority of each descriptor of a query.
[[nodiscard]] std::vector<double> QuerySelectionPriorities(bool unsupervised, const Prediction& prediction);

// The Gaussian of a scale is fitted on every stride-th of the `pooled` descriptor rows (all
// meshes', mesh by mesh in id order, point by point), so that at most 65,536 are used.
[[nodiscard]] std::size_t GaussianFitStride(std::size_t pooled);
// A scale's predictor of distinction from likelihood (§7.1.2), from the likelihood and score
// of every classified descriptor (in row order): bins from the 5% quantile of likelihood to
// its maximum, one bin for the long low tail below, each predicting its mean score.
void FitPredictor(const std::vector<double>& likelihood, const std::vector<double>& score,
                  storage::LikelihoodModel* model);

// The descriptor a build with `options` computes distinction on after `old_state` (the stored
// one, if any): options.descriptor when given, else the old state's, else kDefaultDescriptor
// when the database describes FSDs, else HSD.
[[nodiscard]] DescriptorType BuildDescriptor(const BuildOptions& options, const storage::DescriptorConfig& config,
                                             const std::optional<storage::DistinctionState>& old_state);

// The distinction state a build with `options` makes after `old_state` (the stored one, if
// any): the next generation, the metric, the mode and R (BuildMode::kKeep: the old state's),
// the selection parameters and the descriptor. InvalidArgument for options out of range, and
// for SD (distinction is computed on HSD or FSD).
[[nodiscard]] Result<storage::DistinctionState> DistinctionStateFor(
    const BuildOptions& options, const storage::DescriptorConfig& config,
    const std::optional<storage::DistinctionState>& old_state, std::uint64_t pca_generation);

// Build's second half: a new distinction generation on PCA generation `pca_generation`,
// computed and written (models and an incomplete state first, then the meshes in groups, then
// the complete state, so that an interrupted build leaves distinction stale, never mixed).
// `maintained` receives the in-memory state of a maintained build. Requires the writer lock.
// A collective on shards.
[[nodiscard]] Status BuildDistinction(storage::Store* store, const storage::DescriptorConfig& config,
                                      std::uint64_t pca_generation, const BuildOptions& options, BuildReport* report,
                                      std::unique_ptr<MaintainedState>* maintained, Shards& shards);

// BuildDistinction's write, of what `computed` holds (on shards, this shard's meshes):
// the models and an incomplete state first (and no R-lists of an earlier build), then the
// meshes' records in groups (with each descriptor's R-list from lists[scale] when maintained),
// then the complete state, so that an interrupted build leaves distinction stale, never
// mixed. computed->state becomes the state written.
[[nodiscard]] Status WriteDistinction(storage::Store* store, const storage::DescriptorConfig& config,
                                      ComputedDistinction* computed,
                                      const std::vector<const index::RListMaintainer*>& lists,
                                      const BuildOptions& options, BuildReport* report, Shards& shards);

}  // namespace shapedb
