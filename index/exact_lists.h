// Every descriptor's retrieval list from scratch, fast and exact. Blocked matrix products
// (|x|^2 + |y|^2 - 2 x.y, in float) find each target mesh's nearest rows up to rounding; the
// rows within a rounding bound of that minimum are measured again with index::Distance, so
// the lists are exactly those a NearestIndex returns (same distances, same ties), at the cost
// of a matrix product instead of a tree search per descriptor.
#pragma once

#include <cstdint>
#include <vector>

#include "index/nearest_index.h"

namespace shapedb::index {

// One mesh of a list computation: its id and its #P by d descriptors, row-major.
struct MeshRows {
  std::uint64_t mesh = 0;
  const std::vector<float>* rows = nullptr;
};

// For every row of every mesh (in order: mesh by mesh, point by point), the min(limit,
// #meshes - 1) nearest other meshes, each at the distance of its nearest row (the lower
// point on ties), sorted by (distance, mesh). Uses all cores through TBB.
[[nodiscard]] std::vector<std::vector<MeshNeighbor>> ExactMeshLists(const std::vector<MeshRows>& meshes, int dimension,
                                                                    std::size_t limit);

// The same for arbitrary query rows (#Q by d, row-major): each one's min(limit, meshes not
// `exclude`) nearest meshes other than `exclude`.
[[nodiscard]] std::vector<std::vector<MeshNeighbor>> ExactMeshListsOf(const std::vector<float>& queries, std::uint64_t exclude,
                                                                      const std::vector<MeshRows>& meshes, int dimension,
                                                                      std::size_t limit);

}  // namespace shapedb::index
