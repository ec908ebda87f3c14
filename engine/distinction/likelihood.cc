#include "engine/distinction/likelihood.h"

#include <Eigen/Cholesky>

namespace shapedb::engine {

Eigen::VectorXd GaussianModel::LogLikelihood(const Eigen::Ref<const RowMatrixXf>& x) const {
  const Eigen::MatrixXd centered = (x.cast<double>().rowwise() - mean.transpose()).transpose();  // d by rows
  return -0.5 * (inverse_chol * centered).colwise().squaredNorm().transpose();
}

Status FinishGaussian(GaussianModel* m) {
  Eigen::LLT<Eigen::MatrixXd> llt(m->covariance);
  if (llt.info() != Eigen::Success) return Status::InvalidArgument("likelihood covariance is not positive definite");
  const Eigen::Index d = m->covariance.rows();
  m->inverse_chol = llt.matrixL().solve(Eigen::MatrixXd::Identity(d, d));
  return Status::OK();
}

Result<GaussianModel> FitGaussian(const Eigen::Ref<const RowMatrixXf>& data, double relative_regularization) {
  const Eigen::Index n = data.rows(), d = data.cols();
  if (n < 2 || d < 1) return Status::InvalidArgument("a Gaussian needs at least 2 samples");
  GaussianModel m;
  const Eigen::MatrixXd x = data.cast<double>();
  m.mean = x.colwise().mean().transpose();
  const Eigen::MatrixXd centered = x.rowwise() - m.mean.transpose();
  m.covariance = (centered.transpose() * centered) / static_cast<double>(n - 1);
  const double mean_variance = m.covariance.trace() / static_cast<double>(d);
  m.regularization = relative_regularization * (mean_variance > 0 ? mean_variance : 1.0);
  m.covariance.diagonal().array() += m.regularization;
  SHAPEDB_RETURN_IF_ERROR(FinishGaussian(&m));
  return m;
}

}  // namespace shapedb::engine
