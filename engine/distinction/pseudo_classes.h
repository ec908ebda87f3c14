// Pseudo-classes for distinction without labels (issue 36): a collection with fewer than two
// classified meshes has nothing to measure a retrieval list's quality against, so its meshes
// are grouped by a global descriptor, and each group stands in for a class. A region is then
// distinctive when it retrieves the meshes whose whole shape is like its own mesh's (the
// unsupervised counterpart of §4.1.3's "retrieves its own class").
//
// The groups are Lloyd's k-means with a k-means++ start (Arthur & Vassilvitskii 2007), both
// deterministic by seed; a mesh's pseudo-class is its nearest centroid (ties: the lower index),
// so that a mesh inserted later is placed by the same rule as the meshes the centroids were
// fitted on.
#pragma once

#include <cstdint>
#include <vector>

#include "engine/descriptors/spherical_harmonics.h"

namespace shapedb::engine {

struct PseudoClassOptions {
  // Meshes per group on average: k = round(#meshes / mesh_per_class), at least 2 and at most
  // max_classes. 10 is the PSB training half's mean class size (904 meshes, 90 classes).
  double meshes_per_class = 10.0;
  int max_classes = 1024;  // bounds the O(#meshes x k) cost of fitting and of every placement
  int iterations = 25;     // Lloyd iterations at most (it stops earlier once nothing moves)
  std::uint64_t seed = 0x5eed;
};

// The number of groups for n meshes under options (n >= 2).
[[nodiscard]] int PseudoClassCount(std::size_t n, const PseudoClassOptions& options);

// #k by #columns centroids of the rows (one global descriptor per mesh), k from
// PseudoClassCount (at most one per row); fewer rows than 2 give no centroids. Once the steps
// converge, every centroid is the mean of the rows nearest it (a group a step empties keeps
// its last centroid); after `iterations` steps they are where the last step left them.
[[nodiscard]] RowMatrixXf FitPseudoClasses(const RowMatrixXf& rows, const PseudoClassOptions& options);

// The index of the centroid nearest `row` (squared L2; ties: the lower index); -1 when there
// are no centroids or the widths differ.
[[nodiscard]] int NearestPseudoClass(const RowMatrixXf& centroids, const float* row, Eigen::Index cols);

}  // namespace shapedb::engine
