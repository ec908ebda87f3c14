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

class CandidateIndex {
 public:
  // Groups the rows (none are copied again) around ~sqrt(#rows) centroids of a deterministic
  // k-means (8 Lloyd steps from evenly spaced rows). `targets` is the number of targets.
  CandidateIndex(CandidateRows rows, std::size_t targets);

  // For each query row (#Q by d, the index's dimension), the `neighbors` nearest distinct
  // targets among those `allowed` (null: all) by the distance of their nearest row, probing
  // the `probes` nearest groups (0 or more than there are: all, exact). Per query row the
  // targets come nearest first, ties by lower position.
  [[nodiscard]] std::vector<std::vector<std::uint32_t>> NearestTargets(const CandidateQuery& query, int neighbors,
                                                                       int probes,
                                                                       const std::vector<char>* allowed) const;

  [[nodiscard]] int dimension() const { return static_cast<int>(rows_.rows.cols()); }
  [[nodiscard]] std::size_t groups() const { return first_.size() - 1; }
  [[nodiscard]] std::size_t MemoryUse() const;

 private:
  CandidateRows rows_;  // reordered so that each group's rows are contiguous
  std::size_t targets_;
  Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> centroids_;
  Eigen::VectorXf centroid_norms_, row_norms_;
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

}  // namespace shapedb::index
