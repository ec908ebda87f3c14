// Imports a classified collection (by default the PSB training set) into fresh databases
// and reports models/s and storage per mesh, as medians over several runs.
//
//   bench/run_import_bench.sh            (unpacks the PSB training set, then runs this)
//   build/bench/bench_import --cla F.cla --models DIR [--runs 3] [--threads 0]
//                            [--fit-bases-from N] [--build 0|1|2]
//
// --fit-bases-from: ImportOptions::fit_bases_from (default its default; 0: the build fits the
// bases and describes every mesh's FSD again). --build 1 builds after the import; --build 2
// runs only the build's PCA part (fit and compress; the build is cancelled when it is done),
// which is what the import's own fit saves. Both print every basis's explained variance, and
// --build 1 a digest of every mesh's compressed descriptors (equal between two runs when they
// are bit for bit).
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
  int fit_bases_from = shapedb::ImportOptions{}.fit_bases_from;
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
    else if (a == "--fit-bases-from")
      fit_bases_from = std::stoi(argv[i + 1]);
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
      o.fit_bases_from = fit_bases_from;
      shapedb::Result<shapedb::ImportReport> rep = (*db)->ImportCollection(cla, models, o);
      if (!rep.ok()) {
        std::fprintf(stderr, "%s\n", rep.status().ToString().c_str());
        return 1;
      }
      report = *rep;
      import_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      std::printf("import: %.1f s, bases fitted on %llu meshes\n", import_seconds,
                  static_cast<unsigned long long>(report.bases_fitted_on));
      if (build == 1) {
        const auto build_start = std::chrono::steady_clock::now();
        shapedb::Result<shapedb::BuildReport> b = (*db)->Build();
        if (!b.ok()) {
          std::fprintf(stderr, "%s\n", b.status().ToString().c_str());
          return 1;
        }
        std::printf("build: fit %.1f s, compress %.1f s, %llu meshes described again (total %.1f s)\n",
                    b->fit_seconds, b->compress_seconds, static_cast<unsigned long long>(b->meshes_compressed),
                    std::chrono::duration<double>(std::chrono::steady_clock::now() - build_start).count());
      } else if (build == 2) {
        // The progress callback counts compressed meshes first: the PCA part ends at the first
        // call with done == total.
        const auto build_start = std::chrono::steady_clock::now();
        double pca_seconds = -1;
        shapedb::BuildOptions bo;
        bo.progress = [&](std::uint64_t done, std::uint64_t total) {
          if (done < total) return true;
          pca_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - build_start).count();
          return false;
        };
        const shapedb::Status s = (*db)->Build(bo).status();
        if (!s.IsCancelled() || pca_seconds < 0) {
          std::fprintf(stderr, "the build's PCA part: %s\n", s.ToString().c_str());
          return 1;
        }
        std::printf("build's PCA part (fit and compress): %.1f s; import and PCA %.1f s\n", pca_seconds,
                    import_seconds + pca_seconds);
      }
      if (build) {
        std::printf("bases' explained variance:");
        for (const shapedb::PcaBasisInfo& b : (*db)->GetPcaInfo()->bases) std::printf(" %.17g", b.explained_variance);
        std::printf("\n");
      }
      if (build == 1) {  // compressed descriptors are read once the bases are complete
        std::uint64_t digest = 1469598103934665603ull;  // FNV-1a over every compressed value
        const auto mix = [&](const float* v, Eigen::Index n) {
          const auto* bytes = reinterpret_cast<const unsigned char*>(v);
          for (Eigen::Index i = 0; i < n * static_cast<Eigen::Index>(sizeof(float)); ++i) {
            digest = (digest ^ bytes[i]) * 1099511628211ull;
          }
        };
        for (const shapedb::MeshInfo& m : (*db)->List().value()) {
          const shapedb::StoredDescriptors d = (*db)->GetDescriptors(m.id).value();
          for (const auto& type : d.compressed) {
            for (const auto& scale : type) mix(scale.data(), scale.size());
          }
        }
        std::printf("compressed descriptors digest %016llx\n", static_cast<unsigned long long>(digest));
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
