// Exact squared Euclidean distance transforms (Felzenszwalb & Huttenlocher 2012,
// "Distance Transforms of Sampled Functions"): the lower envelope of parabolas in 1D,
// applied separably along x, y and z, in time linear in the number of voxels.
#pragma once

#include <cstddef>
#include <vector>

namespace shapedb::engine {

// A value no distance reaches: marks "no surface here" in the input of the transform.
inline constexpr float kEdtInfinity = 1e20f;

// In place: f[i * stride] for i < n holds 0 at sites and kEdtInfinity elsewhere (or any
// sampled function); afterwards it holds min_j (i - j)^2 + f(j), or kEdtInfinity where that
// exceeds max_squared. `v` and `z` are scratch of at least n and n + 1 entries, `tmp` of n.
void SquaredDistance1D(float* f, std::size_t n, std::size_t stride, int* v, double* z, float* tmp,
                       float max_squared = kEdtInfinity);

// In place over a dense nx * ny * nz grid (x fastest): sites hold 0, the rest kEdtInfinity;
// afterwards every voxel holds its squared distance, in voxels, to the nearest site. With
// max_squared, distances beyond it become kEdtInfinity: the rest stay exact (a sum of
// squares within the bound has every partial sum within it), and lines that are empty after
// a pass are skipped by the next, which is where the time goes for a narrow band. Parallel
// over lines.
void SquaredDistance3D(std::vector<float>& grid, std::size_t nx, std::size_t ny, std::size_t nz,
                       float max_squared = kEdtInfinity);

// The same by exhaustive search, for tests.
[[nodiscard]] std::vector<float> SquaredDistance3DBruteForce(const std::vector<float>& grid, std::size_t nx,
                                                             std::size_t ny, std::size_t nz);

}  // namespace shapedb::engine
