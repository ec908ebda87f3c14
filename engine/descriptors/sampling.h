// Area-uniform, stratified surface sampling (§4.1.1): points are allocated to triangles in
// proportion to their area, then placed uniformly inside each triangle, in O(#F + n).
#pragma once

#include <cstdint>
#include <vector>

#include "shapedb/mesh.h"

namespace shapedb::engine {

struct SurfaceSamples {
  Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor> positions;  // #P by 3 points
  Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor> normals;    // #P by 3 unit normals of their triangles
  std::vector<std::int32_t> triangles;                                  // #P triangle index of each point
};

// Draws n points from mesh (#V by 3 V, #F by 3 F, every triangle of positive area).
// Stratified: cumulative area is cut into n equal strata and one point is drawn uniformly in
// each, so a triangle holding area fraction f receives n f points in expectation and never
// 2 or more away from it, and the points are uniform by area. Deterministic for a seed.
[[nodiscard]] SurfaceSamples SampleSurface(const Mesh& mesh, int n, std::uint64_t seed);

// A stable 64-bit hash of a mesh's vertex and index bytes (FNV-1a), used to derive the
// sampling seed from the geometry so that the same mesh always gets the same samples.
[[nodiscard]] std::uint64_t GeometryHash(const Mesh& mesh);

}  // namespace shapedb::engine
