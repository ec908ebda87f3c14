// Global baselines of §9.7.1: GHSD (one HSD at the centre of mass), D2 and Shells.
#include <cmath>

#include "engine/common/random.h"
#include "engine/common/stopwatch.h"
#include "engine/descriptors/gedt.h"
#include "engine/descriptors/global_descriptors.h"
#include "engine/descriptors/region_descriptors.h"
#include "engine/descriptors/sampling.h"
#include "shapedb/descriptors.h"

namespace shapedb {
namespace {

constexpr int kHistogramBins = engine::kGlobalHistogramBins;
constexpr double kHistogramRange = 2.0;  // bins cover [0, 2] after scaling to mean distance 0.5

void NormalizeL2(Eigen::VectorXf* v) {
  const float n = v->norm();
  if (n > 0) *v /= n;
}

}  // namespace

Result<GlobalDescriptors> DescribeGlobal(const Mesh& mesh, const GlobalDescriptorOptions& options) {
  if (options.surface_samples < 16 || options.d2_pairs < 16) {
    return Status::InvalidArgument("global descriptors need at least 16 samples and 16 pairs");
  }
  const engine::Stopwatch start;
  SHAPEDB_ASSIGN_OR_RETURN(const MeshStats stats, ComputeMeshStats(mesh));
  GlobalDescriptors g;
  const std::uint64_t seed = engine::DeriveSeed(options.seed ^ 0x67686264ull, engine::GeometryHash(mesh));

  // GHSD: a region centred at the centre of mass whose radius R covers the whole mesh.
  {
    const double voxel = stats.radius / engine::kShellCount;
    const int margin = static_cast<int>(std::ceil(4 * options.sigma_voxels)) + 2;
    const engine::GedtGrid grid = engine::ComputeGedt(mesh, voxel, options.sigma_voxels, margin);
    engine::RegionDescriptors rd;
    engine::DescribeRegions(grid, {(stats.center - grid.origin) / voxel}, {.sd = false, .hsd = true, .fsd = false},
                            &rd);
    g.ghsd = rd.hsd.row(0).transpose();
  }

  // D2 and Shells from one area-uniform sample, scaled so the mean distance to the centre is 0.5.
  const engine::SurfaceSamples samples = engine::SampleSurface(mesh, options.surface_samples, seed);
  const Eigen::Index n = samples.positions.rows();
  Eigen::VectorXd dist(n);
  for (Eigen::Index i = 0; i < n; ++i) dist[i] = (samples.positions.row(i).transpose() - stats.center).norm();
  const double mean = dist.mean();
  const double scale = mean > 0 ? 0.5 / mean : 1.0;
  const double per_bin = kHistogramBins / kHistogramRange;
  const auto bin = [&](double d) {
    return static_cast<Eigen::Index>(std::min<double>(kHistogramBins - 1, std::floor(d * scale * per_bin)));
  };
  g.shells = Eigen::VectorXf::Zero(kHistogramBins);
  for (Eigen::Index i = 0; i < n; ++i) g.shells[bin(dist[i])] += 1;
  g.d2 = Eigen::VectorXf::Zero(kHistogramBins);
  engine::Rng rng(seed + 1);
  for (int k = 0; k < options.d2_pairs; ++k) {
    const auto i = static_cast<Eigen::Index>(rng.UniformInt(0, n - 1)),
               j = static_cast<Eigen::Index>(rng.UniformInt(0, n - 1));
    g.d2[bin((samples.positions.row(i) - samples.positions.row(j)).norm())] += 1;
  }
  NormalizeL2(&g.ghsd);
  NormalizeL2(&g.d2);
  NormalizeL2(&g.shells);
  g.seconds = start.Seconds();
  return g;
}

}  // namespace shapedb
