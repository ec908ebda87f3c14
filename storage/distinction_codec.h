// Records of the analysis half: distinction scores, rank-to-difference mappings, selected
// features, per-scale likelihood models with their distinction predictors, and the state of
// the last distinction build.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "engine/distinction/likelihood.h"
#include "shapedb/status.h"

namespace shapedb::storage {

// Key of per-(scale, mesh) records: scale index, then the mesh id big-endian.
[[nodiscard]] std::string ScaleMeshKey(std::uint8_t scale, std::uint64_t mesh);
[[nodiscard]] bool ParseScaleMeshKey(std::string_view key, std::uint8_t* scale, std::uint64_t* mesh);

inline constexpr std::string_view kDistinctionStateKey = "distinction/state";
[[nodiscard]] std::string LikelihoodKey(std::uint8_t scale);

struct DistinctionRecord {
  std::uint64_t generation = 0;
  std::vector<float> scores;  // NaN for an unclassified mesh; gains where the state's score_gains
  std::vector<float> likelihood;
  std::vector<float> predicted;
};

struct RtdRecord {
  std::uint64_t generation = 0;
  std::vector<int> ranks;
  std::vector<float> distances;  // descriptors x ranks
};

struct FeatureRecord {
  std::uint64_t generation = 0;
  std::vector<int> indices;
  double min_length = 0;
  bool by_prediction = false;
};

// The Gaussian of a scale's descriptors and the histogram that predicts distinction from
// likelihood (§7.1.2).
struct LikelihoodModel {
  std::uint64_t generation = 0;
  engine::GaussianModel gaussian;
  std::vector<double> bin_edges;  // ascending; the first bin holds everything below edges[0]
  std::vector<double> bin_means;  // edges.size() + 1
  std::vector<std::uint64_t> bin_counts;

  // The predicted distinction of a descriptor with log-likelihood p.
  [[nodiscard]] double Predict(double p) const;
};

struct DistinctionState {
  std::uint64_t generation = 0;
  bool complete = false;
  std::string metric = "dcg";
  std::uint32_t truncation = 0;
  std::uint8_t descriptor_type = 1;
  std::uint64_t pca_generation = 0;
  std::uint64_t classified_meshes = 0;
  std::int64_t built_unix_ms = 0;
  double seconds = 0;
  bool maintained = false;  // R-lists stored and maintained (truncation = R)
  double min_length = 0.3;  // selection spacing, x RAVG (what maintenance reselects with)
  std::uint32_t max_features = 15;
  // Built without labels (fewer than two classified meshes): every mesh's distinction class is
  // the nearest of these #k by GHSD-width centroids, and every mesh has lists and RTDs of its
  // own. Empty: distinction is measured against the meshes' own classes.
  engine::RowMatrixXf pseudo_classes;
  // Every mesh is in the lists, the unclassified ones too: they have lists and RTDs of their
  // own and are ranked in every list, but only classified descriptors are scored, each by the
  // classified meshes of its list (an unclassified mesh is neither a hit nor a miss). What every
  // build since issue 36 makes; a state stored before it (false) lists the classified meshes only.
  bool lists_unclassified = false;
  // Labeled states: the unclassified meshes (ascending ids) whose distinction a build measured
  // against a class predicted from the labeled meshes their lists retrieve, and that class. A
  // mesh classified since, or inserted since, is not predicted again before the next build.
  std::vector<std::pair<std::uint64_t, std::string>> predicted_classes;
  // Maintained states: a build over at least this many meshes in the lists (and on one shard)
  // finds each list's meshes through an HNSW graph instead of measuring every mesh; 0: never.
  // A build parameter, kept like min_length.
  std::uint64_t approximate_lists_from = 0;
  // What the build did: list_search_breadth > 0 when its lists are approximate (membership
  // proposed by the graph with this breadth and stride, distances exact); 0 when every list is
  // exact. Maintenance keeps lists as they are and enters or repairs them exactly.
  std::uint32_t list_search_breadth = 0;
  std::uint32_t list_search_stride = 0;
  // Maintained states: the records' scores are the metric's gain (engine::RankGain), which no
  // class's size changes, so that an insert rescores only the lists it enters; a reader divides
  // by the ideal of the class's size (engine::NormalizeGain). What every maintained build with
  // such a metric makes since issue 37; false: the normalized scores (states stored before it).
  bool score_gains = false;

