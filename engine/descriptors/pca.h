// Principal component analysis of descriptor sets (SPEC 1.5): a mean and the top-k
// orthonormal directions of variance. Exact (covariance + symmetric eigensolver) for
// dimensions up to 1024; above, the randomized range finder of Halko, Martinsson and
// Tropp (2011) with power iterations, which needs a few passes over the data instead of a
// d x d eigenproblem.
#pragma once

#include <cstdint>

#include "engine/descriptors/spherical_harmonics.h"
#include "shapedb/status.h"

namespace shapedb::engine {

struct PcaModel {
  Eigen::VectorXf mean;       // d
  RowMatrixXf components;     // k by d, orthonormal rows in order of decreasing variance
  Eigen::VectorXf variances;  // k: variance of the data along each component
  double total_variance = 0;  // sum of the variances along all d dimensions

  [[nodiscard]] int input_dim() const { return static_cast<int>(mean.size()); }
  [[nodiscard]] int output_dim() const { return static_cast<int>(components.rows()); }
  // #rows by k coordinates of x (#rows by d) in the component basis.
  [[nodiscard]] RowMatrixXf Project(const Eigen::Ref<const RowMatrixXf>& x) const;
  // #rows by d reconstruction from coordinates.
  [[nodiscard]] RowMatrixXf Reconstruct(const Eigen::Ref<const RowMatrixXf>& y) const;
};

struct PcaOptions {
  int components = 0;        // k; must be in [1, min(#rows, d)]
  int oversampling = 16;     // extra random directions for the randomized method
  int power_iterations = 1;  // passes that sharpen the randomized range
  int exact_max_dim = 1024;  // dimensions up to this use the exact method
  std::uint64_t seed = 1;
};

// Fits a PCA model to data (#rows by d, one sample per row).
[[nodiscard]] Result<PcaModel> FitPca(const Eigen::Ref<const RowMatrixXf>& data, const PcaOptions& options);

// The number of components kept for a descriptor of dimension d: ~10% (round(d / 10), at least 2).
[[nodiscard]] int DefaultPcaComponents(int d);

}  // namespace shapedb::engine
