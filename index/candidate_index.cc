#include "index/candidate_index.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

namespace shapedb::index {
namespace {

using RowMatrix = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

constexpr int kLloydSteps = 8;
constexpr Eigen::Index kBlock = 4096;

// The nearest centroid of every row (the lower one on ties), by |c|^2 - 2 r.c in blocks.
std::vector<std::uint32_t> Assign(const RowMatrix& rows, const RowMatrix& centroids) {
  const Eigen::VectorXf cn = centroids.rowwise().squaredNorm();
  std::vector<std::uint32_t> out(static_cast<std::size_t>(rows.rows()));
  const Eigen::Index blocks = (rows.rows() + kBlock - 1) / kBlock;
  tbb::parallel_for(Eigen::Index{0}, blocks, [&](Eigen::Index b) {
    const Eigen::Index r0 = b * kBlock, r1 = std::min(rows.rows(), r0 + kBlock);
    RowMatrix d = -2.0f * (rows.middleRows(r0, r1 - r0) * centroids.transpose());
    d.rowwise() += cn.transpose();
    for (Eigen::Index r = 0; r < r1 - r0; ++r) {
      Eigen::Index best = 0;
      d.row(r).minCoeff(&best);
      out[static_cast<std::size_t>(r0 + r)] = static_cast<std::uint32_t>(best);
    }
  });
  return out;
}

}  // namespace

CandidateIndex::CandidateIndex(CandidateRows rows, std::size_t targets) : targets_(targets) {
  const Eigen::Index n = rows.rows.rows(), d = rows.rows.cols();
  const auto groups = static_cast<Eigen::Index>(n == 0 ? 0 : std::max<double>(1.0, std::round(std::sqrt(n))));
  centroids_.resize(groups, d);
  for (Eigen::Index g = 0; g < groups; ++g) centroids_.row(g) = rows.rows.row(g * n / groups);
  std::vector<std::uint32_t> group;
  for (int step = 0; step <= kLloydSteps && groups > 0; ++step) {
    group = Assign(rows.rows, centroids_);
    if (step == kLloydSteps) break;
    RowMatrix sum = RowMatrix::Zero(groups, d);
    std::vector<Eigen::Index> count(static_cast<std::size_t>(groups), 0);
    for (Eigen::Index r = 0; r < n; ++r) {
      sum.row(group[static_cast<std::size_t>(r)]) += rows.rows.row(r);
      ++count[group[static_cast<std::size_t>(r)]];
    }
    // An empty group keeps its centroid.
    for (Eigen::Index g = 0; g < groups; ++g) {
      if (count[static_cast<std::size_t>(g)] > 0) {
        centroids_.row(g) = sum.row(g) / static_cast<float>(count[static_cast<std::size_t>(g)]);
      }
    }
  }
  // The rows of each group together, in their original order within it.
  first_.assign(static_cast<std::size_t>(groups) + 1, 0);
  for (std::uint32_t g : group) ++first_[g + 1];
  std::partial_sum(first_.begin(), first_.end(), first_.begin());
  std::vector<std::size_t> at(first_.begin(), first_.end() - 1);
  rows_.rows.resize(n, d);
  rows_.owner.resize(static_cast<std::size_t>(n));
  const bool geometric = rows.radius_ratio.size() == static_cast<std::size_t>(n) &&
                         rows.radial_normal.size() == static_cast<std::size_t>(n);
  if (geometric) {
    rows_.radius_ratio.resize(static_cast<std::size_t>(n));
    rows_.radial_normal.resize(static_cast<std::size_t>(n));
  }
  for (Eigen::Index r = 0; r < n; ++r) {
    const std::size_t to = at[group[static_cast<std::size_t>(r)]]++;
    rows_.rows.row(static_cast<Eigen::Index>(to)) = rows.rows.row(r);
    rows_.owner[to] = rows.owner[static_cast<std::size_t>(r)];
    if (geometric) {
      rows_.radius_ratio[to] = rows.radius_ratio[static_cast<std::size_t>(r)];
      rows_.radial_normal[to] = rows.radial_normal[static_cast<std::size_t>(r)];
    }
  }
  centroid_norms_ = centroids_.rowwise().squaredNorm();
  row_norms_ = rows_.rows.rowwise().squaredNorm();
}

std::size_t CandidateIndex::MemoryUse() const {
  return static_cast<std::size_t>(rows_.rows.size() + centroids_.size() + centroid_norms_.size() + row_norms_.size()) *
             sizeof(float) +
         rows_.owner.capacity() * sizeof(std::uint32_t) + first_.capacity() * sizeof(std::size_t);
}

std::vector<std::vector<std::uint32_t>> CandidateIndex::NearestTargets(const CandidateQuery& query, int neighbors,
                                                                       int probes,
                                                                       const std::vector<char>* allowed) const {
  const RowMatrix& queries = *query.rows;
  const bool geometric = query.radius_ratio != nullptr && query.radial_normal != nullptr &&
                         !rows_.radius_ratio.empty() && !rows_.radial_normal.empty();
  const auto groups = static_cast<Eigen::Index>(this->groups());
  const Eigen::Index nq = queries.rows();
  std::vector<std::vector<std::uint32_t>> out(static_cast<std::size_t>(nq));
  if (groups == 0 || neighbors <= 0 || nq == 0) return out;
  const Eigen::Index p = probes <= 0 || probes >= groups ? groups : probes;
  // Each query's `p` nearest groups, then per group the queries that probe it. (|q|^2 is the
  // same for every group and row of a query: left out of the comparisons.)
  const RowMatrix to_centroids = -2.0f * (queries * centroids_.transpose());
  std::vector<std::vector<Eigen::Index>> probing(static_cast<std::size_t>(groups));
  std::vector<std::pair<float, Eigen::Index>> order(static_cast<std::size_t>(groups));
  for (Eigen::Index q = 0; q < nq; ++q) {
    for (Eigen::Index g = 0; g < groups; ++g)
      order[static_cast<std::size_t>(g)] = {to_centroids(q, g) + centroid_norms_[g], g};
    std::partial_sort(order.begin(), order.begin() + p, order.end());
    for (Eigen::Index i = 0; i < p; ++i)
      probing[static_cast<std::size_t>(order[static_cast<std::size_t>(i)].second)].push_back(q);
  }
  // Per query and target the nearest distance found: one product per group with every query
  // that probes it.
  std::vector<float> best(static_cast<std::size_t>(nq) * targets_, std::numeric_limits<float>::infinity());
  std::vector<std::vector<std::uint32_t>> touched(static_cast<std::size_t>(nq));
  RowMatrix probe, d;
  for (Eigen::Index g = 0; g < groups; ++g) {
    const std::vector<Eigen::Index>& qs = probing[static_cast<std::size_t>(g)];
    const auto r0 = static_cast<Eigen::Index>(first_[static_cast<std::size_t>(g)]);
    const auto r1 = static_cast<Eigen::Index>(first_[static_cast<std::size_t>(g) + 1]);
    if (qs.empty() || r1 == r0) continue;
    probe.resize(static_cast<Eigen::Index>(qs.size()), queries.cols());
    for (std::size_t i = 0; i < qs.size(); ++i) probe.row(static_cast<Eigen::Index>(i)) = queries.row(qs[i]);
    d.noalias() = -2.0f * (probe * rows_.rows.middleRows(r0, r1 - r0).transpose());  // queries by rows
    d.rowwise() += row_norms_.segment(r0, r1 - r0).transpose();
    for (std::size_t i = 0; i < qs.size(); ++i) {
      const Eigen::Index q = qs[i];
      const double qr = geometric ? (*query.radius_ratio)[static_cast<std::size_t>(q)] : 0;
      const double qn = geometric ? (*query.radial_normal)[static_cast<std::size_t>(q)] : 0;
      float* b = &best[static_cast<std::size_t>(q) * targets_];
      for (Eigen::Index r = 0; r < r1 - r0; ++r) {
        const auto row = static_cast<std::size_t>(r0 + r);
        const std::uint32_t t = rows_.owner[row];
        if (allowed != nullptr && !(*allowed)[t]) continue;
        if (geometric && (std::abs(qr - rows_.radius_ratio[row]) > query.max_radius ||
                          std::abs(qn - rows_.radial_normal[row]) > query.max_normal)) {
          continue;
        }
        const float v = d(static_cast<Eigen::Index>(i), r);
        if (std::isinf(b[t])) touched[static_cast<std::size_t>(q)].push_back(t);
        b[t] = std::min(b[t], v);
      }
    }
  }
  std::vector<std::pair<float, std::uint32_t>> found;
  for (Eigen::Index q = 0; q < nq; ++q) {
    const float* b = &best[static_cast<std::size_t>(q) * targets_];
    found.clear();
    for (std::uint32_t t : touched[static_cast<std::size_t>(q)]) found.emplace_back(b[t], t);
    const std::size_t k = std::min(found.size(), static_cast<std::size_t>(neighbors));
    std::partial_sort(found.begin(), found.begin() + static_cast<std::ptrdiff_t>(k), found.end());
    std::vector<std::uint32_t>& o = out[static_cast<std::size_t>(q)];
    for (std::size_t i = 0; i < k; ++i) o.push_back(found[i].second);
  }
  return out;
}

std::vector<std::uint32_t> ProposeCandidates(const std::vector<const CandidateIndex*>& indexes,
                                             const std::vector<CandidateQuery>& queries, std::size_t targets,
                                             int neighbors, int probes, std::size_t limit,
                                             const std::vector<char>* allowed, std::vector<double>* votes) {
  std::vector<double> local;
  std::vector<double>& weight = votes ? *votes : local;
  weight.assign(targets, 0.0);
  // (Measured on the PSB training set against plain counts and counts capped at k per scale:
  // rank-weighted votes kept the most of the exhaustive list's DCG; docs/benchmarks.md.)
  // The scales are independent: their nearest targets in parallel, the votes in scale order.
  std::vector<std::vector<std::vector<std::uint32_t>>> nearest(indexes.size());
  tbb::parallel_for(std::size_t{0}, indexes.size(), [&](std::size_t s) {
    nearest[s] = indexes[s]->NearestTargets(queries[s], neighbors, probes, allowed);
  });
  for (const auto& per_scale : nearest) {
    for (const std::vector<std::uint32_t>& list : per_scale) {
      for (std::size_t r = 0; r < list.size(); ++r) weight[list[r]] += 1.0 / (1.0 + static_cast<double>(r));
    }
  }
  std::vector<std::uint32_t> voted;
  for (std::uint32_t t = 0; t < targets; ++t) {
    if (weight[t] > 0) voted.push_back(t);
  }
  const std::size_t k = std::min(limit, voted.size());
  std::partial_sort(
      voted.begin(), voted.begin() + static_cast<std::ptrdiff_t>(k), voted.end(),
      [&](std::uint32_t a, std::uint32_t b) { return weight[a] != weight[b] ? weight[a] > weight[b] : a < b; });
  voted.resize(k);
  std::sort(voted.begin(), voted.end());
  return voted;
}

}  // namespace shapedb::index
