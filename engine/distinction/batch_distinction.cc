#include "engine/distinction/batch_distinction.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include <tbb/parallel_for.h>

namespace shapedb::engine {

RowMatrixXf MinDistanceToMeshes(const DescriptorSet& set, const Eigen::Ref<const RowMatrixXf>& queries,
                                bool classified_only, int target_block) {
  const int meshes = set.mesh_count();
  const Eigen::Index q = queries.rows();
  RowMatrixXf best = RowMatrixXf::Constant(q, meshes, std::numeric_limits<float>::infinity());
  const Eigen::VectorXf qn = queries.rowwise().squaredNorm();
  int m0 = 0;
  while (m0 < meshes) {
    // A block of whole meshes of about target_block rows.
    int m1 = m0 + 1;
    while (m1 < meshes && set.first_row[m1 + 1] - set.first_row[m0] <= target_block) ++m1;
    const int r0 = set.first_row[m0], r1 = set.first_row[m1];
    const auto targets = set.features.middleRows(r0, r1 - r0);
    const Eigen::VectorXf tn = targets.rowwise().squaredNorm();
    // Squared distances of the block by |q|^2 + |t|^2 - 2 q.t, which picks each mesh's closest
    // row; that one distance is then recomputed directly, because the expansion loses the
    // small distances (near-duplicate descriptors) to cancellation.
    RowMatrixXf d2 = -2.0f * (queries * targets.transpose());
    d2.colwise() += qn;
    d2.rowwise() += tn.transpose();
    for (Eigen::Index r = 0; r < q; ++r) {
      const float* row = d2.row(r).data();
      for (int m = m0; m < m1; ++m) {
        if (classified_only && set.class_of_mesh[static_cast<std::size_t>(m)] < 0) continue;
        const int c0 = set.first_row[m] - r0, c1 = set.first_row[m + 1] - r0;
        if (c1 <= c0) continue;
        int arg = c0;
        for (int c = c0 + 1; c < c1; ++c) {
          if (row[c] < row[arg]) arg = c;
        }
        best(r, m) = (queries.row(r) - targets.row(arg)).norm();
      }
    }
    m0 = m1;
  }
  return best;
}

Result<BatchDistinction> ComputeBatchDistinction(const DescriptorSet& set, const BatchDistinctionOptions& options) {
  const int meshes = set.mesh_count();
  if (static_cast<int>(set.class_of_mesh.size()) != meshes || set.first_row.empty() ||
      set.first_row.back() != set.features.rows()) {
    return Status::InvalidArgument("descriptor set offsets do not match its rows");
  }
  std::vector<int> class_size;
  int classified = 0;
  for (int c : set.class_of_mesh) {
    if (c < 0) continue;
    ++classified;
    if (static_cast<std::size_t>(c) >= class_size.size()) class_size.resize(static_cast<std::size_t>(c) + 1, 0);
    ++class_size[static_cast<std::size_t>(c)];
  }
  if (classified < 2) return Status::FailedPrecondition("distinction needs at least 2 classified meshes");
  const auto listed = [&](int m) {
    return set.unclassified_listed || set.class_of_mesh[static_cast<std::size_t>(m)] >= 0;
  };
  BatchDistinction out;
  out.other_meshes = (set.unclassified_listed ? meshes : classified) - 1;
  out.rtd_ranks = RtdRanks(out.other_meshes);
  const Eigen::Index rows = set.features.rows();
  out.score.assign(static_cast<std::size_t>(rows), std::numeric_limits<float>::quiet_NaN());
  out.rtd.resize(static_cast<std::size_t>(rows));
  std::vector<int> mesh_of_row(static_cast<std::size_t>(rows));
  for (int m = 0; m < meshes; ++m) {
    for (int r = set.first_row[m]; r < set.first_row[m + 1]; ++r) mesh_of_row[static_cast<std::size_t>(r)] = m;
  }
  const Eigen::Index block = std::max(1, options.query_block);
  tbb::parallel_for(Eigen::Index{0}, (rows + block - 1) / block, [&](Eigen::Index b) {
    const Eigen::Index q0 = b * block, q1 = std::min(rows, q0 + block);
    const RowMatrixXf dist = MinDistanceToMeshes(set, set.features.middleRows(q0, q1 - q0), !set.unclassified_listed,
                                                 options.target_block);
    std::vector<std::pair<float, int>> list;
    list.reserve(static_cast<std::size_t>(out.other_meshes) + 1);
    std::vector<float> sorted;
    std::vector<int> relevant;
    for (Eigen::Index r = q0; r < q1; ++r) {
      const int own = mesh_of_row[static_cast<std::size_t>(r)];
      const int cls = set.class_of_mesh[static_cast<std::size_t>(own)];
      if (!listed(own)) continue;
      list.clear();
      for (int m = 0; m < meshes; ++m) {
        if (m == own || !listed(m)) continue;
        list.emplace_back(dist(r - q0, m), m);
      }
      // Ascending distance, ties by lower mesh index (pairs compare exactly that way).
      std::sort(list.begin(), list.end());
      sorted.resize(list.size());
      for (std::size_t i = 0; i < list.size(); ++i) sorted[i] = list[i].first;
      if (cls >= 0) {
        const std::size_t scored = options.truncation > 0
                                       ? std::min(list.size(), static_cast<std::size_t>(options.truncation))
                                       : list.size();
        RelevantRanks(
            scored, cls, [&](std::size_t i) { return set.class_of_mesh[static_cast<std::size_t>(list[i].second)]; },
            &relevant);
        out.score[static_cast<std::size_t>(r)] = static_cast<float>(
            ScoreRanks(options.metric, relevant, class_size[static_cast<std::size_t>(cls)], options.truncation));
      }
      out.rtd[static_cast<std::size_t>(r)] =
          RankToDifference::FromSorted(sorted.data(), static_cast<int>(sorted.size())).distances();
    }
  });
  return out;
}

}  // namespace shapedb::engine