  // The class predicted for an unclassified mesh at the build, empty when none.
  [[nodiscard]] const std::string& PredictedClassOf(std::uint64_t mesh) const;
  [[nodiscard]] bool unsupervised() const { return pseudo_classes.rows() > 0; }
  // Whether a mesh without a distinction class is in the lists.
  [[nodiscard]] bool lists_every_mesh() const { return lists_unclassified || unsupervised(); }
  [[nodiscard]] bool approximate_lists() const { return list_search_breadth > 0; }
};

// The maintained list of one descriptor: (mesh, nearest point) of its exact first L meshes,
// R <= L <= R + R/2 (or every other mesh when fewer).
struct RListRecord {
  std::uint64_t generation = 0;
  std::vector<std::pair<std::uint64_t, std::uint32_t>> list;
};
// An edit of a stored R-list (a merge operand of the "reverse" family, schema RListEdit):
// entries = (entries[0, position) ++ inserted ++ entries[position + erase, end))[0, length).
struct RListEdit {
  std::uint64_t generation = 0;  // the list's generation, which it must match
  std::uint32_t position = 0;
  std::uint32_t erase = 0;
  std::vector<std::pair<std::uint64_t, std::uint32_t>> inserted;
  std::uint32_t length = 0;
};
// What the merge operator stores in place of a list its edits do not fit, followed by why;
// DecodeRList reports it as Corruption (a failed merge would stop RocksDB's compactions).
inline constexpr std::string_view kFailedRListMerge = "!shapedb: ";

// Key of a per-descriptor record: scale index, mesh id, point (big-endian).
[[nodiscard]] std::string ScaleMeshPointKey(std::uint8_t scale, std::uint64_t mesh, std::uint32_t point);
[[nodiscard]] bool ParseScaleMeshPointKey(std::string_view key, std::uint8_t* scale, std::uint64_t* mesh,
                                          std::uint32_t* point);

[[nodiscard]] std::string EncodeDistinction(const DistinctionRecord& r);
[[nodiscard]] Result<DistinctionRecord> DecodeDistinction(std::string_view bytes);
[[nodiscard]] std::string EncodeRtd(const RtdRecord& r);
[[nodiscard]] Result<RtdRecord> DecodeRtd(std::string_view bytes);
[[nodiscard]] std::string EncodeFeatures(const FeatureRecord& r);
[[nodiscard]] Result<FeatureRecord> DecodeFeatures(std::string_view bytes);
[[nodiscard]] std::string EncodeLikelihood(const LikelihoodModel& m);
[[nodiscard]] Result<LikelihoodModel> DecodeLikelihood(std::string_view bytes);
[[nodiscard]] std::string EncodeRList(const RListRecord& r);
[[nodiscard]] Result<RListRecord> DecodeRList(std::string_view bytes);
[[nodiscard]] std::string EncodeRListEdit(const RListEdit& e);
[[nodiscard]] Result<RListEdit> DecodeRListEdit(std::string_view bytes);
// Applies an edit to a list; Corruption naming what does not fit (generation, the erased
// range, the length kept), and the list unchanged, when it does not apply.
[[nodiscard]] Status ApplyRListEdit(const RListEdit& edit, RListRecord* list);
[[nodiscard]] std::string EncodeDistinctionState(const DistinctionState& s);
[[nodiscard]] Result<DistinctionState> DecodeDistinctionState(std::string_view bytes);

}  // namespace shapedb::storage
