// Leave-one-out retrieval on a classified collection with the global baselines GHSD, D2 and
// Shells (L2 distances), scored exactly as the Princeton Shape Benchmark defines.
//
//   bench/run_global_baselines.sh
//   build/bench/bench_global_baselines --cla F.cla --models DIR
#include <algorithm>
#include <atomic>
#include <cstdio>
#include <filesystem>
#include <thread>
#include <vector>

#include "engine/eval/benchmark.h"
#include "shapedb/shapedb.h"

namespace fs = std::filesystem;

namespace {

std::string ModelPath(const std::string& dir, const std::string& id) {
  const std::string stem = "m" + id;
  const fs::path a = fs::path(dir) / "db" / std::to_string(std::stoll(id) / 100) / stem / (stem + ".off");
  if (fs::exists(a)) return a.string();
  return (fs::path(dir) / std::to_string(std::stoll(id) / 100) / stem / (stem + ".off")).string();
}

std::vector<float> L2Matrix(const std::vector<Eigen::VectorXf>& rows) {
  const std::size_t n = rows.size();
  std::vector<float> m(n * n);
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t j = 0; j < n; ++j) m[i * n + j] = (rows[i] - rows[j]).norm();
  }
  return m;
}

}  // namespace

int main(int argc, char** argv) {
  std::string cla_path, models;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i];
    if (a == "--cla")
      cla_path = argv[i + 1];
    else if (a == "--models")
      models = argv[i + 1];
  }
  if (cla_path.empty() || models.empty()) {
    std::fprintf(stderr, "usage: bench_global_baselines --cla F.cla --models DIR\n");
    return 2;
  }
  const shapedb::Classification cla = shapedb::ReadClassificationFile(cla_path).value();
  const std::vector<std::string> ids = cla.ModelOrder();
  std::vector<shapedb::GlobalDescriptors> g(ids.size());
  std::vector<double> seconds(ids.size());
  std::atomic<std::size_t> next{0};
  std::atomic<bool> failed{false};
  std::vector<std::thread> workers;
  for (int t = 0; t < 2; ++t) {
    workers.emplace_back([&] {
      for (std::size_t k = next++; k < ids.size(); k = next++) {
        shapedb::Result<shapedb::ImportedMesh> m = shapedb::ReadMeshFile(ModelPath(models, ids[k]));
        shapedb::Result<shapedb::GlobalDescriptors> d =
            m.ok() ? shapedb::DescribeGlobal(m->mesh) : shapedb::Result<shapedb::GlobalDescriptors>(m.status());
        if (!d.ok()) {
          std::fprintf(stderr, "model %s: %s\n", ids[k].c_str(), d.status().ToString().c_str());
          failed = true;
          continue;
        }
        g[k] = *d;
        seconds[k] = d->seconds;
      }
    });
  }
  for (auto& w : workers) w.join();
  if (failed) return 1;
  std::sort(seconds.begin(), seconds.end());
  std::printf("%zu models; GHSD+D2+Shells per mesh: median %.4f s, p90 %.4f s (2 meshes at a time)\n", ids.size(),
              seconds[seconds.size() / 2], seconds[seconds.size() * 9 / 10]);
  std::printf("%-8s %7s %7s %7s %7s %7s   (micro-averaged %%, leave-one-out)\n", "method", "NN", "1-Tier", "2-Tier",
              "E", "DCG");
  for (int method = 0; method < 3; ++method) {
    std::vector<Eigen::VectorXf> rows;
    for (const auto& d : g) rows.push_back(method == 0 ? d.ghsd : method == 1 ? d.d2 : d.shells);
    const shapedb::engine::BenchmarkResult r = shapedb::engine::EvaluateDistanceMatrix(L2Matrix(rows), cla).value();
    std::printf("%-8s %7.1f %7.1f %7.1f %7.1f %7.1f   macro DCG %.1f\n",
                method == 0   ? "GHSD"
                : method == 1 ? "D2"
                              : "Shells",
                100 * r.micro.nearest_neighbor, 100 * r.micro.first_tier, 100 * r.micro.second_tier,
                100 * r.micro.e_measure, 100 * r.micro.dcg, 100 * r.macro.dcg);
  }
  return 0;
}
