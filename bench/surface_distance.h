// Distances between two surfaces for the simplification bench: each surface is sampled densely
// (every triangle's centroid plus area-weighted random points); the distance of a point to a
// surface is the exact point-triangle distance, minimized over the triangles of its 16 nearest
// samples (FLANN kd-tree, exact search) and every triangle sharing a vertex with those. That is
// an upper bound on the true distance, equal to it whenever the nearest triangle is among the
// candidates (the tests check cases with known answers).
#pragma once

#include <flann/flann.hpp>

#include <memory>
#include <vector>

#include <Eigen/Core>

#include "shapedb/mesh.h"

namespace shapedb::bench {

// The closest distance from p to triangle abc (Ericson, Real-Time Collision Detection 5.1.5).
[[nodiscard]] double PointTriangleDistance(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                           const Eigen::Vector3d& c);

struct SurfaceSample {
  Eigen::Vector3d position;
  int triangle = 0;  // the face it lies on
  int corner = 0;    // the vertex of that face nearest to it (by barycentric weight)
};

// Every triangle's centroid, then `extra` area-weighted points (seeded, deterministic).
[[nodiscard]] std::vector<SurfaceSample> SampleSurfacePoints(const Mesh& mesh, std::size_t extra, std::uint64_t seed);

// A surface to measure distances to.
class SurfaceIndex {
 public:
  SurfaceIndex(const Mesh& mesh, std::size_t extra_samples = 20000);
  // The distance from p to the surface, and the vertex nearest the closest point found
  // (`corner`: the closest triangle's corner nearest to p).
  [[nodiscard]] double Distance(const Eigen::Vector3d& p, int* corner = nullptr) const;

 private:
  const Mesh& mesh_;
  std::vector<SurfaceSample> samples_;
  std::vector<std::vector<int>> vertex_faces_;  // per vertex, the faces on it
  std::vector<float> coords_;
  std::unique_ptr<flann::Index<flann::L2_Simple<float>>> index_;
};

// Distances between an original surface and its simplification, split by region: each point of
// either surface belongs to the region of its nearest original vertex (`distinctive`, #V of
// the original).
struct RegionDistances {
  double hausdorff = 0;  // symmetric: the larger of the two one-sided maxima
  double mean = 0;       // of both directions' point distances together
  std::size_t points = 0;
};
struct SurfaceComparison {
  RegionDistances distinctive, rest, all;
};

// An original surface, indexed and sampled once, compared with many simplifications of it.
class SurfaceComparer {
 public:
  SurfaceComparer(const Mesh& original, const std::vector<char>& distinctive, std::size_t samples = 10000,
                  std::uint64_t seed = 1);
  [[nodiscard]] SurfaceComparison Compare(const Mesh& simplified) const;

 private:
  const Mesh& original_;
  const std::vector<char>& distinctive_;
  std::size_t samples_;
  std::uint64_t seed_;
  SurfaceIndex index_;
  std::vector<SurfaceSample> points_;
};

[[nodiscard]] SurfaceComparison CompareSurfaces(const Mesh& original, const std::vector<char>& distinctive,
                                                const Mesh& simplified, std::size_t samples = 10000,
                                                std::uint64_t seed = 1);

}  // namespace shapedb::bench
