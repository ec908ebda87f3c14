#include "engine/descriptors/spherical_harmonics.h"

#include <cmath>
#include <numbers>

#include <Eigen/Dense>

namespace shapedb::engine {

SphericalHarmonicTransform::SphericalHarmonicTransform(int bandwidth) : b_(bandwidth) {
  const int n = 2 * b_;
  // Quadrature weights: sum_i w_i P_l(cos theta_i) = integral_{-1}^{1} P_l = 2 delta_l0, l < 2B.
  Eigen::MatrixXd system(n, n);
  Eigen::VectorXd rhs = Eigen::VectorXd::Zero(n);
  rhs[0] = 2.0;
  for (int l = 0; l < n; ++l) {
    for (int i = 0; i < n; ++i) {
      const double x = std::cos(theta(i));
      // Legendre P_l by the three-term recurrence.
      double p0 = 1, p1 = x;
      double p = l == 0 ? p0 : p1;
      for (int k = 2; k <= l; ++k) {
        p = ((2 * k - 1) * x * p1 - (k - 1) * p0) / k;
        p0 = p1;
        p1 = p;
      }
      system(l, i) = p;
    }
  }
  const Eigen::VectorXd w = system.colPivHouseholderQr().solve(rhs);

  dft_.resize(n, n);
  for (int j = 0; j < n; ++j) {
    for (int m = 0; m < b_; ++m) {
      dft_(j, m) = static_cast<float>(std::cos(m * phi(j)));
      dft_(j, b_ + m) = static_cast<float>(-std::sin(m * phi(j)));
    }
  }
  const double dphi = 2 * std::numbers::pi / n;
  legendre_.resize(static_cast<std::size_t>(b_));
  for (int m = 0; m < b_; ++m) {
    RowMatrixXf& t = legendre_[static_cast<std::size_t>(m)];
    t.resize(n, b_ - m);
    for (int i = 0; i < n; ++i) {
      for (int l = m; l < b_; ++l) {
        t(i, l - m) = static_cast<float>(w[i] * dphi * NormalizedLegendre(l, m, std::cos(theta(i))));
      }
    }
  }
}

double SphericalHarmonicTransform::theta(int i) const { return std::numbers::pi * (2 * i + 1) / (4.0 * b_); }
double SphericalHarmonicTransform::phi(int j) const { return 2 * std::numbers::pi * j / (2.0 * b_); }

double SphericalHarmonicTransform::NormalizedLegendre(int l, int m, double x) {
  // Unnormalized P_mm = (2m-1)!! (1-x^2)^{m/2}, then upward in l; exact enough for l < 32.
  double pmm = 1;
  const double s = std::sqrt(std::max(0.0, 1 - x * x));
  for (int k = 1; k <= m; ++k) pmm *= (2 * k - 1) * s;
  double p = pmm;
  if (l > m) {
    double prev = pmm, cur = x * (2 * m + 1) * pmm;
    for (int k = m + 2; k <= l; ++k) {
      const double next = ((2 * k - 1) * x * cur - (k + m - 1) * prev) / (k - m);
      prev = cur;
      cur = next;
    }
    p = cur;
  }
  // N_lm = sqrt((2l+1)/(4 pi) (l-m)!/(l+m)!)
  double ratio = 1;
  for (int k = l - m + 1; k <= l + m; ++k) ratio /= k;
  return std::sqrt((2 * l + 1) / (4 * std::numbers::pi) * ratio) * p;
}

void SphericalHarmonicTransform::Forward(const Eigen::Ref<const RowMatrixXf>& samples, RowMatrixXf* re,
                                         RowMatrixXf* im) const {
  const int n = 2 * b_;
  const Eigen::Index functions = samples.rows();
  // 1. DFT along phi for every ring of every function: one GEMM over (functions * rings) rows.
  const Eigen::Map<const RowMatrixXf> rings(samples.data(), functions * n, n);
  const RowMatrixXf spectrum = rings * dft_;  // (functions * 2B) by 2B: Re F_m, then Im F_m
  // 2. Legendre sums per order m: a_lm = sum_i T_m(i, l) F_i(m).
  re->setZero(functions, coefficient_count());
  im->setZero(functions, coefficient_count());
  RowMatrixXf fr(functions, n), fi(functions, n);
  for (int m = 0; m < b_; ++m) {
    for (Eigen::Index f = 0; f < functions; ++f) {
      for (int i = 0; i < n; ++i) {
        fr(f, i) = spectrum(f * n + i, m);
        fi(f, i) = spectrum(f * n + i, b_ + m);
      }
    }
    const RowMatrixXf& t = legendre_[static_cast<std::size_t>(m)];
    const RowMatrixXf ar = fr * t, ai = fi * t;  // functions by (B - m)
    for (int l = m; l < b_; ++l) {
      re->col(PackedIndex(l, m)) = ar.col(l - m);
      im->col(PackedIndex(l, m)) = ai.col(l - m);
    }
  }
}

}  // namespace shapedb::engine
