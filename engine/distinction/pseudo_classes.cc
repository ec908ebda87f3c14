#include "engine/distinction/pseudo_classes.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "engine/common/random.h"

namespace shapedb::engine {
namespace {

double SquaredDistance(const float* a, const float* b, Eigen::Index cols) {
  double s = 0;
  for (Eigen::Index c = 0; c < cols; ++c) {
    const double d = static_cast<double>(a[c]) - static_cast<double>(b[c]);
    s += d * d;
  }
  return s;
}

// Each row's nearest centroid (in parallel: rows are independent).
std::vector<int> AssignAll(const RowMatrixXf& rows, const RowMatrixXf& centroids) {
  std::vector<int> out(static_cast<std::size_t>(rows.rows()));
  tbb::parallel_for(tbb::blocked_range<Eigen::Index>(0, rows.rows(), 64), [&](const auto& range) {
    for (Eigen::Index r = range.begin(); r != range.end(); ++r) {
      out[static_cast<std::size_t>(r)] = NearestPseudoClass(centroids, rows.row(r).data(), rows.cols());
    }
  });
  return out;
}

}  // namespace

int PseudoClassCount(std::size_t n, const PseudoClassOptions& options) {
  const double per = options.meshes_per_class > 0 ? options.meshes_per_class : 1.0;
  const auto k = static_cast<long long>(std::llround(static_cast<double>(n) / per));
  return static_cast<int>(std::clamp<long long>(k, 2, std::max(2, options.max_classes)));
}

int NearestPseudoClass(const RowMatrixXf& centroids, const float* row, Eigen::Index cols) {
  if (centroids.rows() == 0 || centroids.cols() != cols) return -1;
  int best = 0;
  double best_d = std::numeric_limits<double>::infinity();
  for (Eigen::Index c = 0; c < centroids.rows(); ++c) {
    const double d = SquaredDistance(centroids.row(c).data(), row, cols);
    if (d < best_d) {
      best_d = d;
      best = static_cast<int>(c);
    }
  }
  return best;
}

RowMatrixXf FitPseudoClasses(const RowMatrixXf& rows, const PseudoClassOptions& options) {
  const Eigen::Index n = rows.rows(), cols = rows.cols();
  if (n < 2) return RowMatrixXf(0, cols);
  const int k = std::min<int>(PseudoClassCount(static_cast<std::size_t>(n), options), static_cast<int>(n));
  // k-means++: the first centre at random, each next one drawn with probability proportional to
  // the squared distance to the nearest centre so far.
  Rng rng(options.seed);
  RowMatrixXf centroids(k, cols);
  std::vector<double> nearest(static_cast<std::size_t>(n), std::numeric_limits<double>::infinity());
  Eigen::Index pick = static_cast<Eigen::Index>(rng.UniformInt(0, n - 1));
  for (int c = 0; c < k; ++c) {
    centroids.row(c) = rows.row(pick);
    double total = 0;
    for (Eigen::Index r = 0; r < n; ++r) {
      double& d = nearest[static_cast<std::size_t>(r)];
      d = std::min(d, SquaredDistance(rows.row(r).data(), centroids.row(c).data(), cols));
      total += d;
    }
    if (c + 1 == k) break;
    if (total <= 0) {
      // Every row coincides with a centre: the remaining centres repeat rows in order.
      pick = (pick + 1) % n;
      continue;
    }
    double target = rng.Uniform() * total;
    pick = n - 1;
    for (Eigen::Index r = 0; r < n; ++r) {
      target -= nearest[static_cast<std::size_t>(r)];
      if (target < 0) {
        pick = r;
        break;
      }
    }
  }
  // Lloyd's steps: assign, then move each centre to its rows' mean.
  std::vector<int> assigned = AssignAll(rows, centroids);
  for (int it = 0; it < options.iterations; ++it) {
    Eigen::MatrixXd sum = Eigen::MatrixXd::Zero(k, cols);
    std::vector<std::size_t> count(static_cast<std::size_t>(k), 0);
    for (Eigen::Index r = 0; r < n; ++r) {
      const int c = assigned[static_cast<std::size_t>(r)];
      sum.row(c) += rows.row(r).cast<double>();
      ++count[static_cast<std::size_t>(c)];
    }
    for (int c = 0; c < k; ++c) {
      if (count[static_cast<std::size_t>(c)] > 0) {
        centroids.row(c) = (sum.row(c) / static_cast<double>(count[static_cast<std::size_t>(c)])).cast<float>();
      }
    }
    std::vector<int> next = AssignAll(rows, centroids);
    const bool moved = next != assigned;
    assigned = std::move(next);
    if (!moved) break;
  }
  return centroids;
}

}  // namespace shapedb::engine
