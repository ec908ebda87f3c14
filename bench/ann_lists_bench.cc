// Approximate retrieval lists, side by side (issue 37, item 1): for one scale's compressed
// descriptors of a built database, each descriptor's list of its R nearest other meshes found
// by an approximate nearest-neighbour index over every descriptor, against the exact lists
// (index/exact_lists.h, the oracle) on a sample of query descriptors. Each method reports its
// index build time, seconds per list, candidate meshes per mesh, recall@R (the share of the
// exact first R meshes among its first R) and the bytes it holds. Every method proposes each
// sampled mesh's candidate meshes (the meshes of each of its descriptors' k nearest
// descriptors) and its lists are then computed exactly against them, as the product does
// (index/approximate_lists.h), so only membership is approximate.
//
//   hnswlib HNSW through the product's index (index/approximate_lists.h; efConstruction 200):
//   the k = ef nearest descriptors of every stride-th point, ef and the stride swept (M 16);
//   faiss IVF-Flat (nlist = 4 sqrt(n), trained on 64 descriptors per list): k = 1024 nearest of every
//   8th point, nprobe swept.
//
// --copies C adds C perturbed copies of every mesh (Gaussian noise of --noise times each
// coordinate's standard deviation), so a collection C + 1 times the database's size is
// measured without describing geometry.
//
//   build/bench/bench_ann_lists --db .data/psb-base.db [--scale 1] [--r 128] [--meshes 24]
//       [--copies 0] [--noise 0.3] [--full 1] [--full-exact-up-to 4000]
//   (--meshes: how many meshes' lists are sampled; --full 1 also times every list of the scale,
//   approximate and, up to --full-exact-up-to meshes, exact)
#include <faiss/IndexFlat.h>
#include <faiss/IndexIVFFlat.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <unordered_map>
#include <unordered_set>
#include <vector>

#include "bench/bench_util.h"
#include "bench/scale_descriptors.h"
#include "engine/common/random.h"
#include "index/approximate_lists.h"
#include "index/exact_lists.h"
#include "shapedb/shapedb.h"

namespace {

using shapedb::bench::Clock;
using shapedb::bench::Quantile;
using shapedb::bench::Since;
using shapedb::index::MeshNeighbor;

struct Collection {
  int d = 0;
  std::vector<std::uint64_t> mesh_ids;             // per mesh
  std::vector<std::vector<float>> rows;            // per mesh, #P by d
  std::vector<std::uint64_t> mesh_of_row;          // per row of `flat`
  std::vector<std::uint32_t> point_of_row;
  std::vector<float> flat;                         // every row, mesh by mesh
};

}  // namespace

