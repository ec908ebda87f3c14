#include "engine/descriptors/spherical_harmonics.h"

#include <cmath>
#include <numbers>

#include <gtest/gtest.h>

#include "engine/common/random.h"

namespace shapedb::engine {
namespace {

constexpr int kB = 16;

RowMatrixXf Sample(const SphericalHarmonicTransform& sht, const std::function<double(double, double)>& f) {
  RowMatrixXf s(1, sht.samples_per_function());
  for (int i = 0; i < 2 * kB; ++i) {
    for (int j = 0; j < 2 * kB; ++j) s(0, i * 2 * kB + j) = static_cast<float>(f(sht.theta(i), sht.phi(j)));
  }
  return s;
}

TEST(SphericalHarmonicsTest, RecoversEverySingleHarmonic) {
  const SphericalHarmonicTransform sht(kB);
  for (int l = 0; l < kB; ++l) {
    for (int m = 0; m <= l; ++m) {
      for (int part = 0; part < (m == 0 ? 1 : 2); ++part) {
        // f = P_lm(cos t) cos(m p) (or sin): a_lm = 1 for m = 0, 1/2 (or -i/2) for m > 0.
        const RowMatrixXf s = Sample(sht, [&](double t, double p) {
          return SphericalHarmonicTransform::NormalizedLegendre(l, m, std::cos(t)) *
                 (part == 0 ? std::cos(m * p) : std::sin(m * p));
        });
        RowMatrixXf re, im;
        sht.Forward(s, &re, &im);
        for (int l2 = 0; l2 < kB; ++l2) {
          for (int m2 = 0; m2 <= l2; ++m2) {
            const int k = PackedIndex(l2, m2);
            double want_re = 0, want_im = 0;
            if (l2 == l && m2 == m) {
              if (m == 0)
                want_re = 1;
              else if (part == 0)
                want_re = 0.5;
              else
                want_im = -0.5;
            }
            ASSERT_NEAR(re(0, k), want_re, 2e-5)
                << "l=" << l << " m=" << m << " part " << part << " at l2=" << l2 << " m2=" << m2;
            ASSERT_NEAR(im(0, k), want_im, 2e-5)
                << "l=" << l << " m=" << m << " part " << part << " at l2=" << l2 << " m2=" << m2;
          }
        }
      }
    }
  }
}

TEST(SphericalHarmonicsTest, RandomBandLimitedFunctionRoundTrips) {
  const SphericalHarmonicTransform sht(kB);
  Rng rng(4);
  std::vector<double> cr(136), ci(136);
  for (int l = 0; l < kB; ++l) {
    for (int m = 0; m <= l; ++m) {
      cr[static_cast<std::size_t>(PackedIndex(l, m))] = rng.Normal();
      ci[static_cast<std::size_t>(PackedIndex(l, m))] = m == 0 ? 0 : rng.Normal();
    }
  }
  // f = sum a_l0 Y_l0 + sum_{m>0} 2 Re(a_lm Y_lm), which is real with coefficients a_lm.
  const RowMatrixXf s = Sample(sht, [&](double t, double p) {
    double v = 0;
    for (int l = 0; l < kB; ++l) {
      for (int m = 0; m <= l; ++m) {
        const double y = SphericalHarmonicTransform::NormalizedLegendre(l, m, std::cos(t));
        const std::size_t k = static_cast<std::size_t>(PackedIndex(l, m));
        v += m == 0 ? cr[k] * y : 2 * y * (cr[k] * std::cos(m * p) - ci[k] * std::sin(m * p));
      }
    }
    return v;
  });
  RowMatrixXf re, im;
  sht.Forward(s, &re, &im);
  for (int k = 0; k < 136; ++k) {
    EXPECT_NEAR(re(0, k), cr[static_cast<std::size_t>(k)], 1e-3);
    EXPECT_NEAR(im(0, k), ci[static_cast<std::size_t>(k)], 1e-3);
  }
}

TEST(SphericalHarmonicsTest, LegendreIsOrthonormalOnTheSphere) {
  // Integrate |Y_lm|^2 over the sphere with a fine midpoint rule in theta.
  for (int l : {0, 3, 15}) {
    for (int m : {0, l / 2, l}) {
      const int n = 20000;
      double sum = 0;
      for (int i = 0; i < n; ++i) {
        const double t = std::numbers::pi * (i + 0.5) / n;
        const double y = SphericalHarmonicTransform::NormalizedLegendre(l, m, std::cos(t));
        sum += y * y * std::sin(t) * std::numbers::pi / n;
      }
      EXPECT_NEAR(sum * 2 * std::numbers::pi, 1.0, 1e-6) << l << " " << m;  // |e^{i m phi}| = 1
    }
  }
}

}  // namespace
}  // namespace shapedb::engine
