#include "engine/descriptors/gedt.h"

#include <algorithm>
#include <atomic>

#include <tbb/parallel_for.h>

#include "engine/common/stopwatch.h"
#include "engine/descriptors/edt.h"

namespace shapedb::engine {

float GedtGrid::SampleEdge(int ix, int iy, int iz, float tx, float ty, float tz) const {
  const float c00 = At(ix, iy, iz) + tx * (At(ix + 1, iy, iz) - At(ix, iy, iz));
  const float c10 = At(ix, iy + 1, iz) + tx * (At(ix + 1, iy + 1, iz) - At(ix, iy + 1, iz));
  const float c01 = At(ix, iy, iz + 1) + tx * (At(ix + 1, iy, iz + 1) - At(ix, iy, iz + 1));
  const float c11 = At(ix, iy + 1, iz + 1) + tx * (At(ix + 1, iy + 1, iz + 1) - At(ix, iy + 1, iz + 1));
  const float c0 = c00 + ty * (c10 - c00), c1 = c01 + ty * (c11 - c01);
  return c0 + tz * (c1 - c0);
}

#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__)) && !defined(__SANITIZE_THREAD__)
#define SHAPEDB_TARGET_CLONES __attribute__((target_clones("arch=haswell", "default")))
#else
#define SHAPEDB_TARGET_CLONES
#endif

SHAPEDB_TARGET_CLONES
void SampleSphere(const GedtGrid& grid, const float* dirs, int count, const Eigen::Vector3d& center, double radius,
                  float* out) {
  const double cx = center.x(), cy = center.y(), cz = center.z();
  for (int k = 0; k < count; ++k) {
    out[k] = grid.Sample(cx + radius * dirs[3 * k], cy + radius * dirs[3 * k + 1], cz + radius * dirs[3 * k + 2]);
  }
}

GedtGrid ComputeGedt(const Mesh& mesh, double voxel, double sigma_voxels, int margin, GedtTiming* timing) {
  Stopwatch start;
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(HUGE_VAL), hi = Eigen::Vector3d::Constant(-HUGE_VAL);
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f) {
    for (int k = 0; k < 3; ++k) {
      lo = lo.cwiseMin(mesh.V.row(mesh.F(f, k)).transpose());
      hi = hi.cwiseMax(mesh.V.row(mesh.F(f, k)).transpose());
    }
  }
  GedtGrid g;
  g.voxel = voxel;
  g.origin = lo - Eigen::Vector3d::Constant(margin * voxel);
  const Eigen::Vector3d extent = (hi - lo) / voxel;
  g.nx = static_cast<int>(std::ceil(extent.x())) + 2 * margin + 1;
  g.ny = static_cast<int>(std::ceil(extent.y())) + 2 * margin + 1;
  g.nz = static_cast<int>(std::ceil(extent.z())) + 2 * margin + 1;
  const std::size_t sx = static_cast<std::size_t>(g.nx), sxy = sx * static_cast<std::size_t>(g.ny);
  g.values.assign(sxy * static_cast<std::size_t>(g.nz), kEdtInfinity);

  // Rasterize: each triangle is covered by a barycentric lattice fine enough that
  // neighbouring lattice points are at most half a voxel apart. Triangles run in parallel;
  // they only ever store the same 0, through atomic_ref so that the overlap is no data race.
  const auto mark = [&](const Eigen::Vector3d& p) {
    const Eigen::Vector3d u = (p - g.origin) / voxel;
    const auto x = static_cast<std::size_t>(std::lround(u.x())), y = static_cast<std::size_t>(std::lround(u.y())),
               z = static_cast<std::size_t>(std::lround(u.z()));
    std::atomic_ref<float>(g.values[z * sxy + y * sx + x]).store(0.0f, std::memory_order_relaxed);
  };
  tbb::parallel_for(tbb::blocked_range<Eigen::Index>(0, mesh.F.rows(), 256), [&](const auto& range) {
    for (Eigen::Index f = range.begin(); f != range.end(); ++f) {
      const Eigen::Vector3d a = mesh.V.row(mesh.F(f, 0)), b = mesh.V.row(mesh.F(f, 1)), c = mesh.V.row(mesh.F(f, 2));
      const double longest = std::max({(b - a).norm(), (c - a).norm(), (c - b).norm()}) / voxel;
      // A triangle lies inside the grid, so its longest edge is below the grid diagonal.
      const int steps = std::clamp(static_cast<int>(std::ceil(std::min(2 * longest, 1e6))), 1, 1000000);
      const Eigen::Vector3d du = (b - a) / steps, dv = (c - a) / steps;
      for (int i = 0; i <= steps; ++i) {
        const Eigen::Vector3d row = a + static_cast<double>(i) * du;
        const int last = steps - i;
        for (int j = 0; j <= last; ++j) mark(row + static_cast<double>(j) * dv);
      }
    }
  });
  if (timing) timing->rasterize += start.Restart();

  // Beyond 6 sigma the Gaussian is below 1e-7 of its peak: the distance transform need not
  // be computed there, and an exact zero is stored.
  const auto cutoff = static_cast<float>(36.0 * sigma_voxels * sigma_voxels);
  SquaredDistance3D(g.values, sx, static_cast<std::size_t>(g.ny), static_cast<std::size_t>(g.nz), cutoff);
  if (timing) timing->edt += start.Restart();

  const auto inv = static_cast<float>(-1.0 / (2.0 * sigma_voxels * sigma_voxels));
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, g.values.size(), 1 << 16), [&](const auto& r) {
    for (std::size_t i = r.begin(); i != r.end(); ++i) {
      const float d2 = g.values[i];
      g.values[i] = d2 < cutoff ? std::exp(d2 * inv) : 0.0f;
    }
  });
  if (timing) timing->gaussian += start.Restart();
  return g;
}

}  // namespace shapedb::engine
