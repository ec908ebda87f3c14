#include "index/exact_lists.h"

#include <algorithm>
#include <functional>
#include <limits>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <Eigen/Core>

namespace shapedb::index {
namespace {

using RowMatrix = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

constexpr Eigen::Index kQueryBlock = 256;
constexpr Eigen::Index kTargetBlock = 8192;
// The float expansion's error on a squared distance is below (d + 2) 2^-24 (|x|^2 + |y|^2 +
// 2|x||y|) <= 2 (d + 2) 2^-24 (|x|^2 + |y|^2); the band is ten times that, so every row whose
// exact distance can be the minimum is measured again.
double RoundingBound(int d) { return 10.0 * 2.0 * (d + 2) * 0x1p-24; }

// The target meshes as one matrix.
struct Targets {
  RowMatrix all;
  Eigen::VectorXf norms;
  std::vector<Eigen::Index> first{0};
  std::vector<float> max_norm;  // per mesh, its largest squared row norm
};

Targets Gather(const std::vector<MeshRows>& meshes, int d) {
  Targets t;
  for (const MeshRows& m : meshes)
    t.first.push_back(t.first.back() + static_cast<Eigen::Index>(m.rows->size() / static_cast<std::size_t>(d)));
  t.all.resize(t.first.back(), d);
  for (std::size_t i = 0; i < meshes.size(); ++i) {
    t.all.middleRows(t.first[i], t.first[i + 1] - t.first[i]) =
        Eigen::Map<const RowMatrix>(meshes[i].rows->data(), t.first[i + 1] - t.first[i], d);
  }
  t.norms = t.all.rowwise().squaredNorm();
  t.max_norm.assign(meshes.size(), 0);
  for (std::size_t i = 0; i < meshes.size(); ++i) {
    for (Eigen::Index r = t.first[i]; r < t.first[i + 1]; ++r) t.max_norm[i] = std::max(t.max_norm[i], t.norms[r]);
  }
  return t;
}

// Lists of the query rows [q0, q1) of `queries`, row r excluding mesh exclude(r).
template <typename Exclude>
void ListsOfBlock(const Targets& t, const std::vector<MeshRows>& meshes, const RowMatrix& queries,
                  const Eigen::VectorXf& qnorms, Eigen::Index q0, Eigen::Index q1, const Exclude& exclude,
                  std::size_t keep, int d, const std::function<void(std::size_t, std::vector<MeshNeighbor>&)>& emit) {
  const double bound = RoundingBound(d);
  const auto block = queries.middleRows(q0, q1 - q0);
  std::vector<std::vector<MeshNeighbor>> found(static_cast<std::size_t>(q1 - q0));
  for (auto& f : found) f.reserve(meshes.size());
  std::size_t m0 = 0;
  while (m0 < meshes.size()) {
    std::size_t m1 = m0 + 1;
    while (m1 < meshes.size() && t.first[m1 + 1] - t.first[m0] <= kTargetBlock) ++m1;
    const Eigen::Index r0 = t.first[m0], r1 = t.first[m1];
    RowMatrix d2 = -2.0f * (block * t.all.middleRows(r0, r1 - r0).transpose());
    d2.colwise() += qnorms.segment(q0, q1 - q0);
    d2.rowwise() += t.norms.segment(r0, r1 - r0).transpose();
    for (Eigen::Index r = 0; r < q1 - q0; ++r) {
      const std::uint64_t own = exclude(q0 + r);
      const float* row = d2.row(r).data();
      const float* x = queries.row(q0 + r).data();
      for (std::size_t m = m0; m < m1; ++m) {
        if (meshes[m].mesh == own) continue;
        const Eigen::Index c0 = t.first[m] - r0, c1 = t.first[m + 1] - r0;
        float lo = std::numeric_limits<float>::infinity();
        for (Eigen::Index c = c0; c < c1; ++c) lo = std::min(lo, row[c]);
        const double band = static_cast<double>(lo) + bound * (static_cast<double>(qnorms[q0 + r]) + t.max_norm[m]);
        MeshNeighbor best{std::numeric_limits<double>::infinity(), meshes[m].mesh, 0};
        for (Eigen::Index c = c0; c < c1; ++c) {
          if (static_cast<double>(row[c]) > band) continue;
          const double dist = Distance(x, t.all.row(r0 + c).data(), d);
          if (dist < best.distance) best = {dist, meshes[m].mesh, static_cast<std::uint32_t>(c - c0)};
        }
        found[static_cast<std::size_t>(r)].push_back(best);
      }
    }
    m0 = m1;
  }
  for (Eigen::Index r = 0; r < q1 - q0; ++r) {
    std::vector<MeshNeighbor>& f = found[static_cast<std::size_t>(r)];
    const std::size_t k = std::min(keep, f.size());
    std::partial_sort(f.begin(), f.begin() + static_cast<std::ptrdiff_t>(k), f.end());
    f.resize(k);
    // A list keeps `keep` entries, not the capacity of every mesh it was chosen from (which
    // made the lists of a database grow with the square of its meshes).
    f.shrink_to_fit();
    emit(static_cast<std::size_t>(q0 + r), f);
  }
}

}  // namespace

void ExactMeshListsInto(const std::vector<MeshRows>& meshes, int dimension, std::size_t limit,
                        const std::function<void(std::size_t row, const std::vector<MeshNeighbor>& list)>& emit) {
  const Targets t = Gather(meshes, dimension);
  const Eigen::Index total = t.first.back();
  std::vector<std::uint64_t> mesh_of_row(static_cast<std::size_t>(total));
  for (std::size_t i = 0; i < meshes.size(); ++i) {
    std::fill(mesh_of_row.begin() + t.first[i], mesh_of_row.begin() + t.first[i + 1], meshes[i].mesh);
  }
  const Eigen::Index blocks = (total + kQueryBlock - 1) / kQueryBlock;
  tbb::parallel_for(Eigen::Index{0}, blocks, [&](Eigen::Index b) {
    const Eigen::Index q0 = b * kQueryBlock, q1 = std::min(total, q0 + kQueryBlock);
    ListsOfBlock(
        t, meshes, t.all, t.norms, q0, q1, [&](Eigen::Index r) { return mesh_of_row[static_cast<std::size_t>(r)]; },
        limit, dimension, [&](std::size_t row, std::vector<MeshNeighbor>& list) { emit(row, list); });
  });
}

std::vector<std::vector<MeshNeighbor>> ExactMeshLists(const std::vector<MeshRows>& meshes, int dimension,
                                                      std::size_t limit) {
  std::size_t total = 0;
  for (const MeshRows& m : meshes) total += m.rows->size() / static_cast<std::size_t>(dimension);
  std::vector<std::vector<MeshNeighbor>> lists(total);
  ExactMeshListsInto(meshes, dimension, limit,
                     [&](std::size_t row, const std::vector<MeshNeighbor>& list) { lists[row] = list; });
  return lists;
}

std::vector<std::vector<MeshNeighbor>> ExactMeshListsOf(const std::vector<float>& queries, std::uint64_t exclude,
                                                        const std::vector<MeshRows>& meshes, int dimension,
                                                        std::size_t limit) {
  const Targets t = Gather(meshes, dimension);
  const auto count = static_cast<Eigen::Index>(queries.size() / static_cast<std::size_t>(dimension));
  const RowMatrix q = Eigen::Map<const RowMatrix>(queries.data(), count, dimension);
  const Eigen::VectorXf qn = q.rowwise().squaredNorm();
  std::vector<std::vector<MeshNeighbor>> lists(static_cast<std::size_t>(count));
  const Eigen::Index blocks = (count + kQueryBlock - 1) / kQueryBlock;
  tbb::parallel_for(Eigen::Index{0}, blocks, [&](Eigen::Index b) {
    const Eigen::Index q0 = b * kQueryBlock, q1 = std::min(count, q0 + kQueryBlock);
    ListsOfBlock(
        t, meshes, q, qn, q0, q1, [&](Eigen::Index) { return exclude; }, limit, dimension,
        [&](std::size_t row, std::vector<MeshNeighbor>& list) { lists[row] = std::move(list); });
  });
  return lists;
}

std::vector<std::vector<MeshNeighbor>> ExactMeshListsOfRows(const std::vector<float>& queries,
                                                            const std::vector<std::uint64_t>& exclude_of_row,
                                                            const std::vector<MeshRows>& meshes, int dimension,
                                                            std::size_t limit) {
  const auto count = static_cast<Eigen::Index>(queries.size() / static_cast<std::size_t>(dimension));
  std::vector<std::vector<MeshNeighbor>> lists(static_cast<std::size_t>(count));
  if (meshes.empty() || count == 0 || exclude_of_row.size() != static_cast<std::size_t>(count)) return lists;
  const Targets t = Gather(meshes, dimension);
  const RowMatrix q = Eigen::Map<const RowMatrix>(queries.data(), count, dimension);
  const Eigen::VectorXf qn = q.rowwise().squaredNorm();
  const Eigen::Index blocks = (count + kQueryBlock - 1) / kQueryBlock;
  tbb::parallel_for(Eigen::Index{0}, blocks, [&](Eigen::Index b) {
    const Eigen::Index q0 = b * kQueryBlock, q1 = std::min(count, q0 + kQueryBlock);
    ListsOfBlock(
        t, meshes, q, qn, q0, q1, [&](Eigen::Index r) { return exclude_of_row[static_cast<std::size_t>(r)]; }, limit,
        dimension, [&](std::size_t row, std::vector<MeshNeighbor>& list) { lists[row] = std::move(list); });
  });
  return lists;
}

CrossLists ExactCrossLists(const std::vector<float>& rows, std::uint64_t mesh, const std::vector<MeshRows>& meshes,
                           int dimension, std::size_t limit, const std::vector<double>* cutoffs) {
  const int d = dimension;
  const double bound = RoundingBound(d);
  const auto q = static_cast<Eigen::Index>(rows.size() / static_cast<std::size_t>(d));
  const Eigen::Map<const RowMatrix> y(rows.data(), q, d);
  const Eigen::VectorXf yn = y.rowwise().squaredNorm();
  const float y_max = q > 0 ? yn.maxCoeff() : 0.0f;
  std::vector<std::size_t> first{0};
  for (const MeshRows& m : meshes) first.push_back(first.back() + m.rows->size() / static_cast<std::size_t>(d));
  if (cutoffs != nullptr && cutoffs->size() != first.back()) cutoffs = nullptr;  // not one per row: unused
  CrossLists out;
  out.to_new.assign(first.back(), MeshNeighbor{std::numeric_limits<double>::infinity(), mesh, 0});
  if (q == 0) return out;
  // found[j * meshes + m]: new row j's nearest row of mesh m.
  std::vector<MeshNeighbor> found(static_cast<std::size_t>(q) * meshes.size());
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, meshes.size(), 16),
                    [&](const tbb::blocked_range<std::size_t>& range) {
                      RowMatrix d2;
                      Eigen::VectorXf xn, row_lo;
                      for (std::size_t m = range.begin(); m != range.end(); ++m) {
                        const auto n = static_cast<Eigen::Index>(first[m + 1] - first[m]);
                        const Eigen::Map<const RowMatrix> x(meshes[m].rows->data(), n, d);
                        xn = x.rowwise().squaredNorm();
                        const float x_max = n > 0 ? xn.maxCoeff() : 0.0f;
                        d2.noalias() = -2.0f * (x * y.transpose());  // n by q
                        d2.colwise() += xn;
                        d2.rowwise() += yn.transpose();
                        // Existing row i to the new mesh: its nearest new row (the lower one on ties).
                        row_lo = d2.rowwise().minCoeff();  // vectorized, unlike a loop over each row
                        for (Eigen::Index i = 0; i < n; ++i) {
                          const float* row = d2.row(i).data();
                          const float lo = row_lo[i];
                          const double slack = bound * (static_cast<double>(xn[i]) + y_max);
                          MeshNeighbor best{std::numeric_limits<double>::infinity(), mesh, 0};
                          if (cutoffs != nullptr) {
                            // Every exact squared distance is at least lo - slack / 10 (slack is ten times the
                            // rounding bound); the factor covers the rounding of the squares and of sqrt.
                            const double cut = (*cutoffs)[first[m] + static_cast<std::size_t>(i)];
                            if (static_cast<double>(lo) - slack > cut * cut * (1.0 + 1e-9)) {
                              out.to_new[first[m] + static_cast<std::size_t>(i)] = best;
                              continue;
                            }
                          }
                          const double band = static_cast<double>(lo) + slack;
                          for (Eigen::Index j = 0; j < q; ++j) {
                            if (static_cast<double>(row[j]) > band) continue;
                            const double dist = Distance(x.row(i).data(), y.row(j).data(), d);
                            if (dist < best.distance) best = {dist, mesh, static_cast<std::uint32_t>(j)};
                          }
                          out.to_new[first[m] + static_cast<std::size_t>(i)] = best;
                        }
                        // New row j to mesh m: its nearest row of m (the lower point on ties).
                        const Eigen::VectorXf lo = d2.colwise().minCoeff().transpose();
                        for (Eigen::Index j = 0; j < q; ++j) {
                          const double band = static_cast<double>(lo[j]) + bound * (static_cast<double>(yn[j]) + x_max);
                          MeshNeighbor best{std::numeric_limits<double>::infinity(), meshes[m].mesh, 0};
                          for (Eigen::Index i = 0; i < n; ++i) {
                            if (static_cast<double>(d2(i, j)) > band) continue;
                            const double dist = Distance(y.row(j).data(), x.row(i).data(), d);
                            if (dist < best.distance) best = {dist, meshes[m].mesh, static_cast<std::uint32_t>(i)};
                          }
                          found[static_cast<std::size_t>(j) * meshes.size() + m] = best;
                        }
                      }
                    });
  out.own.resize(static_cast<std::size_t>(q));
  const std::size_t keep = std::min(limit, meshes.size());
  tbb::parallel_for(Eigen::Index{0}, q, [&](Eigen::Index j) {
    const auto begin = found.begin() + static_cast<std::ptrdiff_t>(static_cast<std::size_t>(j) * meshes.size());
    std::vector<MeshNeighbor> f(begin, begin + static_cast<std::ptrdiff_t>(meshes.size()));
    std::partial_sort(f.begin(), f.begin() + static_cast<std::ptrdiff_t>(keep), f.end());
    f.resize(keep);
    out.own[static_cast<std::size_t>(j)] = std::move(f);
  });
  return out;
}

}  // namespace shapedb::index
