// The Gaussian Euclidean Distance Transform of a surface (Kazhdan et al. 2003): a voxel grid
// holding exp(-d^2 / (2 sigma^2)), d the distance from the voxel centre to the rasterized
// surface, so 1 on the surface, falling off smoothly away from it.
#pragma once

#include <cmath>
#include <vector>

#include "shapedb/mesh.h"

namespace shapedb::engine {

struct GedtGrid {
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();  // world position of the centre of voxel (0, 0, 0)
  double voxel = 1;                                  // voxel edge length in world units
  int nx = 0, ny = 0, nz = 0;                        // grid size; x varies fastest in `values`
  std::vector<float> values;

  // Trilinear interpolation at voxel coordinates (x, y, z); 0 outside the grid, where the
  // margin guarantees the function has fallen to nothing.
  [[nodiscard]] [[gnu::always_inline]] inline float Sample(double x, double y, double z) const {
    // floor by truncation and correction: std::floor is a library call without SSE4.1.
    // Far-off coordinates are clamped first so the conversion cannot overflow.
    const auto floor_int = [](double v) {
      v = v < -1e6 ? -1e6 : (v > 1e6 ? 1e6 : v);
      const int i = static_cast<int>(v);
      return v < i ? i - 1 : i;
    };
    const int ix = floor_int(x), iy = floor_int(y), iz = floor_int(z);
    const auto tx = static_cast<float>(x - ix), ty = static_cast<float>(y - iy), tz = static_cast<float>(z - iz);
    if (ix >= 0 && iy >= 0 && iz >= 0 && ix + 1 < nx && iy + 1 < ny && iz + 1 < nz) {
      const std::size_t sx = 1, sy = static_cast<std::size_t>(nx), sz = sy * static_cast<std::size_t>(ny);
      const float* p = values.data() + static_cast<std::size_t>(iz) * sz + static_cast<std::size_t>(iy) * sy +
                       static_cast<std::size_t>(ix);
      const float c00 = p[0] + tx * (p[sx] - p[0]);
      const float c10 = p[sy] + tx * (p[sy + sx] - p[sy]);
      const float c01 = p[sz] + tx * (p[sz + sx] - p[sz]);
      const float c11 = p[sz + sy] + tx * (p[sz + sy + sx] - p[sz + sy]);
      const float c0 = c00 + ty * (c10 - c00), c1 = c01 + ty * (c11 - c01);
      return c0 + tz * (c1 - c0);
    }
    return SampleEdge(ix, iy, iz, tx, ty, tz);
  }
  [[nodiscard]] float At(int x, int y, int z) const {
    if (x < 0 || y < 0 || z < 0 || x >= nx || y >= ny || z >= nz) return 0.0f;
    return values[(static_cast<std::size_t>(z) * static_cast<std::size_t>(ny) + static_cast<std::size_t>(y)) *
                      static_cast<std::size_t>(nx) +
                  static_cast<std::size_t>(x)];
  }

 private:
  [[nodiscard]] float SampleEdge(int ix, int iy, int iz, float tx, float ty, float tz) const;
};

// out[k] = grid.Sample(center + radius * direction k) for the count unit directions in
// dirs (x, y, z per direction, voxel coordinates). The innermost loop of the descriptors:
// compiled twice and picked at run time, for AVX2 + FMA CPUs and for any x86-64.
void SampleSphere(const GedtGrid& grid, const float* dirs, int count, const Eigen::Vector3d& center, double radius,
                  float* out);

// Time spent in each stage, in seconds, accumulated by the callers that want it.
struct GedtTiming {
  double rasterize = 0;
  double edt = 0;
  double gaussian = 0;
};

// Computes the GEDT of mesh on a grid of voxel edge `voxel` covering its bounding box plus
// `margin` voxels on every side; sigma is in voxels. Triangles are rasterized by marking
// the voxels of points spaced at most half a voxel apart over each triangle.
[[nodiscard]] GedtGrid ComputeGedt(const Mesh& mesh, double voxel, double sigma_voxels, int margin,
                                   GedtTiming* timing = nullptr);

}  // namespace shapedb::engine
