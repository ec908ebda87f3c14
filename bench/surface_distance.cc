#include "bench/surface_distance.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Geometry>

#include "engine/common/random.h"

namespace shapedb::bench {

double PointTriangleDistance(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                             const Eigen::Vector3d& c) {
  const Eigen::Vector3d ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return (p - a).norm();
  const Eigen::Vector3d bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return (p - b).norm();
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return (p - (a + d1 / (d1 - d3) * ab)).norm();
  const Eigen::Vector3d cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return (p - c).norm();
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return (p - (a + d2 / (d2 - d6) * ac)).norm();
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
    return (p - (b + (d4 - d3) / ((d4 - d3) + (d5 - d6)) * (c - b))).norm();
  }
  const double denom = 1.0 / (va + vb + vc);
  const double v = vb * denom, w = vc * denom;
  return (p - (a + ab * v + ac * w)).norm();
}

std::vector<SurfaceSample> SampleSurfacePoints(const Mesh& mesh, std::size_t extra, std::uint64_t seed) {
  std::vector<SurfaceSample> out;
  const auto corner = [&](Eigen::Index f, int k) -> Eigen::Vector3d { return mesh.V.row(mesh.F(f, k)).transpose(); };
  std::vector<double> cumulative;
  double total = 0;
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f) {
    out.push_back({(corner(f, 0) + corner(f, 1) + corner(f, 2)) / 3.0, static_cast<int>(f), mesh.F(f, 0)});
    total += 0.5 * (corner(f, 1) - corner(f, 0)).cross(corner(f, 2) - corner(f, 0)).norm();
    cumulative.push_back(total);
  }
  engine::Rng rng(seed);
  for (std::size_t i = 0; i < extra && total > 0; ++i) {
    const double x = rng.Uniform() * total;
    const auto f = static_cast<Eigen::Index>(std::min<std::size_t>(
        std::lower_bound(cumulative.begin(), cumulative.end(), x) - cumulative.begin(), cumulative.size() - 1));
    double u = rng.Uniform(), v = rng.Uniform();
    if (u + v > 1) {
      u = 1 - u;
      v = 1 - v;
    }
    const double w = 1 - u - v;
    const int k = w >= u && w >= v ? 0 : u >= v ? 1 : 2;
    out.push_back({w * corner(f, 0) + u * corner(f, 1) + v * corner(f, 2), static_cast<int>(f), mesh.F(f, k)});
  }
  return out;
}

SurfaceIndex::SurfaceIndex(const Mesh& mesh, std::size_t extra_samples)
    : mesh_(mesh), samples_(SampleSurfacePoints(mesh, extra_samples, 7)) {
  vertex_faces_.resize(static_cast<std::size_t>(mesh.V.rows()));
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f) {
    for (int k = 0; k < 3; ++k) vertex_faces_[static_cast<std::size_t>(mesh.F(f, k))].push_back(static_cast<int>(f));
  }
  coords_.reserve(samples_.size() * 3);
  for (const SurfaceSample& s : samples_) {
    for (int k = 0; k < 3; ++k) coords_.push_back(static_cast<float>(s.position[k]));
  }
  flann::Matrix<float> data(coords_.data(), samples_.size(), 3);
  index_ = std::make_unique<flann::Index<flann::L2_Simple<float>>>(data, flann::KDTreeSingleIndexParams(12));
  index_->buildIndex();
}

double SurfaceIndex::Distance(const Eigen::Vector3d& p, int* corner) const {
  constexpr std::size_t kNeighbors = 16;
  float q[3] = {static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z())};
  const std::size_t k = std::min(kNeighbors, samples_.size());
  std::vector<std::size_t> idx(k);
  std::vector<float> dist(k);
  flann::Matrix<float> query(q, 1, 3);
  flann::Matrix<std::size_t> indices(idx.data(), 1, k);
  flann::Matrix<float> dists(dist.data(), 1, k);
  index_->knnSearch(query, indices, dists, k, flann::SearchParams(flann::FLANN_CHECKS_UNLIMITED));
  std::vector<int> candidates;
  for (std::size_t i = 0; i < k; ++i) {
    const int f = samples_[idx[i]].triangle;
    for (int c = 0; c < 3; ++c) {
      const std::vector<int>& ring = vertex_faces_[static_cast<std::size_t>(mesh_.F(f, c))];
      candidates.insert(candidates.end(), ring.begin(), ring.end());
    }
  }
  std::sort(candidates.begin(), candidates.end());
  candidates.erase(std::unique(candidates.begin(), candidates.end()), candidates.end());
  double best = HUGE_VAL;
  int best_triangle = -1;
  for (const int f : candidates) {
    const double d = PointTriangleDistance(p, mesh_.V.row(mesh_.F(f, 0)).transpose(),
                                           mesh_.V.row(mesh_.F(f, 1)).transpose(), mesh_.V.row(mesh_.F(f, 2)).transpose());
    if (d < best) {
      best = d;
      best_triangle = f;
    }
  }
  if (corner != nullptr && best_triangle >= 0) {
    int nearest = mesh_.F(best_triangle, 0);
    for (int c = 1; c < 3; ++c) {
      const int v = mesh_.F(best_triangle, c);
      if ((mesh_.V.row(v).transpose() - p).squaredNorm() < (mesh_.V.row(nearest).transpose() - p).squaredNorm()) {
        nearest = v;
      }
    }
    *corner = nearest;
  }
  return best;
}

namespace {

struct Accumulator {
  double max = 0, sum = 0;
  std::size_t n = 0;
  void Add(double d) {
    max = std::max(max, d);
    sum += d;
    ++n;
  }
};

RegionDistances Finish(const Accumulator& a) { return {a.max, a.n ? a.sum / static_cast<double>(a.n) : 0, a.n}; }

}  // namespace

SurfaceComparer::SurfaceComparer(const Mesh& original, const std::vector<char>& distinctive, std::size_t samples,
                                 std::uint64_t seed)
    : original_(original),
      distinctive_(distinctive),
      samples_(samples),
      seed_(seed),
      index_(original),
      points_(SampleSurfacePoints(original, samples, seed)) {}

SurfaceComparison SurfaceComparer::Compare(const Mesh& simplified) const {
  const SurfaceIndex to_simplified(simplified);
  Accumulator region[2], all;
  // Original -> simplified: a point's region is its sample's nearest corner's.
  for (const SurfaceSample& s : points_) {
    const double d = to_simplified.Distance(s.position);
    region[distinctive_[static_cast<std::size_t>(s.corner)] ? 1 : 0].Add(d);
    all.Add(d);
  }
  // Simplified -> original: the region of the original vertex nearest to where it lands.
  for (const SurfaceSample& s : SampleSurfacePoints(simplified, samples_, seed_ + 1)) {
    int corner = 0;
    const double d = index_.Distance(s.position, &corner);
    region[distinctive_[static_cast<std::size_t>(corner)] ? 1 : 0].Add(d);
    all.Add(d);
  }
  return {Finish(region[1]), Finish(region[0]), Finish(all)};
}

SurfaceComparison CompareSurfaces(const Mesh& original, const std::vector<char>& distinctive, const Mesh& simplified,
                                  std::size_t samples, std::uint64_t seed) {
  return SurfaceComparer(original, distinctive, samples, seed).Compare(simplified);
}

}  // namespace shapedb::bench
