#include "engine/descriptors/pca.h"

#include <algorithm>
#include <cmath>

#include <tbb/parallel_for.h>
#include <Eigen/Dense>
#include <vector>

#include "engine/common/random.h"

namespace shapedb::engine {

namespace {

// x * m with the rows of x split into blocks computed in parallel.
Eigen::MatrixXf MultiplyRowBlocks(const Eigen::MatrixXf& x, const Eigen::MatrixXf& m) {
  Eigen::MatrixXf out(x.rows(), m.cols());
  constexpr Eigen::Index kBlock = 1024;
  tbb::parallel_for(Eigen::Index{0}, (x.rows() + kBlock - 1) / kBlock, [&](Eigen::Index b) {
    const Eigen::Index start = b * kBlock, rows = std::min(kBlock, x.rows() - start);
    out.middleRows(start, rows).noalias() = x.middleRows(start, rows) * m;
  });
  return out;
}

// x^T * m as a sum over row blocks of x, computed in parallel.
Eigen::MatrixXf MultiplyTransposedRowBlocks(const Eigen::MatrixXf& x, const Eigen::MatrixXf& m) {
  constexpr Eigen::Index kBlock = 1024;
  const Eigen::Index blocks = (x.rows() + kBlock - 1) / kBlock;
  std::vector<Eigen::MatrixXf> parts(static_cast<std::size_t>(blocks));
  tbb::parallel_for(Eigen::Index{0}, blocks, [&](Eigen::Index b) {
    const Eigen::Index start = b * kBlock, rows = std::min(kBlock, x.rows() - start);
    parts[static_cast<std::size_t>(b)].noalias() = x.middleRows(start, rows).transpose() * m.middleRows(start, rows);
  });
  Eigen::MatrixXf out = Eigen::MatrixXf::Zero(x.cols(), m.cols());
  for (const Eigen::MatrixXf& p : parts) out += p;  // fixed order: deterministic
  return out;
}

// Orthonormal columns spanning those of y (CholeskyQR2, Householder if y is rank-deficient).
void Orthonormalize(Eigen::MatrixXf* y) {
  for (int pass = 0; pass < 2; ++pass) {
    const Eigen::MatrixXd yd = y->cast<double>();
    const Eigen::MatrixXd gram = yd.transpose() * yd;
    Eigen::LLT<Eigen::MatrixXd> llt(gram);
    if (llt.info() != Eigen::Success) {
      const Eigen::Index n = y->rows(), l = y->cols();
      *y = (Eigen::HouseholderQR<Eigen::MatrixXd>(yd).householderQ() * Eigen::MatrixXd::Identity(n, l)).cast<float>();
      return;
    }
    // y R^{-1} with gram = R^T R, R = L^T.
    *y = llt.matrixU().solve<Eigen::OnTheRight>(yd).cast<float>();
  }
}

}  // namespace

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

  Eigen::MatrixXd basis;   // d by k, columns orthonormal
  Eigen::VectorXd values;  // k
  if (d <= options.exact_max_dim) {
    Eigen::MatrixXd cov = Eigen::MatrixXd::Zero(d, d);
    cov.selfadjointView<Eigen::Lower>().rankUpdate(centered.transpose(), 1.0 / static_cast<double>(n - 1));
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(cov.selfadjointView<Eigen::Lower>());
    if (eig.info() != Eigen::Success) return Status::Internal("PCA eigensolver did not converge");
    basis = eig.eigenvectors().rightCols(k).rowwise().reverse();
    values = eig.eigenvalues().tail(k).reverse();
  } else {
    // Randomized range finder in float (the directions need far less precision than the
    // mean), with GEMMs split over row blocks so that both cores work, and CholeskyQR2 to
    // orthonormalize: two Cholesky passes are as stable as Householder for these
    // well-conditioned n x l blocks and run at GEMM speed.
    const Eigen::Index l = std::min<Eigen::Index>(k + options.oversampling, std::min(n, d));
    const Eigen::MatrixXf x = centered.cast<float>();
    Rng rng(options.seed);
    Eigen::MatrixXf omega(d, l);
    for (Eigen::Index j = 0; j < l; ++j) {
      for (Eigen::Index i = 0; i < d; ++i) omega(i, j) = static_cast<float>(rng.Normal());
    }
    Eigen::MatrixXf q = MultiplyRowBlocks(x, omega);
    Orthonormalize(&q);
    for (int it = 0; it < options.power_iterations; ++it) {
      Eigen::MatrixXf z = MultiplyTransposedRowBlocks(x, q);  // d by l
      Orthonormalize(&z);
      q = MultiplyRowBlocks(x, z);
      Orthonormalize(&q);
    }
    // B = Q^T X is l by d; its right singular vectors are the principal directions.
    const Eigen::MatrixXd b = MultiplyTransposedRowBlocks(x, q).transpose().cast<double>();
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
