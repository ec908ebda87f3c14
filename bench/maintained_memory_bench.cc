// Memory of maintained distinction (issue 17): the peak resident set of the process (getrusage)
// and where the bytes of the in-memory state go, per structure and per mesh.
//
//   --mode build   builds maintained distinction (R = --r, default the database's or 128) on
//                  the database: the peak of `shapedb build --mode maintained`
//   --mode insert  opens the maintained database and inserts one mesh (a copy of a stored
//                  classified mesh under a new name, which is removed again afterwards): the
//                  peak of a process that opened it and made one insert
//
//   build/bench/bench_maintained_memory --db DB --mode build|insert [--r R]
#include <sys/resource.h>

#include <cstdio>
#include <string>

#include "api/database_impl.h"
#include "bench/bench_util.h"
#include "engine/common/stopwatch.h"
#include "shapedb/shapedb.h"

namespace {

using shapedb::bench::Fail;

double PeakRssMb() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_maxrss) / 1024.0;  // kilobytes on Linux
}

void PrintMemory(const shapedb::MaintainedDistinction::Memory& m, std::size_t meshes) {
  const auto row = [&](const char* what, std::size_t bytes) {
    std::printf("  %-40s %10.1f MB %10.1f KB/mesh\n", what, static_cast<double>(bytes) / 1048576.0,
                meshes ? static_cast<double>(bytes) / 1024.0 / static_cast<double>(meshes) : 0.0);
  };
  std::printf("in-memory maintained state (%zu meshes):\n", meshes);
  row("R-list entries (8 B, R + R/2 slots)", m.lists);
  row("list lengths, scores, limits", m.per_list);
  row("compressed descriptors (maintainers)", m.descriptors);
  row("cover trees", m.trees);
  row("per mesh: samples, likelihood, predicted", m.meshes);
  row("per mesh: record encodings, RTD rows", m.caches);
  row("likelihood models", m.models);
  row("total", m.total());
}

}  // namespace

int main(int argc, char** argv) {
  std::string path, mode = "build";
  int r = 0;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i];
    if (a == "--db") path = argv[i + 1];
    if (a == "--mode") mode = argv[i + 1];
    if (a == "--r") r = std::atoi(argv[i + 1]);
  }
  if (path.empty() || (mode != "build" && mode != "insert")) {
    std::fprintf(stderr, "usage: bench_maintained_memory --db DB --mode build|insert [--r R]\n");
    return 2;
  }
  shapedb::Options o;
  o.create_if_missing = false;
  auto opened = shapedb::Database::Open(path, o);
  if (!opened.ok()) return Fail(opened.status());
  shapedb::Database& db = **opened;
  auto& impl = dynamic_cast<shapedb::DatabaseImpl&>(db);
  const std::size_t meshes = db.List().value().size();
  std::printf("%s: %zu meshes, peak RSS after open %.0f MB\n", path.c_str(), meshes, PeakRssMb());
  const shapedb::engine::Stopwatch time;
  if (mode == "build") {
    shapedb::BuildOptions b;
    b.mode = shapedb::BuildMode::kMaintained;
    b.truncation = r;
    const auto report = db.Build(b);
    if (!report.ok()) return Fail(report.status());
    std::printf("maintained build (R = %d): %.1f s, peak RSS %.0f MB\n", report->truncation, time.Seconds(),
                PeakRssMb());
  } else {
    const shapedb::DistinctionInfo info = db.GetDistinctionInfo().value();
    if (!info.maintained || !info.complete) {
      std::fprintf(stderr, "%s is not maintained (run shapedb build --mode maintained)\n", path.c_str());
      return 1;
    }
    shapedb::MeshInfo source;
    for (const shapedb::MeshInfo& m : db.List().value()) {
      if (!m.class_name.empty()) {
        source = m;
        break;
      }
    }
    const std::string name = "bench-memory-" + source.name;
    const auto id = db.Insert(db.GetGeometry(source.id).value(), {.name = name, .class_name = source.class_name, .create_class = true});
    if (!id.ok()) return Fail(id.status());
    const shapedb::WriteStats w = impl.TEST_last_write();
    std::printf("open + one insert: %.1f s (of which the write %.2f s, state loaded in %.1f s), peak RSS %.0f MB\n",
                time.Seconds(), w.seconds, db.GetDistinctionInfo().value().load_seconds, PeakRssMb());
    PrintMemory(impl.TEST_maintained_memory(), meshes + 1);
    if (const shapedb::Status s = db.Remove(*id); !s.ok()) return Fail(s);
    return 0;
  }
  PrintMemory(impl.TEST_maintained_memory(), meshes);
  return 0;
}
