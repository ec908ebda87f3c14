// A multivariate Gaussian of a database's descriptors (§7.1.1): mean and regularized
// covariance, and the log-likelihood p(x) = -1/2 (x - mu)^T Sigma^-1 (x - mu) (the constant
// normalization dropped: only the order of descriptors matters).
#pragma once

#include <Eigen/Core>

#include "engine/descriptors/spherical_harmonics.h"
#include "shapedb/status.h"

namespace shapedb::engine {

struct GaussianModel {
  Eigen::VectorXd mean;
  Eigen::MatrixXd covariance;    // regularized: sample covariance + lambda I
  Eigen::MatrixXd inverse_chol;  // L^-1 with covariance = L L^T, so p(x) = -1/2 |L^-1 (x - mu)|^2
  double regularization = 0;     // lambda

  // Log-likelihood of every row of x (#rows by d).
  [[nodiscard]] Eigen::VectorXd LogLikelihood(const Eigen::Ref<const RowMatrixXf>& x) const;
};

// Fits the model to data (#rows by d, at least 2 rows). lambda = relative_regularization x the
// mean variance keeps the covariance invertible when descriptors are degenerate.
[[nodiscard]] Result<GaussianModel> FitGaussian(const Eigen::Ref<const RowMatrixXf>& data,
                                                double relative_regularization = 1e-3);

// Rebuilds the inverse Cholesky factor from mean and covariance (after loading a model).
[[nodiscard]] Status FinishGaussian(GaussianModel* model);

}  // namespace shapedb::engine
