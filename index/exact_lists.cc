#include "index/exact_lists.h"

#include <algorithm>
#include <limits>

#include <Eigen/Core>
#include <tbb/parallel_for.h>

namespace shapedb::index {
namespace {

using RowMatrix = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

constexpr Eigen::Index kQueryBlock = 256;
constexpr Eigen::Index kTargetBlock = 8192;
// The float expansion's error on a squared distance is below (d + 2) 2^-24 (|x|^2 + |y|^2 +
// 2|x||y|); this bound (relative to |x|^2 + |y|^2) is ten times that for d <= 64 and holds
// with margin for the 51-dimensional compressed HSD. Larger d scale it up.
double RoundingBound(int d) { return 10.0 * 2.0 * (d + 2) * 0x1p-24; }

}  // namespace

std::vector<std::vector<MeshNeighbor>> ExactMeshLists(const std::vector<MeshRows>& meshes, int dimension,
                                                      std::size_t limit) {
  std::vector<Eigen::Index> first{0};
  for (const MeshRows& m : meshes) first.push_back(first.back() + static_cast<Eigen::Index>(m.rows->size() / static_cast<std::size_t>(dimension)));
  const Eigen::Index total = first.back();
  RowMatrix all(total, dimension);
  std::vector<std::size_t> mesh_of_row(static_cast<std::size_t>(total));
  for (std::size_t i = 0; i < meshes.size(); ++i) {
    const Eigen::Index n = first[i + 1] - first[i];
    all.middleRows(first[i], n) = Eigen::Map<const RowMatrix>(meshes[i].rows->data(), n, dimension);
    std::fill(mesh_of_row.begin() + first[i], mesh_of_row.begin() + first[i + 1], i);
  }
  const Eigen::VectorXf norms = all.rowwise().squaredNorm();
  // Per mesh, its largest squared row norm (for the rounding bound).
  std::vector<float> max_norm(meshes.size(), 0);
  for (Eigen::Index r = 0; r < total; ++r) max_norm[mesh_of_row[static_cast<std::size_t>(r)]] = std::max(max_norm[mesh_of_row[static_cast<std::size_t>(r)]], norms[r]);
  const double bound = RoundingBound(dimension);
  const std::size_t keep = std::min(limit, meshes.empty() ? 0 : meshes.size() - 1);

  std::vector<std::vector<MeshNeighbor>> lists(static_cast<std::size_t>(total));
  const Eigen::Index blocks = (total + kQueryBlock - 1) / kQueryBlock;
  tbb::parallel_for(Eigen::Index{0}, blocks, [&](Eigen::Index b) {
    const Eigen::Index q0 = b * kQueryBlock, q1 = std::min(total, q0 + kQueryBlock);
    const auto queries = all.middleRows(q0, q1 - q0);
    std::vector<std::vector<MeshNeighbor>> found(static_cast<std::size_t>(q1 - q0));
    for (auto& f : found) f.reserve(meshes.size());
    std::size_t m0 = 0;
    while (m0 < meshes.size()) {
      std::size_t m1 = m0 + 1;
      while (m1 < meshes.size() && first[m1 + 1] - first[m0] <= kTargetBlock) ++m1;
      const Eigen::Index r0 = first[m0], r1 = first[m1];
      RowMatrix d2 = -2.0f * (queries * all.middleRows(r0, r1 - r0).transpose());
      d2.colwise() += norms.segment(q0, q1 - q0);
      d2.rowwise() += norms.segment(r0, r1 - r0).transpose();
      for (Eigen::Index r = 0; r < q1 - q0; ++r) {
        const std::size_t own = mesh_of_row[static_cast<std::size_t>(q0 + r)];
        const float* row = d2.row(r).data();
        const float* x = all.row(q0 + r).data();
        for (std::size_t m = m0; m < m1; ++m) {
          if (m == own) continue;
          const Eigen::Index c0 = first[m] - r0, c1 = first[m + 1] - r0;
          float lo = std::numeric_limits<float>::infinity();
          for (Eigen::Index c = c0; c < c1; ++c) lo = std::min(lo, row[c]);
          const double band = static_cast<double>(lo) + bound * (static_cast<double>(norms[q0 + r]) + max_norm[m]);
          MeshNeighbor best{std::numeric_limits<double>::infinity(), meshes[m].mesh, 0};
          for (Eigen::Index c = c0; c < c1; ++c) {
            if (static_cast<double>(row[c]) > band) continue;
            const double dist = Distance(x, all.row(r0 + c).data(), dimension);
            if (dist < best.distance) best = {dist, meshes[m].mesh, static_cast<std::uint32_t>(c - c0)};
          }
          found[static_cast<std::size_t>(r)].push_back(best);
        }
      }
      m0 = m1;
    }
    for (Eigen::Index r = 0; r < q1 - q0; ++r) {
      std::vector<MeshNeighbor>& f = found[static_cast<std::size_t>(r)];
      std::partial_sort(f.begin(), f.begin() + static_cast<std::ptrdiff_t>(keep), f.end());
      f.resize(keep);
      lists[static_cast<std::size_t>(q0 + r)] = std::move(f);
    }
  });
  return lists;
}

}  // namespace shapedb::index
