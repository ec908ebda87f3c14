#include "index/candidate_index.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

namespace shapedb::index {
namespace {

using RowMatrix = CandidateMatrix;

constexpr int kLloydSteps = 8;
constexpr Eigen::Index kBlock = 4096;

// The nearest centroid of every row (the lower one on ties), by |c|^2 - 2 r.c in blocks: the
// k-means' steps on its sample, which every database and rank fits on the same matrix (one
// matrix product per block is the fast way; its sums' order depends on the layout, which is why
// the index's own distances below do not use it).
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

// out[j] = sum over k < d of a[k] * b[k * n + j], for j < n: every sum taken in the order of k,
// one rounding per product and per addition (this file is compiled without contraction into
// fused multiply-adds), so that out[j] depends on a and column j only, not on n, j or the
// alignment: the same row gives the same distance in any index that holds it.
void ProductsInOrder(const float* a, const float* b, Eigen::Index d, Eigen::Index n, float* out) {
  std::fill(out, out + n, 0.0f);
  for (Eigen::Index k = 0; k < d; ++k) {
    const float ak = a[k];
    const float* bk = b + k * n;
    for (Eigen::Index j = 0; j < n; ++j) out[j] += ak * bk[j];
  }
}

// |v|^2 summed in order, as ProductsInOrder sums.
float SquaredNormInOrder(const float* v, Eigen::Index d) {
  float s = 0.0f;
  for (Eigen::Index k = 0; k < d; ++k) s += v[k] * v[k];
  return s;
}

}  // namespace

std::size_t CandidateGroups(std::size_t rows) {
  return rows == 0 ? 0 : static_cast<std::size_t>(std::max<double>(1.0, std::round(std::sqrt(static_cast<double>(rows)))));
}

// (i * rows stays below 256 rows^1.5: no overflow below 10^11 rows.)
std::vector<std::size_t> CentroidSample(std::size_t rows) {
  const std::size_t m = std::min(rows, kCentroidSamplePerGroup * CandidateGroups(rows));
  std::vector<std::size_t> out(m);
  for (std::size_t i = 0; i < m; ++i) out[i] = i * rows / m;  // every row when m == rows
  return out;
}

CandidateMatrix FitCentroids(const CandidateMatrix& sample, std::size_t groups_wanted) {
  const Eigen::Index n = sample.rows(), d = sample.cols();
  const auto groups = static_cast<Eigen::Index>(n == 0 ? 0 : groups_wanted);
  RowMatrix centroids(groups, d);
  for (Eigen::Index g = 0; g < groups; ++g) centroids.row(g) = sample.row(g * n / groups);
  for (int step = 0; step < kLloydSteps && groups > 0; ++step) {
    const std::vector<std::uint32_t> group = Assign(sample, centroids);
    RowMatrix sum = RowMatrix::Zero(groups, d);
    std::vector<Eigen::Index> count(static_cast<std::size_t>(groups), 0);
    for (Eigen::Index r = 0; r < n; ++r) {
      sum.row(group[static_cast<std::size_t>(r)]) += sample.row(r);
      ++count[group[static_cast<std::size_t>(r)]];
    }
    // An empty group keeps its centroid.
    for (Eigen::Index g = 0; g < groups; ++g) {
      if (count[static_cast<std::size_t>(g)] > 0) {
        centroids.row(g) = sum.row(g) / static_cast<float>(count[static_cast<std::size_t>(g)]);
      }
    }
  }
  return centroids;
}

namespace {

RowMatrix CentroidsOf(const CandidateRows& rows) {
  const std::vector<std::size_t> sample = CentroidSample(static_cast<std::size_t>(rows.rows.rows()));
  RowMatrix m(static_cast<Eigen::Index>(sample.size()), rows.rows.cols());
  for (std::size_t i = 0; i < sample.size(); ++i) m.row(static_cast<Eigen::Index>(i)) = rows.rows.row(static_cast<Eigen::Index>(sample[i]));
  return FitCentroids(m, CandidateGroups(static_cast<std::size_t>(rows.rows.rows())));
}

}  // namespace

CandidateIndex::CandidateIndex(const CandidateRows& rows, std::size_t targets)
    : CandidateIndex(rows, targets, CentroidsOf(rows)) {}

CandidateIndex::CandidateIndex(const CandidateRows& rows, std::size_t targets, CandidateMatrix centroids)
    : dimension_(rows.rows.cols()), targets_(targets), centroids_(std::move(centroids)) {
  const Eigen::Index n = rows.rows.rows(), d = dimension_;
  if (centroids_.cols() != d) centroids_.resize(0, d);  // a caller's mistake: no groups
  centroid_columns_.resize(static_cast<std::size_t>(centroids_.rows() * d));
  centroid_norms_.resize(static_cast<std::size_t>(centroids_.rows()));
  for (Eigen::Index g = 0; g < centroids_.rows(); ++g) {
    for (Eigen::Index k = 0; k < d; ++k) centroid_columns_[static_cast<std::size_t>(k * centroids_.rows() + g)] = centroids_(g, k);
    centroid_norms_[static_cast<std::size_t>(g)] = SquaredNormInOrder(centroids_.row(g).data(), d);
  }
  const Eigen::Index kept = n == 0 ? 0 : centroids_.rows();
  // Each row's nearest centroid (the lower one on ties), rows in parallel.
  std::vector<std::uint32_t> group(static_cast<std::size_t>(kept > 0 ? n : 0), 0);
  if (kept > 0) {
    tbb::parallel_for(tbb::blocked_range<Eigen::Index>(0, n, 256), [&](const tbb::blocked_range<Eigen::Index>& range) {
      std::vector<float> dot(static_cast<std::size_t>(kept));
      for (Eigen::Index r = range.begin(); r < range.end(); ++r) {
        ProductsInOrder(rows.rows.row(r).data(), centroid_columns_.data(), d, kept, dot.data());
        std::size_t best = 0;
        float best_value = std::numeric_limits<float>::infinity();
        for (std::size_t g = 0; g < dot.size(); ++g) {
          const float v = centroid_norms_[g] - 2.0f * dot[g];
          if (v < best_value) best_value = v, best = g;
        }
        group[static_cast<std::size_t>(r)] = static_cast<std::uint32_t>(best);
      }
    });
  }
  // The rows of each group together, in their original order within it, stored transposed.
  first_.assign(static_cast<std::size_t>(kept) + 1, 0);
  for (std::uint32_t g : group) ++first_[g + 1];
  std::partial_sum(first_.begin(), first_.end(), first_.begin());
  std::vector<std::size_t> at(first_.begin(), first_.end() - 1);
  const std::size_t rows_kept = group.size();
  owner_.resize(rows_kept);
  columns_.resize(rows_kept * static_cast<std::size_t>(d));
  row_norms_.resize(rows_kept);
  const bool geometric = rows.radius_ratio.size() == static_cast<std::size_t>(n) &&
                         rows.radial_normal.size() == static_cast<std::size_t>(n);
  if (geometric) {
    radius_ratio_.resize(rows_kept);
    radial_normal_.resize(rows_kept);
  }
  for (std::size_t r = 0; r < rows_kept; ++r) {
    const std::uint32_t g = group[r];
    const std::size_t to = at[g]++;
    const std::size_t size = first_[g + 1] - first_[g], offset = first_[g] * static_cast<std::size_t>(d);
    const float* row = rows.rows.row(static_cast<Eigen::Index>(r)).data();
    for (Eigen::Index k = 0; k < d; ++k) columns_[offset + static_cast<std::size_t>(k) * size + (to - first_[g])] = row[k];
    row_norms_[to] = SquaredNormInOrder(row, d);
    owner_[to] = rows.owner[r];
    if (geometric) {
      radius_ratio_[to] = rows.radius_ratio[r];
      radial_normal_[to] = rows.radial_normal[r];
    }
  }
}

std::size_t CandidateIndex::MemoryUse() const {
  return (columns_.capacity() + static_cast<std::size_t>(centroids_.size()) + centroid_columns_.capacity() +
          centroid_norms_.capacity() + row_norms_.capacity() + radius_ratio_.capacity() +
          radial_normal_.capacity()) *
             sizeof(float) +
         owner_.capacity() * sizeof(std::uint32_t) + first_.capacity() * sizeof(std::size_t);
}

std::vector<std::vector<std::uint32_t>> CandidateIndex::NearestTargets(const CandidateQuery& query, int neighbors,
                                                                       int probes,
                                                                       const std::vector<char>* allowed) const {
  const std::vector<std::vector<ScoredTarget>> scored = NearestScoredTargets(query, neighbors, probes, allowed);
  std::vector<std::vector<std::uint32_t>> out(scored.size());
  for (std::size_t q = 0; q < scored.size(); ++q) {
    for (const ScoredTarget& t : scored[q]) out[q].push_back(t.target);
  }
  return out;
}

std::vector<std::vector<ScoredTarget>> CandidateIndex::NearestScoredTargets(const CandidateQuery& query,
                                                                            int neighbors, int probes,
                                                                            const std::vector<char>* allowed) const {
  const RowMatrix& queries = *query.rows;
  const bool geometric = query.radius_ratio != nullptr && query.radial_normal != nullptr &&
                         !radius_ratio_.empty() && !radial_normal_.empty();
  const auto groups = static_cast<Eigen::Index>(this->groups());
  const Eigen::Index nq = queries.rows(), d = dimension_;
  std::vector<std::vector<ScoredTarget>> out(static_cast<std::size_t>(nq));
  if (groups == 0 || neighbors <= 0 || nq == 0) return out;
  const Eigen::Index p = probes <= 0 || probes >= groups ? groups : probes;
  // Each query's `p` nearest groups, then per group the queries that probe it. (|q|^2 is the
  // same for every group and row of a query: left out of the comparisons.)
  std::vector<std::vector<Eigen::Index>> probing(static_cast<std::size_t>(groups));
  std::vector<std::pair<float, Eigen::Index>> order(static_cast<std::size_t>(groups));
  std::vector<float> dot(static_cast<std::size_t>(groups));
  for (Eigen::Index q = 0; q < nq; ++q) {
    ProductsInOrder(queries.row(q).data(), centroid_columns_.data(), d, groups, dot.data());
    for (Eigen::Index g = 0; g < groups; ++g)
      order[static_cast<std::size_t>(g)] = {centroid_norms_[static_cast<std::size_t>(g)] - 2.0f * dot[static_cast<std::size_t>(g)], g};
    std::partial_sort(order.begin(), order.begin() + p, order.end());
    for (Eigen::Index i = 0; i < p; ++i)
      probing[static_cast<std::size_t>(order[static_cast<std::size_t>(i)].second)].push_back(q);
  }
  // Per query and target the nearest distance found, group by group.
  std::vector<float> best(static_cast<std::size_t>(nq) * targets_, std::numeric_limits<float>::infinity());
  std::vector<std::vector<std::uint32_t>> touched(static_cast<std::size_t>(nq));
  std::vector<float> products;
  for (Eigen::Index g = 0; g < groups; ++g) {
    const std::vector<Eigen::Index>& qs = probing[static_cast<std::size_t>(g)];
    const std::size_t r0 = first_[static_cast<std::size_t>(g)], r1 = first_[static_cast<std::size_t>(g) + 1];
    if (qs.empty() || r1 == r0) continue;
    const auto size = static_cast<Eigen::Index>(r1 - r0);
    products.resize(r1 - r0);
    for (const Eigen::Index q : qs) {
      ProductsInOrder(queries.row(q).data(), columns_.data() + r0 * static_cast<std::size_t>(d), d, size, products.data());
      const double qr = geometric ? (*query.radius_ratio)[static_cast<std::size_t>(q)] : 0;
      const double qn = geometric ? (*query.radial_normal)[static_cast<std::size_t>(q)] : 0;
      float* b = &best[static_cast<std::size_t>(q) * targets_];
      for (std::size_t r = 0; r < r1 - r0; ++r) {
        const std::size_t row = r0 + r;
        const std::uint32_t t = owner_[row];
        if (allowed != nullptr && !(*allowed)[t]) continue;
        if (geometric && (std::abs(qr - radius_ratio_[row]) > query.max_radius ||
                          std::abs(qn - radial_normal_[row]) > query.max_normal)) {
          continue;
        }
        const float v = row_norms_[row] - 2.0f * products[r];
        if (std::isinf(b[t])) touched[static_cast<std::size_t>(q)].push_back(t);
        b[t] = std::min(b[t], v);
      }
    }
  }
  for (Eigen::Index q = 0; q < nq; ++q) {
    const float* b = &best[static_cast<std::size_t>(q) * targets_];
    std::vector<ScoredTarget>& found = out[static_cast<std::size_t>(q)];
    for (std::uint32_t t : touched[static_cast<std::size_t>(q)]) found.push_back(ScoredTarget{b[t], t});
    const std::size_t k = std::min(found.size(), static_cast<std::size_t>(neighbors));
    std::partial_sort(found.begin(), found.begin() + static_cast<std::ptrdiff_t>(k), found.end());
    found.resize(k);
  }
  return out;
}

std::vector<std::uint32_t> ProposeCandidates(const std::vector<const CandidateIndex*>& indexes,
                                             const std::vector<CandidateQuery>& queries, std::size_t targets,
                                             int neighbors, int probes, std::size_t limit,
                                             const std::vector<char>* allowed, std::vector<double>* votes) {
  // (Measured on the PSB training set against plain counts and counts capped at k per scale:
  // rank-weighted votes kept the most of the exhaustive list's DCG; docs/benchmarks.md.)
  // The scales are independent: their nearest targets in parallel, the votes in scale order.
  std::vector<std::vector<std::vector<std::uint32_t>>> nearest(indexes.size());
  tbb::parallel_for(std::size_t{0}, indexes.size(), [&](std::size_t s) {
    nearest[s] = indexes[s]->NearestTargets(queries[s], neighbors, probes, allowed);
  });
  return VoteForCandidates(nearest, targets, limit, votes);
}

std::vector<std::uint32_t> VoteForCandidates(const std::vector<std::vector<std::vector<std::uint32_t>>>& nearest,
                                             std::size_t targets, std::size_t limit, std::vector<double>* votes) {
  std::vector<double> local;
  std::vector<double>& weight = votes ? *votes : local;
  weight.assign(targets, 0.0);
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
