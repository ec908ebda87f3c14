#include "engine/descriptors/edt.h"

#include <algorithm>
#include <limits>

#include <tbb/parallel_for.h>

namespace shapedb::engine {

void SquaredDistance1D(float* f, std::size_t n, std::size_t stride, int* v, double* z, float* tmp, float max_squared) {
  if (n == 0) return;
  // Lines without any site stay infinite; skipping them is both faster and avoids
  // intersecting parabolas of infinite height.
  std::size_t first = n;
  for (std::size_t i = 0; i < n; ++i) {
    tmp[i] = f[i * stride];
    if (first == n && tmp[i] < kEdtInfinity) first = i;
  }
  if (first == n) return;
  int k = 0;
  v[0] = static_cast<int>(first);
  z[0] = -std::numeric_limits<double>::infinity();
  z[1] = std::numeric_limits<double>::infinity();
  for (std::size_t qi = first + 1; qi < n; ++qi) {
    if (!(tmp[qi] < kEdtInfinity)) continue;
    const auto q = static_cast<double>(qi);
    double s = 0;
    for (;;) {
      const auto p = static_cast<double>(v[k]);
      // Where the parabola rooted at q overtakes the one at v[k] (double: the values reach
      // 1e5 and a float intersection could pick the wrong parabola near a crossing).
      s = ((tmp[qi] + q * q) - (static_cast<double>(tmp[static_cast<std::size_t>(v[k])]) + p * p)) / (2 * q - 2 * p);
      if (s > z[k]) break;  // z[0] is -infinity, so this ends at k == 0 at the latest
      --k;
    }
    ++k;
    v[k] = static_cast<int>(qi);
    z[k] = s;
    z[k + 1] = std::numeric_limits<double>::infinity();
  }
  k = 0;
  for (std::size_t qi = 0; qi < n; ++qi) {
    const auto q = static_cast<float>(qi);
    while (z[k + 1] < static_cast<double>(q)) ++k;
    const float d = q - static_cast<float>(v[k]);
    const float value = d * d + tmp[static_cast<std::size_t>(v[k])];
    f[qi * stride] = value <= max_squared ? value : kEdtInfinity;
  }
}

void SquaredDistance3D(std::vector<float>& grid, std::size_t nx, std::size_t ny, std::size_t nz, float max_squared) {
  const std::size_t longest = std::max({nx, ny, nz});
  struct Scratch {
    std::vector<int> v;
    std::vector<double> z;
    std::vector<float> tmp;
  };
  const auto pass = [&](std::size_t lines, std::size_t n, std::size_t stride, auto&& start_of) {
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, lines, 64), [&](const tbb::blocked_range<std::size_t>& r) {
      Scratch s{std::vector<int>(longest), std::vector<double>(longest + 1), std::vector<float>(longest)};
      for (std::size_t line = r.begin(); line != r.end(); ++line) {
        SquaredDistance1D(grid.data() + start_of(line), n, stride, s.v.data(), s.z.data(), s.tmp.data(), max_squared);
      }
    });
  };
  // x lines: contiguous; y lines: stride nx; z lines: stride nx * ny.
  pass(ny * nz, nx, 1, [&](std::size_t line) { return line * nx; });
  pass(nx * nz, ny, nx, [&](std::size_t line) { return (line / nx) * nx * ny + line % nx; });
  pass(nx * ny, nz, nx * ny, [&](std::size_t line) { return line; });
}

std::vector<float> SquaredDistance3DBruteForce(const std::vector<float>& grid, std::size_t nx, std::size_t ny,
                                               std::size_t nz) {
  std::vector<float> out(grid.size(), kEdtInfinity);
  for (std::size_t z = 0; z < nz; ++z) {
    for (std::size_t y = 0; y < ny; ++y) {
      for (std::size_t x = 0; x < nx; ++x) {
        float best = kEdtInfinity;
        for (std::size_t sz = 0; sz < nz; ++sz) {
          for (std::size_t sy = 0; sy < ny; ++sy) {
            for (std::size_t sx = 0; sx < nx; ++sx) {
              if (!(grid[(sz * ny + sy) * nx + sx] < kEdtInfinity)) continue;
              const float dx = static_cast<float>(x) - static_cast<float>(sx);
              const float dy = static_cast<float>(y) - static_cast<float>(sy);
              const float dz = static_cast<float>(z) - static_cast<float>(sz);
              best = std::min(best, dx * dx + dy * dy + dz * dz);
            }
          }
        }
        out[(z * ny + y) * nx + x] = best;
      }
    }
  }
  return out;
}

}  // namespace shapedb::engine
