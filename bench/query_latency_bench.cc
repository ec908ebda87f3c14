// Query latency on a built database (issues 5, 17): for a sample of stored classified meshes,
// QueryById with the base configuration (the query's descriptors already computed: its stored
// ones), exhaustive and with the candidate stage (the default), and in fast mode with 16 and
// 64 query features per scale; then end to end from the
// meshes' source files (QueryFile: read, validate, describe, compress, search). Prints the
// median and p90 in milliseconds and the descriptor type distinction runs on. The first query
// builds the in-memory feature index of the snapshot and is reported apart.
//
//   build/bench/bench_query_latency --db DB [--sample 50] [--files 20] [--seed 5] [--mode M]
//
// The candidates come from the inverted-file index probing 8 of its groups (the default); "every
// group" probes all, a scan of every stored feature, which is the exact index the groups stand
// in for.
//
// --mode exhaustive|candidates|scan|fast64|fast16 times that mode alone (for profiling; recall needs
// the exhaustive mode beside it).
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "bench/bench_util.h"
#include "engine/common/random.h"
#include "shapedb/shapedb.h"

namespace {

using shapedb::bench::Clock;
using shapedb::bench::Fail;
using shapedb::bench::Quantile;
double Ms(Clock::time_point t) { return 1e3 * shapedb::bench::Since(t); }

}  // namespace

int main(int argc, char** argv) {
  std::string path = ".data/psb.db";
  int sample = 50, files = 20;
  std::uint64_t seed = 5;
  std::string only;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i];
    if (a == "--db") path = argv[i + 1];
    if (a == "--sample") sample = std::stoi(argv[i + 1]);
    if (a == "--files") files = std::stoi(argv[i + 1]);
    if (a == "--seed") seed = std::stoull(argv[i + 1]);
    if (a == "--mode") only = argv[i + 1];
  }
  shapedb::Options o;
  o.create_if_missing = false;
  auto db = shapedb::Database::Open(path, o);
  if (!db.ok()) return Fail(db.status());
  const shapedb::DistinctionInfo info = (*db)->GetDistinctionInfo().value();
  if (!info.complete) {
    std::fprintf(stderr, "%s has no complete distinction (run shapedb build)\n", path.c_str());
    return 1;
  }
  std::vector<shapedb::MeshInfo> classified;
  for (const shapedb::MeshInfo& m : (*db)->List().value()) {
    if (!m.class_name.empty()) classified.push_back(m);
  }
  shapedb::engine::Rng rng(seed);
  for (std::size_t i = classified.size(); i > 1; --i) {
    std::swap(classified[i - 1],
              classified[static_cast<std::size_t>(rng.UniformInt(0, static_cast<std::int64_t>(i) - 1))]);
  }
  classified.resize(std::min(classified.size(), static_cast<std::size_t>(std::max(sample, files))));
  std::printf("%s: %s distinction, %zu meshes sampled\n", path.c_str(), shapedb::DescriptorTypeName(info.descriptor),
              classified.size());

  auto start = Clock::now();
  if (auto r = (*db)->QueryById(classified.front().id); !r.ok()) return Fail(r.status());
  std::printf("first query (builds the feature index): %.0f ms\n", Ms(start));

  struct Mode {
    const char* key;
    const char* name;
    shapedb::QueryOptions options;
  };
  std::vector<Mode> modes{{"exhaustive", "pds, exhaustive", {}},
                          {"candidates", "pds (candidates)", {}},
                          {"scan", "pds, every group", {}},
                          {"fast64", "fast, 64 features", {}},
                          {"fast16", "fast, 16 features", {}}};
  modes[0].options.exhaustive = true;
  modes[2].options.candidate_probes = 0;  // every group
  modes[3].options.fast = modes[4].options.fast = true;
  modes[3].options.fast_features = 64;
  modes[4].options.fast_features = 16;
  if (!only.empty()) {
    std::erase_if(modes, [&](const Mode& m) { return only != m.key; });
    if (modes.empty()) {
      std::fprintf(stderr, "--mode takes exhaustive, candidates, scan, fast64 or fast16\n");
      return 2;
    }
  }
  const bool with_recall = std::string(modes.front().key) == "exhaustive";
  std::printf("%-24s %10s %10s %10s %10s\n", "query by id", "median ms", "p90 ms", "candidates", "searched");
  std::vector<std::vector<shapedb::MeshId>> exhaustive_top;  // per sampled query, mode 0's top 10
  for (std::size_t m = 0; m < modes.size(); ++m) {
    std::vector<double> ms, candidates, searched, recall;
    for (int i = 0; i < sample && i < static_cast<int>(classified.size()); ++i) {
      start = Clock::now();
      auto r = (*db)->QueryById(classified[static_cast<std::size_t>(i)].id, modes[m].options);
      if (!r.ok()) return Fail(r.status());
      ms.push_back(Ms(start));
      candidates.push_back(static_cast<double>(r->candidates));
      searched.push_back(static_cast<double>(r->searched));
      std::vector<shapedb::MeshId> top;
      for (const shapedb::QueryMatch& q : r->matches) top.push_back(q.id);
      if (!with_recall) continue;
      if (m == 0) {
        exhaustive_top.push_back(top);
      } else {
        const std::vector<shapedb::MeshId>& want = exhaustive_top[static_cast<std::size_t>(i)];
        std::size_t hits = 0;
        for (shapedb::MeshId id : top) hits += std::count(want.begin(), want.end(), id);
        recall.push_back(want.empty() ? 1.0 : static_cast<double>(hits) / static_cast<double>(want.size()));
      }
    }
    double mean_recall = 0;
    for (double v : recall) mean_recall += v / static_cast<double>(recall.size());
    std::printf("%-24s %10.1f %10.1f %10.0f %10.0f", modes[m].name, Quantile(ms, 0.5), Quantile(ms, 0.9),
                Quantile(candidates, 0.5), Quantile(searched, 0.5));
    if (m > 0 && with_recall) std::printf("   recall@10 of the exhaustive top %.4f", mean_recall);
    std::printf("\n");
  }
  std::vector<double> ms, describe_ms;
  for (const shapedb::MeshInfo& m : classified) {
    if (static_cast<int>(ms.size()) >= files) break;
    if (m.source_path.empty() || !std::filesystem::exists(m.source_path)) continue;
    start = Clock::now();
    auto r = (*db)->QueryFile(m.source_path);
    if (!r.ok()) return Fail(r.status());
    ms.push_back(Ms(start));
    describe_ms.push_back(1000 * r->describe_seconds);
  }
  std::printf("%-24s %10.1f %10.1f   (%zu files)\n", "from the file, pds", Quantile(ms, 0.5), Quantile(ms, 0.9),
              ms.size());
  std::printf("%-24s %10.1f %10.1f   (read, describe, compress, RTDs)\n", "  of which describing",
              Quantile(describe_ms, 0.5), Quantile(describe_ms, 0.9));
  return 0;
}
