// How well a maintained RTD prefix (distances at ranks 1, 2, 4, ..., R of a descriptor's
// retrieval list) predicts the ranks beyond R. Maintained distinction stores only the prefix;
// without a tail every distance past the R-th mesh maps to rank R, so C_rank saturates at 2R
// and the rank threshold of priority-driven search rejects nothing. RankToDifference
// extrapolates the tail with a power law fitted to the prefix (the number of meshes within
// distance d of a descriptor grows like d^m, m its local intrinsic dimension).
//
// For sampled descriptors of one scale it computes the exact full list, cuts the prefix at R,
// and compares the extrapolated rank at the true distances of ranks 2R, 4R, ..., n with the
// truth: median and p90 of |log2(predicted / true)|, for several fits and for saturation.
//
//   build/bench/bench_rtd_tail --db .data/psb.db [--scale 1.0] [--r 16,32,64,128] [--sample 2000]
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "bench/bench_util.h"
#include "engine/common/random.h"
#include "engine/distinction/rtd.h"
#include "index/exact_lists.h"
#include "shapedb/shapedb.h"

namespace {

using shapedb::bench::Quantile;

// Least-squares slope of ln(rank) over ln(distance) through the stored points with rank >= from.
double Slope(const std::vector<int>& ranks, const std::vector<float>& dist, int from) {
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  int n = 0;
  for (std::size_t i = 0; i < ranks.size(); ++i) {
    if (ranks[i] < from || dist[i] <= 0) continue;
    const double x = std::log(dist[i]), y = std::log(ranks[i]);
    sx += x, sy += y, sxx += x * x, sxy += x * y, ++n;
  }
  const double den = n * sxx - sx * sx;
  if (n < 2 || den <= 0) return 0;
  return (n * sxy - sx * sy) / den;
}

}  // namespace

int main(int argc, char** argv) {
  std::string path = ".data/psb.db", rs = "16,32,64,128";
  double scale = 1.0;
  int sample = 2000;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i];
    if (a == "--db") path = argv[i + 1];
    if (a == "--scale") scale = std::stod(argv[i + 1]);
    if (a == "--r") rs = argv[i + 1];
    if (a == "--sample") sample = std::stoi(argv[i + 1]);
  }
  shapedb::Options o;
  o.create_if_missing = false;
  auto db = shapedb::Database::Open(path, o);
  if (!db.ok()) {
    std::fprintf(stderr, "%s\n", db.status().ToString().c_str());
    return 1;
  }
  const std::vector<double> scales = (*db)->descriptor_config().scales;
  const auto k = static_cast<std::size_t>(std::find(scales.begin(), scales.end(), scale) - scales.begin());
  if (k == scales.size()) {
    std::fprintf(stderr, "the database has no scale %g\n", scale);
    return 1;
  }
  std::vector<std::uint64_t> ids;
  std::vector<std::vector<float>> rows;
  int d = 0;
  for (const shapedb::MeshInfo& m : (*db)->List().value()) {
    if (m.class_name.empty()) continue;
    const shapedb::StoredDescriptors s = (*db)->GetDescriptors(m.id).value();
    const shapedb::DescriptorMatrix& c = s.compressed[static_cast<int>(shapedb::DescriptorType::kHsd)][k];
    if (c.size() == 0) {
      std::fprintf(stderr, "mesh %s has no compressed descriptors (run shapedb build)\n", m.name.c_str());
      return 1;
    }
    d = static_cast<int>(c.cols());
    ids.push_back(m.id);
    std::vector<float> r;
    for (Eigen::Index p = 0; p < c.rows(); ++p) {
      for (Eigen::Index j = 0; j < c.cols(); ++j) r.push_back(static_cast<float>(c(p, j)));
    }
    rows.push_back(std::move(r));
  }
  std::vector<shapedb::index::MeshRows> meshes;
  for (std::size_t i = 0; i < ids.size(); ++i) meshes.push_back({ids[i], &rows[i]});
  // Sampled descriptors: random mesh, random point.
  shapedb::engine::Rng rng(6);
  std::map<std::size_t, std::vector<float>> queries_of;  // mesh index -> its sampled rows
  for (int s = 0; s < sample; ++s) {
    const auto i = static_cast<std::size_t>(rng.UniformInt(0, static_cast<std::int64_t>(ids.size()) - 1));
    const auto p = static_cast<std::size_t>(rng.UniformInt(0, static_cast<std::int64_t>(rows[i].size() / d) - 1));
    auto& q = queries_of[i];
    q.insert(q.end(), rows[i].begin() + static_cast<std::ptrdiff_t>(p * d),
             rows[i].begin() + static_cast<std::ptrdiff_t>((p + 1) * d));
  }
  std::vector<std::vector<float>> lists;  // sorted distances to every other mesh
  for (const auto& [i, q] : queries_of) {
    for (const auto& l : shapedb::index::ExactMeshListsOf(q, ids[i], meshes, d, ids.size())) {
      std::vector<float> dist;
      for (const auto& e : l) dist.push_back(static_cast<float>(e.distance));
      lists.push_back(std::move(dist));
    }
  }
  const int n = static_cast<int>(lists.front().size());
  std::printf("scale %g: %zu classified meshes, %zu sampled descriptors, %d-d, lists of %d\n", scale, ids.size(),
              lists.size(), d, n);
  std::printf("error |log2(predicted rank / true rank)| at true ranks 2R .. n, median / p90\n");
  std::printf("%5s %16s %16s %16s %16s %16s\n", "R", "saturated", "fit last 2", "fit >= R/8", "fit all",
              "RankToDifference");
  std::stringstream list(rs);
  std::string item;
  while (std::getline(list, item, ',')) {
    const int r = std::stoi(item);
    if (r >= n) continue;
    std::vector<std::vector<double>> err(5);
    for (const auto& full : lists) {
      const std::vector<int> ranks = shapedb::engine::RtdRanks(r);
      std::vector<float> prefix;
      for (int x : ranks) prefix.push_back(full[static_cast<std::size_t>(x - 1)]);
      const shapedb::engine::RankToDifference rtd(ranks, prefix, n);
      const double slopes[3] = {Slope(ranks, prefix, r / 2), Slope(ranks, prefix, std::max(1, r / 8)),
                                Slope(ranks, prefix, 1)};
      for (int t = 2 * r;; t = std::min(2 * t, n)) {
        const double dt = full[static_cast<std::size_t>(t - 1)];
        const auto e = [&](double pred) {
          return std::fabs(std::log2(std::clamp(pred, 1.0, static_cast<double>(n)) / t));
        };
        err[0].push_back(e(r));
        for (int f = 0; f < 3; ++f) {
          const double m = slopes[f];
          err[1 + static_cast<std::size_t>(f)].push_back(
              e(m > 0 && prefix.back() > 0 ? r * std::pow(dt / prefix.back(), m) : n));
        }
        err[4].push_back(e(rtd.Rank(dt)));
        if (t == n) break;
      }
    }
    std::printf("%5d", r);
    for (const auto& v : err) std::printf(" %7.2f / %6.2f", Quantile(v, 0.5), Quantile(v, 0.9));
    std::printf("\n");
  }
  return 0;
}
