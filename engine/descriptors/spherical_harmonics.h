// Spherical-harmonic transform of functions sampled on a 2B x 2B equiangular grid
// (Driscoll & Healy 1994): theta_i = pi (2i + 1) / (4B), phi_j = 2 pi j / (2B). Exact, up to
// rounding, for functions band-limited to degree < B: quadrature weights are solved so that
// sum_i w_i p(cos theta_i) = integral of p over [-1, 1] for every polynomial of degree < 2B.
#pragma once

#include <complex>
#include <vector>

#include <Eigen/Core>

namespace shapedb::engine {

using RowMatrixXf = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using RowMatrixXd = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// Index of coefficient (l, m), 0 <= m <= l < B, in the packed order l(l+1)/2 + m.
constexpr int PackedIndex(int l, int m) { return l * (l + 1) / 2 + m; }

class SphericalHarmonicTransform {
 public:
  explicit SphericalHarmonicTransform(int bandwidth);

  [[nodiscard]] int bandwidth() const { return b_; }
  [[nodiscard]] int samples_per_function() const { return 4 * b_ * b_; }
  [[nodiscard]] int coefficient_count() const { return b_ * (b_ + 1) / 2; }
  [[nodiscard]] double theta(int i) const;
  [[nodiscard]] double phi(int j) const;

  // Orthonormal Y_lm(theta, phi) = N_lm P_lm(cos theta) e^{i m phi} (no Condon-Shortley phase).
  [[nodiscard]] static double NormalizedLegendre(int l, int m, double x);

  // Transforms many real functions at once. samples: #functions by 4B^2, row f holding
  // function f at (theta_i, phi_j) in position i * 2B + j. Writes #functions by B(B+1)/2
  // matrices of the real and imaginary parts of a_lm = integral f conj(Y_lm), m >= 0 (for a
  // real function a_{l,-m} = (-1)^m conj(a_lm) carries nothing more).
  void Forward(const Eigen::Ref<const RowMatrixXf>& samples, RowMatrixXf* re, RowMatrixXf* im) const;

 private:
  int b_;
  RowMatrixXf dft_;                    // 2B by 2B: columns cos(m phi_j) for m < B, then -sin(m phi_j)
  std::vector<RowMatrixXf> legendre_;  // per m: 2B rings by (B - m) degrees, weights folded in
};

}  // namespace shapedb::engine
