// R-nearest-meshes queries over one scale's compressed HSD descriptors of a built database:
// the cover tree against exact brute force (its twin, same distances) and FLANN (exact
// single kd-tree, and randomized kd-trees with a bounded number of checks), in one run.
// Also the index build time (what opening a maintained database costs per scale) and the
// time to insert and remove one mesh's descriptors.
//
//   build/bench/bench_index --db .data/psb.db [--scale 1.0] [--r 128] [--queries 300]
#include <flann/flann.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <string>
#include <unordered_set>
#include <vector>

#include "engine/common/random.h"
#include "index/nearest_index.h"
#include "shapedb/shapedb.h"

namespace {

using Clock = std::chrono::steady_clock;
double Since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0 : v[v.size() / 2];
}
double P90(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0 : v[std::min(v.size() - 1, v.size() * 9 / 10)];
}

// FLANN's answer to "the r nearest meshes other than `exclude`": k-nearest descriptors with k
// doubled until r distinct meshes are among them.
std::vector<shapedb::index::MeshNeighbor> FlannNearestMeshes(flann::Index<flann::L2<float>>& index, const float* q,
                                                             int d, const std::vector<shapedb::index::Label>& labels,
                                                             std::size_t r, std::uint64_t exclude,
                                                             const flann::SearchParams& params) {
  for (std::size_t k = 4 * r;; k *= 2) {
    k = std::min(k, labels.size());
    flann::Matrix<float> query(const_cast<float*>(q), 1, static_cast<std::size_t>(d));
    std::vector<std::vector<std::size_t>> idx;
    std::vector<std::vector<float>> dist;
    index.knnSearch(query, idx, dist, k, params);
    std::vector<shapedb::index::MeshNeighbor> out;
    std::unordered_set<std::uint64_t> seen;
    for (std::size_t i = 0; i < idx[0].size() && out.size() < r; ++i) {
      const auto& l = labels[idx[0][i]];
      if (l.mesh == exclude || !seen.insert(l.mesh).second) continue;
      out.push_back({std::sqrt(static_cast<double>(dist[0][i])), l.mesh, l.point});
    }
    if (out.size() >= r || k == labels.size()) return out;
  }
}

}  // namespace

