// Every descriptor's retrieval list from scratch, fast and exact. Blocked matrix products
// (|x|^2 + |y|^2 - 2 x.y, in float) find each target mesh's nearest rows up to rounding; the
// rows within a rounding bound of that minimum are measured again with index::Distance, so
// the lists are exactly those a NearestIndex returns (same distances, same ties), at the cost
// of a matrix product instead of a tree search per descriptor.
#pragma once

#include <cstdint>
#include <functional>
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

// The same, each list handed to emit(row, list) as soon as it is computed instead of kept: from
// TBB's worker threads, each row once, so emit must be safe to call concurrently for distinct
// rows. The lists of a whole database are then never held at once.
void ExactMeshListsInto(const std::vector<MeshRows>& meshes, int dimension, std::size_t limit,
                        const std::function<void(std::size_t row, const std::vector<MeshNeighbor>& list)>& emit);

// The same for arbitrary query rows (#Q by d, row-major): each one's min(limit, meshes not
// `exclude`) nearest meshes other than `exclude`.
[[nodiscard]] std::vector<std::vector<MeshNeighbor>> ExactMeshListsOf(const std::vector<float>& queries,
                                                                      std::uint64_t exclude,
                                                                      const std::vector<MeshRows>& meshes,
                                                                      int dimension, std::size_t limit);

// The same with one excluded mesh per query row (`exclude_of_row`, one per row): what a
// sharded build asks of each block of other shards' meshes, for all of its own rows at once.
[[nodiscard]] std::vector<std::vector<MeshNeighbor>> ExactMeshListsOfRows(
    const std::vector<float>& queries, const std::vector<std::uint64_t>& exclude_of_row,
    const std::vector<MeshRows>& meshes, int dimension, std::size_t limit);

// What an insert needs, from one product between the new mesh's rows and every existing mesh
// (half the work of two ExactMeshListsOf calls, and parallel over the existing meshes):
// each existing row's distance to the new mesh, and each new row's list of existing meshes.
struct CrossLists {
  std::vector<MeshNeighbor> to_new;            // per existing row (mesh by mesh, point by point): its
                                               // nearest new row, as ExactMeshListsOf gives it
  std::vector<std::vector<MeshNeighbor>> own;  // per new row: its min(limit, #meshes) nearest meshes
};
// `rows` (#Q by d, row-major) are the descriptors of mesh `mesh`, which `meshes` must not hold;
// both parts equal ExactMeshListsOf's answers (same distances, same ties), except that with
// `cutoffs` (one distance per existing row, in to_new's order) an existing row whose distance
// to the new mesh is certainly above its cutoff gets distance +inf in to_new: an insert only
// needs the rows the new mesh can enter the list of, and measuring the others exactly costs.
[[nodiscard]] CrossLists ExactCrossLists(const std::vector<float>& rows, std::uint64_t mesh,
                                         const std::vector<MeshRows>& meshes, int dimension, std::size_t limit,
                                         const std::vector<double>* cutoffs = nullptr);

}  // namespace shapedb::index
