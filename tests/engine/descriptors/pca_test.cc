#include "engine/descriptors/pca.h"

#include <gtest/gtest.h>
#include <Eigen/QR>

#include "engine/common/random.h"

namespace shapedb::engine {
namespace {

// n samples in d dimensions with variance concentrated in r known directions.
RowMatrixXf LowRankData(int n, int d, int r, std::uint64_t seed, RowMatrixXf* directions) {
  Rng rng(seed);
  Eigen::MatrixXd basis(d, r);
  for (int j = 0; j < r; ++j) {
    for (int i = 0; i < d; ++i) basis(i, j) = rng.Normal();
  }
  const Eigen::MatrixXd q =
      Eigen::HouseholderQR<Eigen::MatrixXd>(basis).householderQ() * Eigen::MatrixXd::Identity(d, r);
  *directions = q.transpose().cast<float>();
  // Coefficients made exactly uncorrelated in the sample (centred, orthogonal columns), so
  // the sample covariance has the true directions as eigenvectors, up to the small noise.
  Eigen::MatrixXd coef(n, r);
  for (int s = 0; s < n; ++s) {
    for (int j = 0; j < r; ++j) coef(s, j) = rng.Normal();
  }
  coef.rowwise() -= coef.colwise().mean();
  const Eigen::MatrixXd cq =
      Eigen::HouseholderQR<Eigen::MatrixXd>(coef).householderQ() * Eigen::MatrixXd::Identity(n, r);
  RowMatrixXf x(n, d);
  for (int s = 0; s < n; ++s) {
    Eigen::VectorXd v = Eigen::VectorXd::Constant(d, 0.3);  // a mean offset
    for (int j = 0; j < r; ++j) v += q.col(j) * cq(s, j) * std::sqrt(n - 1.0) * (10.0 / (j + 1));
    for (int i = 0; i < d; ++i) v[i] += 0.01 * rng.Normal();
    x.row(s) = v.cast<float>().transpose();
  }
  return x;
}

void ExpectRecoversStructure(int d, int n) {
  RowMatrixXf truth;
  const RowMatrixXf x = LowRankData(n, d, 5, 3, &truth);
  PcaOptions o;
  o.components = 5;
  Result<PcaModel> m = FitPca(x, o);
  ASSERT_TRUE(m.ok()) << m.status().ToString();
  EXPECT_EQ(m->input_dim(), d);
  EXPECT_EQ(m->output_dim(), 5);
  // Orthonormal components, decreasing variances, aligned with the true directions.
  const Eigen::MatrixXf gram = m->components * m->components.transpose();
  EXPECT_LT((gram - Eigen::MatrixXf::Identity(5, 5)).cwiseAbs().maxCoeff(), 1e-4);
  for (int j = 0; j + 1 < 5; ++j) EXPECT_GT(m->variances[j], m->variances[j + 1]);
  for (int j = 0; j < 5; ++j) EXPECT_NEAR(std::abs(m->components.row(j).dot(truth.row(j))), 1.0, 1e-3) << j;
  EXPECT_NEAR(m->mean.mean(), 0.3, 0.2);
  // Reconstruction error is the noise level.
  const RowMatrixXf back = m->Reconstruct(m->Project(x));
  EXPECT_LT((back - x).rowwise().norm().mean(), 0.02 * std::sqrt(static_cast<double>(d)));
  EXPECT_GT(m->variances.sum() / m->total_variance, 0.99);
}

TEST(PcaTest, ExactMethodRecoversLowRankStructure) { ExpectRecoversStructure(64, 400); }

TEST(PcaTest, RandomizedMethodRecoversLowRankStructure) { ExpectRecoversStructure(1500, 300); }

TEST(PcaTest, RandomizedAgreesWithExactOnTheSameData) {
  RowMatrixXf truth;
  const RowMatrixXf x = LowRankData(500, 200, 8, 9, &truth);
  PcaOptions exact;
  exact.components = 8;
  PcaOptions randomized = exact;
  randomized.exact_max_dim = 10;  // force the randomized path
  const PcaModel a = FitPca(x, exact).value(), b = FitPca(x, randomized).value();
  for (int j = 0; j < 8; ++j) {
    EXPECT_NEAR(a.variances[j], b.variances[j], 1e-3 * a.variances[0]);
    EXPECT_NEAR(std::abs(a.components.row(j).dot(b.components.row(j))), 1.0, 1e-3);
  }
}

TEST(PcaTest, BadArgumentsAreRefused) {
  RowMatrixXf x = RowMatrixXf::Random(10, 4);
  PcaOptions o;
  o.components = 5;
  EXPECT_TRUE(FitPca(x, o).status().IsInvalidArgument());
  o.components = 0;
  EXPECT_TRUE(FitPca(x, o).status().IsInvalidArgument());
  EXPECT_TRUE(FitPca(RowMatrixXf::Random(1, 4), PcaOptions{.components = 1}).status().IsInvalidArgument());
  EXPECT_EQ(DefaultPcaComponents(512), 51);
  EXPECT_EQ(DefaultPcaComponents(4352), 435);
  EXPECT_EQ(DefaultPcaComponents(32), 3);
}

}  // namespace
}  // namespace shapedb::engine
