// Imports a classified collection (by default the PSB training set) into fresh databases
// and reports models/s and storage per mesh, as medians over several runs.
//
//   bench/run_import_bench.sh            (unpacks the PSB training set, then runs this)
//   build/bench/bench_import --cla F.cla --models DIR [--runs 3] [--threads 0]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "shapedb/shapedb.h"

namespace fs = std::filesystem;

namespace {

std::uint64_t DirectoryBytes(const fs::path& dir) {
  std::uint64_t total = 0;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    if (e.is_regular_file()) total += e.file_size();
  }
  return total;
}

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
}

}  // namespace

int main(int argc, char** argv) {
  std::string cla, models, scratch = "build/bench-import-db";
  int runs = 3, threads = 0, build = 0, points = 128;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i];
    if (a == "--cla")
      cla = argv[i + 1];
    else if (a == "--models")
      models = argv[i + 1];
    else if (a == "--runs")
      runs = std::stoi(argv[i + 1]);
    else if (a == "--threads")
      threads = std::stoi(argv[i + 1]);
    else if (a == "--scratch")
      scratch = argv[i + 1];
    else if (a == "--build")
      build = std::stoi(argv[i + 1]);
    else if (a == "--points")
      points = std::stoi(argv[i + 1]);
  }
  if (cla.empty() || models.empty()) {
    std::fprintf(stderr, "usage: bench_import --cla F.cla --models DIR [--runs N] [--threads T] [--scratch DIR]\n");
    return 2;
  }
  std::vector<double> seconds, per_second, mb_per_mesh;
  std::uint64_t inserted = 0;
  std::size_t failures = 0;
  for (int r = 0; r < runs; ++r) {
    fs::remove_all(scratch);
    double import_seconds = 0;
    const auto start = std::chrono::steady_clock::now();
    shapedb::ImportReport report;
    {
      shapedb::Options options;
      options.descriptors.emplace();
      options.descriptors->points = points;
      shapedb::Result<std::unique_ptr<shapedb::Database>> db = shapedb::Database::Open(scratch, options);
      if (!db.ok()) {
        std::fprintf(stderr, "%s\n", db.status().ToString().c_str());
        return 1;
      }
      shapedb::ImportOptions o;
      o.threads = threads;
      shapedb::Result<shapedb::ImportReport> rep = (*db)->ImportCollection(cla, models, o);
      if (!rep.ok()) {
        std::fprintf(stderr, "%s\n", rep.status().ToString().c_str());
        return 1;
      }
      report = *rep;
      import_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      if (build) {
        const auto build_start = std::chrono::steady_clock::now();
        shapedb::Result<shapedb::BuildReport> b = (*db)->Build();
        if (!b.ok()) {
          std::fprintf(stderr, "%s\n", b.status().ToString().c_str());
          return 1;
        }
        std::printf("build: fit %.1f s, compress %.1f s (total %.1f s)\n", b->fit_seconds, b->compress_seconds,
                    std::chrono::duration<double>(std::chrono::steady_clock::now() - build_start).count());
      }
      // Logical bytes per mesh, by kind of record.
      std::map<std::string, double> kinds;
      double total_bytes = 0;
      const auto meshes = (*db)->List().value();
      for (const auto& m : meshes) {
        for (const auto& item : (*db)->MeshStorage(m.id).value()) {
          kinds[item.what] += static_cast<double>(item.bytes);
          total_bytes += static_cast<double>(item.bytes);
        }
      }
      std::printf("logical storage per mesh: %.3f MB =", total_bytes / 1e6 / static_cast<double>(meshes.size()));
      for (const auto& [what, bytes] : kinds)
        std::printf(" %s %.3f", what.c_str(), bytes / 1e6 / static_cast<double>(meshes.size()));
      std::printf("\n");
    }  // closing flushes the memtables, so the size below is what stays on disk
    const double s = import_seconds;
    inserted = report.inserted;
    failures = report.failures.size();
    for (const shapedb::ImportFailure& f : report.failures)
      std::fprintf(stderr, "failed: %s: %s\n", f.source.c_str(), f.error.ToString().c_str());
    seconds.push_back(s);
    per_second.push_back(static_cast<double>(report.inserted) / s);
    mb_per_mesh.push_back(static_cast<double>(DirectoryBytes(scratch)) / 1e6 /
                          static_cast<double>(std::max<std::uint64_t>(1, report.inserted)));
    std::printf("run %d: %llu models in %.2f s = %.0f models/s, %.3f MB on disk per mesh\n", r + 1,
                static_cast<unsigned long long>(report.inserted), s, per_second.back(), mb_per_mesh.back());
  }
  std::printf("median over %d runs: %llu models imported, %zu failures, %.2f s, %.0f models/s, %.3f MB/mesh on disk\n",
              runs, static_cast<unsigned long long>(inserted), failures, Median(seconds), Median(per_second),
              Median(mb_per_mesh));
  fs::remove_all(scratch);
  return failures == 0 ? 0 : 1;
}