int main(int argc, char** argv) {
  std::string path = ".data/psb.db";
  double scale = 1.0;
  std::size_t r = 128;
  int queries = 300;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i];
    if (a == "--db") path = argv[i + 1];
    if (a == "--scale") scale = std::stod(argv[i + 1]);
    if (a == "--r") r = std::stoul(argv[i + 1]);
    if (a == "--queries") queries = std::stoi(argv[i + 1]);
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
  // Every classified mesh's compressed HSD rows at this scale.
  std::vector<shapedb::index::Label> labels;
  std::vector<float> data;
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
    for (Eigen::Index p = 0; p < c.rows(); ++p) {
      labels.push_back({m.id, static_cast<std::uint32_t>(p)});
      for (Eigen::Index j = 0; j < c.cols(); ++j) data.push_back(static_cast<float>(c(p, j)));
    }
  }
  const std::size_t n = labels.size();
  std::printf("%zu descriptors of %d dimensions at scale %g; R = %zu nearest meshes; %d queries\n", n, d, scale, r,
              queries);

  auto tree = shapedb::index::NewCoverTree(d);
  auto brute = shapedb::index::NewBruteForceIndex(d);
  auto t0 = Clock::now();
  for (std::size_t i = 0; i < n; ++i) (void)tree->Insert(labels[i], &data[i * static_cast<std::size_t>(d)]);
  tree->Optimize();
  const double tree_build = Since(t0);
  for (std::size_t i = 0; i < n; ++i) (void)brute->Insert(labels[i], &data[i * static_cast<std::size_t>(d)]);
  flann::Matrix<float> dataset(data.data(), n, static_cast<std::size_t>(d));
  t0 = Clock::now();
  flann::Index<flann::L2<float>> exact_kd(dataset, flann::KDTreeSingleIndexParams(16));
  exact_kd.buildIndex();
  const double kd_build = Since(t0);
  t0 = Clock::now();
  flann::Index<flann::L2<float>> random_kd(dataset, flann::KDTreeIndexParams(4));
  random_kd.buildIndex();
  const double rkd_build = Since(t0);

  shapedb::engine::Rng rng(7);
  std::vector<double> t_tree, t_brute, t_kd, t_rkd;
  int mismatches = 0, kd_mismatches = 0;
  double rkd_recall = 0;
  std::vector<double> inside;     // share of all descriptors closer than the R-th mesh
  std::vector<double> evaluated;  // share of all descriptors whose distance the cover tree computed
  flann::SearchParams exact_params(flann::FLANN_CHECKS_UNLIMITED, 0.0f);
  flann::SearchParams approx_params(4096);
  for (int qi = 0; qi < queries; ++qi) {
    const auto i = static_cast<std::size_t>(rng.UniformInt(0, static_cast<std::int64_t>(n) - 1));
    const float* q = &data[i * static_cast<std::size_t>(d)];
    const std::uint64_t own = labels[i].mesh;
    const std::uint64_t before = tree->distance_evaluations();
    t0 = Clock::now();
    const auto a = tree->NearestMeshes(q, r, own, nullptr);
    t_tree.push_back(Since(t0));
    evaluated.push_back(static_cast<double>(tree->distance_evaluations() - before) / static_cast<double>(n));
    t0 = Clock::now();
    const auto b = brute->NearestMeshes(q, r, own, nullptr);
    t_brute.push_back(Since(t0));
    t0 = Clock::now();
    const auto c = FlannNearestMeshes(exact_kd, q, d, labels, r, own, exact_params);
    t_kd.push_back(Since(t0));
    t0 = Clock::now();
    const auto e = FlannNearestMeshes(random_kd, q, d, labels, r, own, approx_params);
    t_rkd.push_back(Since(t0));
    mismatches += a != b;
    if (!b.empty())
      inside.push_back(static_cast<double>(brute->Range(q, b.back().distance).size()) / static_cast<double>(n));
    std::unordered_set<std::uint64_t> truth, kd_meshes;
    for (const auto& x : b) truth.insert(x.mesh);
    for (const auto& x : c) kd_meshes.insert(x.mesh);
    kd_mismatches += kd_meshes != truth;
    std::size_t hit = 0;
    for (const auto& x : e) hit += truth.contains(x.mesh);
    rkd_recall += static_cast<double>(hit) / static_cast<double>(std::max<std::size_t>(b.size(), 1));
  }
  const double base = Median(t_brute);
  std::printf("%-34s %10s %10s %10s %12s\n", "index", "median ms", "p90 ms", "vs brute", "build s");
  std::printf("%-34s %10.2f %10.2f %9.2fx %12.2f\n", "brute force (exact)", 1e3 * base, 1e3 * P90(t_brute), 1.0, 0.0);
  std::printf("%-34s %10.2f %10.2f %9.2fx %12.2f\n", "cover tree (exact)", 1e3 * Median(t_tree), 1e3 * P90(t_tree),
              base / Median(t_tree), tree_build);
  std::printf("%-34s %10.2f %10.2f %9.2fx %12.2f\n", "FLANN single kd-tree (exact)", 1e3 * Median(t_kd),
              1e3 * P90(t_kd), base / Median(t_kd), kd_build);
  std::printf("%-34s %10.2f %10.2f %9.2fx %12.2f\n", "FLANN 4 random kd-trees, 4096 checks", 1e3 * Median(t_rkd),
              1e3 * P90(t_rkd), base / Median(t_rkd), rkd_build);
  std::printf(
      "cover tree answers differing from brute force: %d of %d; exact kd-tree mesh sets differing: %d; "
      "randomized kd-tree recall of the R meshes: %.3f\n",
      mismatches, queries, kd_mismatches, rkd_recall / queries);

  std::printf(
      "descriptors within the R-th nearest mesh's distance (each one any exact search must rule in or out "
      "individually unless a whole subtree lies beyond it): median %.1f %%, p90 %.1f %% of the %zu\n",
      100 * Median(inside), 100 * P90(inside), n);
  std::printf("descriptors whose distance the cover tree computed per query: median %.1f %%, p90 %.1f %%\n",
              100 * Median(evaluated), 100 * P90(evaluated));

  // Insert and remove one mesh's descriptors, for meshes picked at random.
  std::vector<double> t_remove, t_insert;
  for (int t = 0; t < 50; ++t) {
    const std::uint64_t mesh =
        labels[static_cast<std::size_t>(rng.UniformInt(0, static_cast<std::int64_t>(n) - 1))].mesh;
    std::vector<std::size_t> rows;
    for (std::size_t i = 0; i < n; ++i) {
      if (labels[i].mesh == mesh) rows.push_back(i);
    }
    t0 = Clock::now();
    for (std::size_t i : rows) (void)tree->Remove(labels[i]);
    t_remove.push_back(Since(t0));
    t0 = Clock::now();
    for (std::size_t i : rows) (void)tree->Insert(labels[i], &data[i * static_cast<std::size_t>(d)]);
    t_insert.push_back(Since(t0));
  }
  std::printf("cover tree, one mesh's descriptors: remove median %.2f ms, insert median %.2f ms (50 meshes)\n",
              1e3 * Median(t_remove), 1e3 * Median(t_insert));
  return mismatches == 0 ? 0 : 1;
}
