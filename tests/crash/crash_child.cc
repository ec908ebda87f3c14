// The worker of the kill tests: runs random inserts, removes, reclassifications and builds (exact
// or maintained) on
// a database, logging each operation as pending before it starts and acknowledged after the
// library returned OK, in a log file outside the database. The parent kills it at random.
//
//   crash_child DB LOG SEED OPS
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <string>

#include "engine/common/random.h"
#include "shapedb/shapedb.h"

namespace {

void Log(FILE* log, const std::string& line) {
  std::fputs(line.c_str(), log);
  std::fputc('\n', log);
  std::fflush(log);  // a killed process keeps what reached the kernel
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 5) return 2;
  const std::string db_path = argv[1];
  FILE* log = std::fopen(argv[2], "a");
  if (log == nullptr) return 3;
  const std::uint64_t seed = std::strtoull(argv[3], nullptr, 10);
  const int ops = std::atoi(argv[4]);
  shapedb::Options o;
  o.descriptors.emplace();
  o.descriptors->points = 16;
  o.descriptors->scales = {0.5, 1.0, 2.0};
  auto db = shapedb::Database::Open(db_path, o);
  if (!db.ok()) {
    std::fprintf(stderr, "%s\n", db.status().ToString().c_str());
    return 4;
  }
  shapedb::engine::Rng rng(seed);
  const std::vector<std::string> shapes = shapedb::ProceduralClasses();
  const char* classes[] = {"alpha", "beta", "gamma"};
  for (int i = 0; i < ops; ++i) {
    const double r = rng.Uniform();
    auto listed = (*db)->List();
    if (!listed.ok()) return 5;
    if (r < 0.5 || listed->size() < 4) {
      const std::string name = "n" + std::to_string(seed) + "_" + std::to_string(i);
      const std::string cls = classes[rng.UniformInt(0, 2)];
      Log(log, "P insert " + name + " " + cls);
      auto mesh = shapedb::GenerateShape(shapes[static_cast<std::size_t>(rng.UniformInt(0, 7))], rng.NextU64());
      shapedb::InsertOptions io;
      io.name = name;
      io.class_name = cls;
      io.create_class = true;
      io.write.sync = rng.Uniform() < 0.5;
      if (!(*db)->Insert(*mesh, io).ok()) return 6;
    } else if (r < 0.75) {
      const shapedb::MeshInfo& victim =
          (*listed)[static_cast<std::size_t>(rng.UniformInt(0, static_cast<std::int64_t>(listed->size()) - 1))];
      Log(log, "P remove " + victim.name);
      if (!(*db)->Remove(victim.id).ok()) return 7;
    } else if (r < 0.9) {
      const shapedb::MeshInfo& m =
          (*listed)[static_cast<std::size_t>(rng.UniformInt(0, static_cast<std::int64_t>(listed->size()) - 1))];
      const std::string cls = classes[rng.UniformInt(0, 2)];
      Log(log, "P class " + m.name + " " + cls);
      if (!(*db)->SetClass(m.id, cls, {.create_class = true}).ok()) return 8;
    } else {
      // Most builds switch to maintained distinction (R = 4), so that later inserts,
      // removes and reclassifications carry incremental maintenance in their writes.
      shapedb::BuildOptions bo;
      const bool maintained = rng.Uniform() < 0.7;
      bo.mode = maintained ? shapedb::BuildMode::kMaintained : shapedb::BuildMode::kExact;
      bo.truncation = maintained ? 4 : 0;
      Log(log, "P build");
      if (!(*db)->Build(bo).ok()) return 9;
    }
    Log(log, "A");
  }
  return 0;
}
