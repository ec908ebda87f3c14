#include "engine/descriptors/sampling.h"

#include <cmath>
#include <cstring>

#include <Eigen/Geometry>

#include "engine/common/random.h"

namespace shapedb::engine {

SurfaceSamples SampleSurface(const Mesh& mesh, int n, std::uint64_t seed) {
  SurfaceSamples out;
  out.positions.resize(n, 3);
  out.normals.resize(n, 3);
  out.triangles.resize(static_cast<std::size_t>(n));
  const Eigen::Index nt = mesh.F.rows();
  std::vector<double> area(static_cast<std::size_t>(nt));
  double total = 0;
  for (Eigen::Index t = 0; t < nt; ++t) {
    const Eigen::Vector3d a = mesh.V.row(mesh.F(t, 0)), b = mesh.V.row(mesh.F(t, 1)), c = mesh.V.row(mesh.F(t, 2));
    area[static_cast<std::size_t>(t)] = 0.5 * (b - a).cross(c - a).norm();
    total += area[static_cast<std::size_t>(t)];
  }
  Rng rng(seed);
  // Walk the strata and the triangles together: stratum k covers cumulative area
  // [k, k+1) * total / n; its point lands in the triangle whose interval holds the jittered
  // position, so each triangle gets its share of points in one pass.
  Eigen::Index t = 0;
  double before = 0;  // cumulative area of the triangles before t
  for (int k = 0; k < n; ++k) {
    const double target = (k + rng.Uniform()) * total / n;
    while (t + 1 < nt && before + area[static_cast<std::size_t>(t)] <= target) {
      before += area[static_cast<std::size_t>(t)];
      ++t;
    }
    const Eigen::Vector3d a = mesh.V.row(mesh.F(t, 0)), b = mesh.V.row(mesh.F(t, 1)), c = mesh.V.row(mesh.F(t, 2));
    // Uniform in the triangle (Osada et al. 2002): p = (1 - sqrt(r1)) a + sqrt(r1)(1 - r2) b + sqrt(r1) r2 c.
    const double r1 = std::sqrt(rng.Uniform()), r2 = rng.Uniform();
    out.positions.row(k) = ((1 - r1) * a + r1 * (1 - r2) * b + r1 * r2 * c).transpose();
    out.normals.row(k) = (b - a).cross(c - a).normalized().transpose();
    out.triangles[static_cast<std::size_t>(k)] = static_cast<std::int32_t>(t);
  }
  return out;
}

std::uint64_t GeometryHash(const Mesh& mesh) {
  std::uint64_t h = 0xcbf29ce484222325ull;
  const auto mix = [&h](const void* data, std::size_t bytes) {
    const auto* p = static_cast<const unsigned char*>(data);
    for (std::size_t i = 0; i < bytes; ++i) {
      h ^= p[i];
      h *= 0x100000001b3ull;
    }
  };
  const std::int64_t counts[2] = {mesh.V.rows(), mesh.F.rows()};
  mix(counts, sizeof counts);
  mix(mesh.V.data(), sizeof(double) * static_cast<std::size_t>(mesh.V.size()));
  mix(mesh.F.data(), sizeof(std::int32_t) * static_cast<std::size_t>(mesh.F.size()));
  return h;
}

}  // namespace shapedb::engine