int main(int argc, char** argv) {
  std::string path = ".data/psb-base.db";
  double scale = 1.0;
  std::size_t r = 128;
  int sample_meshes = 24, copies = 0;
  double noise = 0.3;
  bool full = false;                      // also every list of the scale, as a build computes them
  std::size_t full_exact_up_to = 4000;    // meshes up to which the full exact lists are timed too
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i];
    if (a == "--db") path = argv[i + 1];
    if (a == "--scale") scale = std::stod(argv[i + 1]);
    if (a == "--r") r = std::stoul(argv[i + 1]);
    if (a == "--meshes") sample_meshes = std::stoi(argv[i + 1]);
    if (a == "--copies") copies = std::stoi(argv[i + 1]);
    if (a == "--noise") noise = std::stod(argv[i + 1]);
    if (a == "--full") full = std::stoi(argv[i + 1]) != 0;
    if (a == "--full-exact-up-to") full_exact_up_to = std::stoul(argv[i + 1]);
  }
  shapedb::Options o;
  o.create_if_missing = false;
  o.read_only = true;
  auto db = shapedb::Database::Open(path, o);
  if (!db.ok()) return shapedb::bench::Fail(db.status());
  shapedb::Result<shapedb::bench::ScaleDescriptors> loaded = shapedb::bench::LoadScaleDescriptors(**db, scale);
  if (!loaded.ok()) return shapedb::bench::Fail(loaded.status());
  Collection c;
  c.d = loaded->d;
  c.mesh_ids = std::move(loaded->mesh_ids);
  c.rows = std::move(loaded->rows);
  const std::size_t originals = c.rows.size();
  shapedb::engine::Rng rng(11);  // the copies' noise, then the sampled meshes
  {
    shapedb::bench::ScaleDescriptors copies_of{c.d, c.mesh_ids, c.rows};
    shapedb::bench::AddPerturbedCopies(&copies_of, copies, noise, &rng);
    c.mesh_ids = std::move(copies_of.mesh_ids);
    c.rows = std::move(copies_of.rows);
  }
  std::unordered_map<std::uint64_t, std::size_t> at;
  for (std::size_t m = 0; m < c.rows.size(); ++m) {
    at[c.mesh_ids[m]] = m;
    for (std::size_t p = 0; p * static_cast<std::size_t>(c.d) < c.rows[m].size(); ++p) {
      c.mesh_of_row.push_back(c.mesh_ids[m]);
      c.point_of_row.push_back(static_cast<std::uint32_t>(p));
    }
    c.flat.insert(c.flat.end(), c.rows[m].begin(), c.rows[m].end());
  }
  const std::size_t n = c.mesh_of_row.size();
  const auto d = static_cast<std::size_t>(c.d);
  std::printf("%zu meshes (%zu stored, %d perturbed copies at noise %g), %zu descriptors of %d dimensions at scale %g; "
              "R = %zu; the lists of %d sampled meshes' descriptors\n",
              c.rows.size(), originals, copies, noise, n, c.d, scale, r, sample_meshes);

  // The oracle: the exact lists of every descriptor of a sample of meshes.
  std::vector<std::size_t> sample;
  for (int q = 0; q < sample_meshes; ++q)
    sample.push_back(static_cast<std::size_t>(rng.UniformInt(0, static_cast<std::int64_t>(c.rows.size()) - 1)));
  std::vector<shapedb::index::MeshRows> all;
  for (std::size_t m = 0; m < c.rows.size(); ++m) all.push_back({c.mesh_ids[m], &c.rows[m]});
  std::vector<std::vector<std::vector<MeshNeighbor>>> exact(sample.size());
  std::size_t lists = 0;
  auto t0 = Clock::now();
  for (std::size_t q = 0; q < sample.size(); ++q) {
    exact[q] = shapedb::index::ExactMeshListsOf(c.rows[sample[q]], c.mesh_ids[sample[q]], all, c.d, r);
    lists += exact[q].size();
  }
  const double exact_per_list = Since(t0) / static_cast<double>(lists);
  std::printf("\n| method | index build s | s per list (2 cores) | candidates per mesh | recall@R (mean) | recall@R (p10) | index MB |\n");
  std::printf("|---|---|---|---|---|---|---|\n");
  std::printf("| exact (matrix products over every mesh) | 0 | %.6f | %zu | 1 | 1 | 0 |\n", exact_per_list, c.rows.size() - 1);

  // Lists of the sampled meshes from their candidates, exactly, with the recall of each list.
  auto measure = [&](const std::string& name, double build_s, double mb,
                     const std::function<std::vector<std::size_t>(std::size_t)>& candidates_of) {
    std::vector<double> rec;
    double candidates = 0;
    t0 = Clock::now();
    for (std::size_t q = 0; q < sample.size(); ++q) {
      const std::vector<std::size_t> cand = candidates_of(sample[q]);
      candidates += static_cast<double>(cand.size());
      std::vector<shapedb::index::MeshRows> targets;
      for (const std::size_t m : cand) targets.push_back(all[m]);
      const auto got = shapedb::index::ExactMeshListsOf(c.rows[sample[q]], c.mesh_ids[sample[q]], targets, c.d, r);
      for (std::size_t p = 0; p < got.size(); ++p) rec.push_back(shapedb::index::ListRecall(exact[q][p], got[p], r));
    }
    const double seconds = Since(t0);
    double mean = 0;
    for (double v : rec) mean += v;
    mean /= static_cast<double>(rec.size());
    std::printf("| %s | %.1f | %.6f | %.0f | %.4f | %.3f | %.0f |\n", name.c_str(), build_s,
                seconds / static_cast<double>(lists), candidates / static_cast<double>(sample.size()), mean,
                Quantile(rec, 0.1), mb);
    std::fflush(stdout);
  };

  // hnswlib, through the product's index (hnswlib's headers define globals, so one object
  // file of a program may include them): graph degrees and search breadths swept.
  {
    shapedb::index::ApproximateListOptions options;
    t0 = Clock::now();
    auto index = shapedb::index::ApproximateMeshListsIndex::Build(all, c.d, options);
    const double build_s = Since(t0);
    for (const auto& [breadth, stride] : std::vector<std::pair<int, int>>{
             {256, 1}, {512, 1}, {1024, 4}, {1024, 8}, {2048, 8}, {2048, 16}}) {
      index->set_search(breadth, stride);
      measure("hnswlib HNSW M 16, ef = k = " + std::to_string(breadth) + ", every " + std::to_string(stride) +
                  (stride == 1 ? "st" : "th") + " point",
              build_s, static_cast<double>(index->MemoryUse()) / 1e6, [&](std::size_t m) { return index->CandidatesOf(m); });
    }
  }
  // faiss IVF-Flat: the same candidates stage, each descriptor's k nearest descriptors proposed.
  {
    const auto nlist = static_cast<std::size_t>(4 * std::sqrt(static_cast<double>(n)));
    faiss::IndexFlatL2 coarse(static_cast<faiss::Index::idx_t>(d));
    faiss::IndexIVFFlat ivf(&coarse, d, nlist);
    t0 = Clock::now();
    // Trained on at most 64 rows per list, evenly spread (faiss's own advice is 30 to 256).
    const std::size_t train_rows = std::min(n, 64 * nlist), train_stride = n / train_rows;
    std::vector<float> train;
    for (std::size_t i = 0; i < train_rows; ++i)
      train.insert(train.end(), c.flat.begin() + static_cast<std::ptrdiff_t>(i * train_stride * d),
                   c.flat.begin() + static_cast<std::ptrdiff_t>((i * train_stride + 1) * d));
    ivf.train(static_cast<faiss::Index::idx_t>(train_rows), train.data());
    ivf.add(static_cast<faiss::Index::idx_t>(n), c.flat.data());
    const double build_s = Since(t0);
    const double mb = static_cast<double>(n * (d * sizeof(float) + sizeof(faiss::Index::idx_t)) + nlist * d * sizeof(float)) / 1e6;
    std::unordered_map<std::uint64_t, std::size_t> index_of;
    for (std::size_t m = 0; m < c.mesh_ids.size(); ++m) index_of[c.mesh_ids[m]] = m;
    const std::size_t kk = 1024, stride = 8;
    for (std::size_t nprobe : {8, 32, 128}) {
      ivf.nprobe = nprobe;
      measure("faiss IVF-Flat nlist " + std::to_string(nlist) + ", nprobe " + std::to_string(nprobe) +
                  ", k = 1024, every 8th point",
              build_s, mb, [&](std::size_t m) {
                std::vector<float> queries;
                for (std::size_t p = 0; p * d < c.rows[m].size(); p += stride)
                  queries.insert(queries.end(), c.rows[m].begin() + static_cast<std::ptrdiff_t>(p * d),
                                 c.rows[m].begin() + static_cast<std::ptrdiff_t>((p + 1) * d));
                const std::size_t rows = queries.size() / d;
                std::vector<float> dist(rows * kk);
                std::vector<faiss::Index::idx_t> ids(rows * kk);
                ivf.search(static_cast<faiss::Index::idx_t>(rows), queries.data(), static_cast<faiss::Index::idx_t>(kk),
                           dist.data(), ids.data());
                std::vector<char> seen(c.rows.size(), 0);
                seen[m] = 1;
                std::vector<std::size_t> out;
                for (const auto id : ids) {
                  if (id < 0) continue;
                  const std::size_t t = index_of.at(c.mesh_of_row[static_cast<std::size_t>(id)]);
                  if (!seen[t]) seen[t] = 1, out.push_back(t);
                }
                std::sort(out.begin(), out.end());
                return out;
              });
    }
  }
  // Every list of the scale (R + R/2 entries, as a maintained build keeps), the product's way
  // (graph built, candidates proposed, lists computed exactly against them) and exactly.
  if (full) {
    const std::size_t capacity = r + r / 2;
    std::vector<std::uint32_t> lengths(n);
    const auto emit = [&](std::size_t row, const std::vector<MeshNeighbor>& list) {
      lengths[row] = static_cast<std::uint32_t>(list.size());
    };
    t0 = Clock::now();
    shapedb::index::ApproximateMeshListsInto(all, c.d, capacity, shapedb::index::ApproximateListOptions{}, emit);
    const double approximate_s = Since(t0);
    double exact_s = -1;
    if (c.rows.size() <= full_exact_up_to) {
      t0 = Clock::now();
      shapedb::index::ExactMeshListsInto(all, c.d, capacity, emit);
      exact_s = Since(t0);
    }
    std::printf("\nevery list of the scale (%zu lists of %zu): approximate (defaults, graph included) %.1f s", n, capacity,
                approximate_s);
    if (exact_s >= 0) std::printf(", exact %.1f s (%.2fx)", exact_s, approximate_s / exact_s);
    std::printf("\n");
  }
  return 0;
}
