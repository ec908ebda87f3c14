// Exact distinction of every descriptor of a database at one scale (§4.1.3): each
// descriptor's retrieval list ranks every other classified mesh by its closest descriptor;
// the list is scored with a retrieval metric against the descriptor's own class and
// summarized by a rank-to-difference mapping. Distances come from blocked matrix products,
// ||x||^2 + ||y||^2 - 2 x.y, reduced to a minimum per mesh, so memory stays bounded.
#pragma once

#include <cstdint>
#include <vector>

#include "engine/descriptors/spherical_harmonics.h"
#include "engine/distinction/metrics.h"
#include "engine/distinction/rtd.h"
#include "shapedb/status.h"

namespace shapedb::engine {

// The descriptors of all meshes at one scale: rows of mesh m are rows [first_row[m],
// first_row[m + 1]) of features.
struct DescriptorSet {
  RowMatrixXf features;            // #descriptors by d
  std::vector<int> first_row;      // #meshes + 1 offsets
  std::vector<int> class_of_mesh;  // class index per mesh; -1 when unclassified
  // Unclassified meshes are in the lists too: ranked in every list (neither hits nor misses,
  // engine::RelevantRanks) and with lists and RTDs of their own, but no scores.
  bool unclassified_listed = false;
  [[nodiscard]] int mesh_count() const { return static_cast<int>(first_row.size()) - 1; }
};

struct BatchDistinctionOptions {
  DistinctionMetric metric = DistinctionMetric::kDcg;
  int truncation = 0;       // score only the first R meshes (0: the full list)
  int query_block = 256;    // descriptors per block of the distance computation
  int target_block = 8192;  // target descriptor rows per block (whole meshes)
};

struct BatchDistinction {
  // Per descriptor row: the score, or NaN for rows of unclassified meshes.
  std::vector<float> score;
  // Per descriptor row, the RTD distances at ranks RtdRanks(other meshes); empty rows for
  // meshes not in the lists.
  std::vector<std::vector<float>> rtd;
  std::vector<int> rtd_ranks;
  int other_meshes = 0;  // n: meshes in the lists minus one
};

// Computes distinction for every row of a mesh in the lists. The lists hold the classified
// meshes (every mesh with unclassified_listed) other than the descriptor's own; ties go to the
// lower mesh index; with a truncation R a score reads the first R entries. Needs at least two
// classified meshes.
[[nodiscard]] Result<BatchDistinction> ComputeBatchDistinction(const DescriptorSet& set,
                                                               const BatchDistinctionOptions& options);

// Distances from each of rows [q0, q1) of set.features to every mesh (min over its rows),
// as a (q1 - q0) by #meshes matrix; meshes whose class is -1 get +infinity when
// classified_only. The building block of distinction and of local L2 matching.
[[nodiscard]] RowMatrixXf MinDistanceToMeshes(const DescriptorSet& set, const Eigen::Ref<const RowMatrixXf>& queries,
                                              bool classified_only, int target_block = 8192);

}  // namespace shapedb::engine
