// Per-mesh time to compute SD+HSD+FSD (128 points x 4 scales by default) over a collection,
// with a per-stage breakdown, and the time of the global descriptors.
//
//   bench/run_describe_bench.sh [--limit N] [--points 128]
//   build/bench/bench_describe --cla F.cla --models DIR [--limit N] [--points N] [--global 1]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "shapedb/shapedb.h"

namespace fs = std::filesystem;

namespace {

double Percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const double idx = p * static_cast<double>(v.size() - 1);
  const auto lo = static_cast<std::size_t>(idx);
  const std::size_t hi = std::min(v.size() - 1, lo + 1);
  return v[lo] + (idx - static_cast<double>(lo)) * (v[hi] - v[lo]);
}

std::string ModelPath(const std::string& dir, const std::string& id) {
  const std::string stem = "m" + id;
  const fs::path a = fs::path(dir) / "db" / std::to_string(std::stoll(id) / 100) / stem / (stem + ".off");
  if (fs::exists(a)) return a.string();
  return (fs::path(dir) / std::to_string(std::stoll(id) / 100) / stem / (stem + ".off")).string();
}

}  // namespace

int main(int argc, char** argv) {
  std::string cla_path, models;
  int limit = 0, points = 128, global = 1;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i];
    if (a == "--cla")
      cla_path = argv[i + 1];
    else if (a == "--models")
      models = argv[i + 1];
    else if (a == "--limit")
      limit = std::stoi(argv[i + 1]);
    else if (a == "--points")
      points = std::stoi(argv[i + 1]);
    else if (a == "--global")
      global = std::stoi(argv[i + 1]);
  }
  if (cla_path.empty() || models.empty()) {
    std::fprintf(stderr, "usage: bench_describe --cla F.cla --models DIR [--limit N] [--points N] [--global 0|1]\n");
    return 2;
  }
  shapedb::Result<shapedb::Classification> cla = shapedb::ReadClassificationFile(cla_path);
  if (!cla.ok()) {
    std::fprintf(stderr, "%s\n", cla.status().ToString().c_str());
    return 1;
  }
  std::vector<std::string> ids = cla->ModelOrder();
  if (limit > 0 && static_cast<std::size_t>(limit) < ids.size()) {
    // An evenly spread subset, so every class is represented.
    std::vector<std::string> subset;
    for (int k = 0; k < limit; ++k)
      subset.push_back(ids[static_cast<std::size_t>(k) * ids.size() / static_cast<std::size_t>(limit)]);
    ids = subset;
  }
  shapedb::DescriptorOptions o;
  o.points = points;
  std::vector<double> total, rasterize, edt, gaussian, sampling, transform, global_s;
  for (std::size_t k = 0; k < ids.size(); ++k) {
    shapedb::Result<shapedb::ImportedMesh> m = shapedb::ReadMeshFile(ModelPath(models, ids[k]));
    if (!m.ok()) {
      std::fprintf(stderr, "%s\n", m.status().ToString().c_str());
      return 1;
    }
    shapedb::Result<shapedb::ShapeDescription> d = shapedb::Describe(m->mesh, o);
    if (!d.ok()) {
      std::fprintf(stderr, "model %s: %s\n", ids[k].c_str(), d.status().ToString().c_str());
      return 1;
    }
    total.push_back(d->timing.total);
    rasterize.push_back(d->timing.rasterize);
    edt.push_back(d->timing.edt);
    gaussian.push_back(d->timing.gaussian);
    sampling.push_back(d->timing.sampling);
    transform.push_back(d->timing.transform);
    if (global) {
      shapedb::Result<shapedb::GlobalDescriptors> g = shapedb::DescribeGlobal(m->mesh);
      if (g.ok()) global_s.push_back(g->seconds);
    }
    if ((k + 1) % 50 == 0) std::fprintf(stderr, "%zu/%zu meshes\n", k + 1, ids.size());
  }
  std::printf("%zu meshes, %d points x 4 scales, SD+HSD+FSD\n", ids.size(), points);
  std::printf("%-28s %10s %10s %10s\n", "stage (seconds per mesh)", "median", "p90", "mean");
  const auto row = [](const char* name, const std::vector<double>& v) {
    double mean = 0;
    for (double x : v) mean += x;
    mean /= static_cast<double>(std::max<std::size_t>(1, v.size()));
    std::printf("%-28s %10.4f %10.4f %10.4f\n", name, Percentile(v, 0.5), Percentile(v, 0.9), mean);
  };
  row("total (wall)", total);
  row("rasterize (wall)", rasterize);
  row("EDT (wall, 2 threads)", edt);
  row("Gaussian (wall)", gaussian);
  row("spherical sampling (cpu)", sampling);
  row("SH transform (cpu)", transform);
  if (global) row("GHSD+D2+Shells (wall)", global_s);
  return 0;
}
