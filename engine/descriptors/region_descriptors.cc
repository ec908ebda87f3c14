#include "engine/descriptors/region_descriptors.h"

#include <atomic>
#include <chrono>
#include <cmath>

#include <tbb/parallel_for.h>

namespace shapedb::engine {
namespace {

using Clock = std::chrono::steady_clock;

// Unit directions of the angular grid (x, y, z each), in the transform's sample order.
std::vector<float> Directions(const SphericalHarmonicTransform& sht) {
  const int n = 2 * sht.bandwidth();
  std::vector<float> d;
  d.reserve(static_cast<std::size_t>(3 * n * n));
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) {
      const double t = sht.theta(i), p = sht.phi(j);
      d.push_back(static_cast<float>(std::sin(t) * std::cos(p)));
      d.push_back(static_cast<float>(std::sin(t) * std::sin(p)));
      d.push_back(static_cast<float>(std::cos(t)));
    }
  }
  return d;
}

void AddSeconds(std::atomic<double>* total, Clock::time_point since) {
  const double s = std::chrono::duration<double>(Clock::now() - since).count();
  double cur = total->load();
  while (!total->compare_exchange_weak(cur, cur + s)) {
  }
}

}  // namespace

const SphericalHarmonicTransform& DefaultTransform() {
  static const SphericalHarmonicTransform sht(kBandwidth);
  return sht;
}

void DescribeRegions(const GedtGrid& grid, const std::vector<Eigen::Vector3d>& centers, DescriptorKinds kinds,
                     RegionDescriptors* out, RegionTiming* timing, const Eigen::Matrix3d& axes) {
  const SphericalHarmonicTransform& sht = DefaultTransform();
  static const std::vector<float> canonical = Directions(sht);
  std::vector<float> rotated;
  if (axes != Eigen::Matrix3d::Identity()) {
    rotated.resize(canonical.size());
    for (std::size_t i = 0; i < canonical.size(); i += 3) {
      const Eigen::Vector3d d = axes * Eigen::Vector3d(canonical[i], canonical[i + 1], canonical[i + 2]);
      for (int c = 0; c < 3; ++c) rotated[i + static_cast<std::size_t>(c)] = static_cast<float>(d[c]);
    }
  }
  const std::vector<float>& dirs = rotated.empty() ? canonical : rotated;
  const auto regions = static_cast<Eigen::Index>(centers.size());
  const int per_shell = sht.samples_per_function();
  const int coeffs = sht.coefficient_count();
  if (kinds.sd) out->sd.setZero(regions, kSdDim);
  if (kinds.hsd) out->hsd.setZero(regions, kHsdDim);
  if (kinds.fsd) out->fsd.setZero(regions, kFsdDim);
  std::atomic<double> sampling{0}, transform{0};
  constexpr Eigen::Index kChunk = 4;  // regions per batch of transforms
  tbb::parallel_for(tbb::blocked_range<Eigen::Index>(0, regions, kChunk), [&](const auto& range) {
    const Eigen::Index count = range.end() - range.begin();
    auto start = Clock::now();
    RowMatrixXf samples(count * kShellCount, per_shell);
    for (Eigen::Index r = 0; r < count; ++r) {
      const Eigen::Vector3d& c = centers[static_cast<std::size_t>(range.begin() + r)];
      for (int s = 0; s < kShellCount; ++s) {
        const double radius = s + 0.5;
        SampleSphere(grid, dirs.data(), per_shell, c, radius, samples.row(r * kShellCount + s).data());
      }
    }
    AddSeconds(&sampling, start);
    start = Clock::now();
    RowMatrixXf re, im;
    sht.Forward(samples, &re, &im);
    const RowMatrixXf amp = (re.array().square() + im.array().square()).sqrt().matrix();
    for (Eigen::Index r = 0; r < count; ++r) {
      const Eigen::Index row = range.begin() + r;
      // Amplitudes per (shell, l) and (shell, l, m), shells weighted by sqrt(area) ~ radius.
      Eigen::Matrix<float, kShellCount, kBandwidth> hsd;
      for (int s = 0; s < kShellCount; ++s) {
        const float weight = static_cast<float>(s) + 0.5f;
        const auto a = amp.row(r * kShellCount + s);
        for (int l = 0; l < kBandwidth; ++l) {
          double sum = static_cast<double>(a[PackedIndex(l, 0)]) * a[PackedIndex(l, 0)];
          for (int m = 1; m <= l; ++m) sum += 2.0 * a[PackedIndex(l, m)] * a[PackedIndex(l, m)];
          hsd(s, l) = weight * static_cast<float>(std::sqrt(sum));
        }
      }
      const float norm = hsd.norm();
      const float scale = norm > 0 ? 1.0f / norm : 0.0f;
      for (int s = 0; s < kShellCount; ++s) {
        const float weight = (static_cast<float>(s) + 0.5f) * scale;
        if (kinds.sd) out->sd(row, s) = hsd(s, 0) * scale;
        if (kinds.hsd) {
          for (int l = 0; l < kBandwidth; ++l) out->hsd(row, s * kBandwidth + l) = hsd(s, l) * scale;
        }
        if (kinds.fsd) {
          const auto a = amp.row(r * kShellCount + s);
          for (int l = 0; l < kBandwidth; ++l) {
            for (int m = 0; m <= l; ++m) {
              // Each m > 0 entry stands for +m and -m, so the entries of a degree have the
              // HSD value as their norm.
              out->fsd(row, s * coeffs + PackedIndex(l, m)) =
                  weight * a[PackedIndex(l, m)] * (m == 0 ? 1.0f : std::numbers::sqrt2_v<float>);
            }
          }
        }
      }
    }
    AddSeconds(&transform, start);
  });
  if (timing) {
    timing->sampling += sampling.load();
    timing->transform += transform.load();
  }
}

}  // namespace shapedb::engine
