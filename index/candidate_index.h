// The candidate stage of a query (SPEC 2-3): before exact priority-driven search, an index
// over every target's selected features proposes the targets worth searching. Each query
// feature votes for the `neighbors` targets that own its nearest stored features; the targets
// with the most votes over all of the query's features and scales are the candidates.
//
// Per scale the index is an inverted file: the features are grouped around centroids of a
// k-means of themselves (about sqrt(#features) of them), and a query feature measures the
// features of its `probes` nearest groups exactly. Probing every group gives the exact
// nearest features (the brute-force twin the tests compare with); probing a few makes a
// query's cost grow with the square root of the collection.
//
// Every distance from a row (to a centroid or a query feature) is computed by one fixed
// sequence of operations whatever else the index holds, so that indexes over parts of the rows
// that share one set of centroids give, merged, exactly what one index over all the rows gives:
// a sharded database's ranks each index their own shard (mpi/sharded_candidates.h).
//
// Thread safety: immutable once built; Propose may run concurrently.
#pragma once

#include <cstdint>
#include <limits>
#include <vector>

#include <Eigen/Core>

namespace shapedb::index {

// One scale's features: #rows by d (row-major), and for each row the target owning it.
struct CandidateRows {
  Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> rows;
  std::vector<std::uint32_t> owner;  // a target position, < the number of targets
  // Per row, the two geometric terms a correspondence is first tested on (PdsFeatures'
  // radius_ratio and radial_normal): a stored feature that fails either against a query
  // feature cannot correspond to it, and gets no vote from it.
  std::vector<float> radius_ratio, radial_normal;
};

// A query's features as the index compares them: descriptors, and the same two terms with
// the thresholds of SPEC 2 (max_radius, max_normal; +inf: no test).
struct CandidateQuery {
  const Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>* rows = nullptr;
  const std::vector<double>* radius_ratio = nullptr;
  const std::vector<double>* radial_normal = nullptr;
  double max_radius = std::numeric_limits<double>::infinity();
  double max_normal = std::numeric_limits<double>::infinity();
};

using CandidateMatrix = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// The number of groups of an index over `rows` rows: about sqrt(rows), at least 1 (0 for none).
[[nodiscard]] std::size_t CandidateGroups(std::size_t rows);

// Which of `rows` rows (by their position) the k-means is fitted on: every row up to
// kCentroidSamplePerGroup per group, else that many evenly spaced ones, so that fitting costs
// O(sqrt(rows)) per row at any size (a few hundred rows per centroid is all a k-means needs).
inline constexpr std::size_t kCentroidSamplePerGroup = 256;
[[nodiscard]] std::vector<std::size_t> CentroidSample(std::size_t rows);

// The `groups` centroids (#groups by d) of a deterministic k-means of the sample's rows: 8
// Lloyd steps from evenly spaced rows; an empty group keeps its centroid.
[[nodiscard]] CandidateMatrix FitCentroids(const CandidateMatrix& sample, std::size_t groups);

// One target a query feature votes for: the distance of the target's nearest row (less the
// query's own squared norm, the same for every row) and the target's position.
struct ScoredTarget {
  float distance = 0;
  std::uint32_t target = 0;
  friend bool operator<(const ScoredTarget& a, const ScoredTarget& b) {
    return a.distance != b.distance ? a.distance < b.distance : a.target < b.target;
  }
  friend bool operator==(const ScoredTarget& a, const ScoredTarget& b) = default;
};

class CandidateIndex {
 public:
  // Groups the rows (copied, transposed per group) around the CandidateGroups(#rows) centroids
  // FitCentroids fits on their CentroidSample. `targets` is the number of targets.
  CandidateIndex(const CandidateRows& rows, std::size_t targets);
  // Groups the rows around the given centroids (#groups by the rows' d; a row goes to its
  // nearest, the lower one on ties): what a shard does with the centroids of all shards' rows.
  CandidateIndex(const CandidateRows& rows, std::size_t targets, CandidateMatrix centroids);

  // For each query row (#Q by d, the index's dimension), the `neighbors` nearest distinct
  // targets among those `allowed` (null: all) by the distance of their nearest row, probing
  // the `probes` nearest groups (0 or more than there are: all, exact). Per query row the
  // targets come nearest first, ties by lower position.
  [[nodiscard]] std::vector<std::vector<std::uint32_t>> NearestTargets(const CandidateQuery& query, int neighbors,
                                                                       int probes,
                                                                       const std::vector<char>* allowed) const;
  // The same with each target's distance (nearest first, ties by lower position): lists of
  // indexes over parts of the rows with the same centroids merge, by ScoredTarget's order,
  // into exactly this index's list over all of them.
  [[nodiscard]] std::vector<std::vector<ScoredTarget>> NearestScoredTargets(const CandidateQuery& query,
                                                                            int neighbors, int probes,
                                                                            const std::vector<char>* allowed) const;

  [[nodiscard]] int dimension() const { return static_cast<int>(dimension_); }
  [[nodiscard]] std::size_t groups() const { return first_.size() - 1; }
  [[nodiscard]] const CandidateMatrix& centroids() const { return centroids_; }
  [[nodiscard]] std::size_t MemoryUse() const;

 private:
  // The rows reordered so that each group's are contiguous: group g's rows stored transposed
  // in `columns_` (d by its size, from first_[g] * d), the layout in which each distance is one
  // fixed sum (see the top of this file), with their owners and geometric terms.
  std::vector<float> columns_;
  std::vector<std::uint32_t> owner_;
  std::vector<float> radius_ratio_, radial_normal_;  // empty: no geometric tests
  Eigen::Index dimension_ = 0;
  std::size_t targets_;
  CandidateMatrix centroids_;
  std::vector<float> centroid_columns_;  // centroids_ transposed (d by #groups)
  std::vector<float> centroid_norms_, row_norms_;
  std::vector<std::size_t> first_;  // group g holds rows [first_[g], first_[g + 1])
};

// The candidates of one query: every query feature at every scale votes for its `neighbors`
// nearest targets (the r-th nearest, r = 0.., with weight 1 / (1 + r)); the `limit` targets with
// the most weight are returned in target order (ties by lower position). A target with no
// vote is never a candidate. `indexes` and `queries` are per scale searched.
[[nodiscard]] std::vector<std::uint32_t> ProposeCandidates(const std::vector<const CandidateIndex*>& indexes,
                                                           const std::vector<CandidateQuery>& queries,
                                                           std::size_t targets, int neighbors, int probes,
                                                           std::size_t limit, const std::vector<char>* allowed,
                                                           std::vector<double>* votes = nullptr);

// ProposeCandidates' vote over lists already found: `nearest` per scale and query row, each
// list nearest first (what NearestTargets gives, or the merge of shards' scored lists).
[[nodiscard]] std::vector<std::uint32_t> VoteForCandidates(
    const std::vector<std::vector<std::vector<std::uint32_t>>>& nearest, std::size_t targets, std::size_t limit,
    std::vector<double>* votes = nullptr);

}  // namespace shapedb::index
