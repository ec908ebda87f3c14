#include "engine/descriptors/pca.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Dense>

#include "engine/common/random.h"

namespace shapedb::engine {

RowMatrixXf PcaModel::Project(const Eigen::Ref<const RowMatrixXf>& x) const {
  return (x.rowwise() - mean.transpose()) * components.transpose();
}

RowMatrixXf PcaModel::Reconstruct(const Eigen::Ref<const RowMatrixXf>& y) const {
  return (y * components).rowwise() + mean.transpose();
}

int DefaultPcaComponents(int d) { return std::max(2, static_cast<int>(std::lround(d / 10.0))); }

Result<PcaModel> FitPca(const Eigen::Ref<const RowMatrixXf>& data, const PcaOptions& options) {
  const Eigen::Index n = data.rows(), d = data.cols();
  const int k = options.components;
  if (n < 2 || d < 1) return Status::InvalidArgument("PCA needs at least 2 samples");
  if (k < 1 || k > std::min<Eigen::Index>(n, d)) {
    return Status::InvalidArgument("PCA components " + std::to_string(k) + " not in [1, " +
                                   std::to_string(std::min<Eigen::Index>(n, d)) + "]");
  }
  PcaModel model;
  // Accumulate in double: descriptors are floats, but sums over 1e5 rows are not.
  const Eigen::VectorXd mean = data.cast<double>().colwise().mean().transpose();
  model.mean = mean.cast<float>();
  const Eigen::MatrixXd centered = data.cast<double>().rowwise() - mean.transpose();
  model.total_variance = centered.squaredNorm() / static_cast<double>(n - 1);

  Eigen::MatrixXd basis;    // d by k, columns orthonormal
  Eigen::VectorXd values;   // k
  if (d <= options.exact_max_dim) {
    Eigen::MatrixXd cov = Eigen::MatrixXd::Zero(d, d);
    cov.selfadjointView<Eigen::Lower>().rankUpdate(centered.transpose(), 1.0 / static_cast<double>(n - 1));
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(cov.selfadjointView<Eigen::Lower>());
    if (eig.info() != Eigen::Success) return Status::Internal("PCA eigensolver did not converge");
    basis = eig.eigenvectors().rightCols(k).rowwise().reverse();
    values = eig.eigenvalues().tail(k).reverse();
  } else {
    const Eigen::Index l = std::min<Eigen::Index>(k + options.oversampling, std::min(n, d));
    Rng rng(options.seed);
    Eigen::MatrixXd omega(d, l);
    for (Eigen::Index j = 0; j < l; ++j) {
      for (Eigen::Index i = 0; i < d; ++i) omega(i, j) = rng.Normal();
    }
    // Q spans the dominant range of the centred data (n by l); power iterations with
    // re-orthonormalization make it accurate when the spectrum decays slowly.
    Eigen::MatrixXd q = Eigen::HouseholderQR<Eigen::MatrixXd>(centered * omega).householderQ() * Eigen::MatrixXd::Identity(n, l);
    for (int it = 0; it < options.power_iterations; ++it) {
      const Eigen::MatrixXd z = Eigen::HouseholderQR<Eigen::MatrixXd>(centered.transpose() * q).householderQ() *
                                Eigen::MatrixXd::Identity(d, l);
      q = Eigen::HouseholderQR<Eigen::MatrixXd>(centered * z).householderQ() * Eigen::MatrixXd::Identity(n, l);
    }
    // B = Q^T X is l by d; its right singular vectors are the principal directions.
    const Eigen::MatrixXd b = q.transpose() * centered;
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(b * b.transpose());
    if (eig.info() != Eigen::Success) return Status::Internal("PCA eigensolver did not converge");
    const Eigen::MatrixXd u = eig.eigenvectors().rightCols(k).rowwise().reverse();
    const Eigen::VectorXd s2 = eig.eigenvalues().tail(k).reverse().cwiseMax(0.0);
    basis = b.transpose() * u;
    for (int j = 0; j < k; ++j) {
      const double norm = basis.col(j).norm();
      if (norm > 0) basis.col(j) /= norm;
    }
    values = s2 / static_cast<double>(n - 1);
  }
  // A deterministic sign per component: its largest entry positive.
  for (int j = 0; j < k; ++j) {
    Eigen::Index big = 0;
    basis.col(j).cwiseAbs().maxCoeff(&big);
    if (basis(big, j) < 0) basis.col(j) = -basis.col(j);
  }
  model.components = basis.transpose().cast<float>();
  model.variances = values.cast<float>();
  return model;
}

}  // namespace shapedb::engine
