// The other processes of the many-processes tests (database_processes_test.cc):
//
//   process_child hold  DB READY SECONDS       open DB as its writer, create the file READY, keep
//                                              the database open for SECONDS, close, exit 0
//   process_child write DB LOG SEED OPS        the writer: random inserts (classified or not),
//                                              removes and a maintained build, logging each
//                                              committed state (after the library returned OK)
//   process_child read  DB LOG ROUNDS          a reader: ROUNDS times refresh, list, and query a
//                                              listed mesh by id where distinction is complete,
//                                              logging each state it saw
//
// A state is one line, "S " and every mesh as id:name:class, in id order. Exit codes above 1
// say what failed.
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <thread>

#include "engine/common/random.h"
#include "shapedb/shapedb.h"

namespace {

std::string StateLine(const std::vector<shapedb::MeshInfo>& meshes) {
  std::string line = "S";
  for (const shapedb::MeshInfo& m : meshes) {
    line += " " + std::to_string(m.id) + ":" + m.name + ":" + m.class_name;
  }
  return line;
}

void Log(FILE* log, const std::string& line) {
  std::fputs(line.c_str(), log);
  std::fputc('\n', log);
  std::fflush(log);
}

shapedb::Options SmallOptions() {
  shapedb::Options o;
  o.descriptors.emplace();
  o.descriptors->points = 16;
  o.descriptors->scales = {0.5, 1.0, 2.0};
  return o;
}

int Hold(const std::string& db_path, const std::string& ready, double seconds) {
  shapedb::Options o;  // an existing database, whatever it describes with
  o.lock_wait_seconds = 60;
  auto db = shapedb::Database::Open(db_path, o);
  if (!db.ok()) {
    std::fprintf(stderr, "%s\n", db.status().ToString().c_str());
    return 4;
  }
  FILE* f = std::fopen(ready.c_str(), "w");
  if (f == nullptr) return 3;
  std::fclose(f);
  std::this_thread::sleep_for(std::chrono::duration<double>(seconds));
  return 0;
}

int Write(const std::string& db_path, FILE* log, std::uint64_t seed, int ops) {
  auto db = shapedb::Database::Open(db_path, SmallOptions());
  if (!db.ok()) return 4;
  shapedb::engine::Rng rng(seed);
  const std::vector<std::string> shapes = shapedb::ProceduralClasses();
  auto log_state = [&]() -> bool {
    auto listed = (*db)->List();
    if (!listed.ok()) return false;
    Log(log, StateLine(*listed));
    return true;
  };
  if (!log_state()) return 5;
  for (int i = 0; i < ops; ++i) {
    auto listed = (*db)->List();
    if (!listed.ok()) return 5;
    if (i == ops / 3) {
      if (!(*db)->Build().ok()) return 9;  // the first build: maintained from here on
    } else if (rng.Uniform() < 0.6 || listed->size() < 6) {
      const std::size_t shape = static_cast<std::size_t>(rng.UniformInt(0, 3));
      auto mesh = shapedb::GenerateShape(shapes[shape], rng.NextU64());
      shapedb::InsertOptions io;
      io.name = "w" + std::to_string(i);
      if (rng.Uniform() < 0.8) io.class_name = shapes[shape];
      io.create_class = true;
      if (!mesh.ok() || !(*db)->Insert(*mesh, io).ok()) return 6;
    } else {
      const shapedb::MeshInfo& victim =
          (*listed)[static_cast<std::size_t>(rng.UniformInt(0, static_cast<std::int64_t>(listed->size()) - 1))];
      if (!(*db)->Remove(victim.id).ok()) return 7;
    }
    if (!log_state()) return 5;
  }
  return 0;
}

int Read(const std::string& db_path, FILE* log, int rounds) {
  shapedb::Options o = SmallOptions();
  o.read_only = true;
  auto db = shapedb::Database::Open(db_path, o);
  if (!db.ok()) {
    std::fprintf(stderr, "%s\n", db.status().ToString().c_str());
    return 4;
  }
  for (int r = 0; r < rounds; ++r) {
    if (r > 0) {
      const shapedb::Status s = (*db)->Refresh();
      if (!s.ok()) {
        std::fprintf(stderr, "refresh: %s\n", s.ToString().c_str());
        return 5;
      }
    }
    auto listed = (*db)->List();
    if (!listed.ok()) {
      std::fprintf(stderr, "list: %s\n", listed.status().ToString().c_str());
      return 6;
    }
    Log(log, StateLine(*listed));
    auto info = (*db)->GetDistinctionInfo();
    if (!info.ok()) return 7;
    // Once the writer's first build committed, every listed mesh is a query target (the
    // database is maintained), so a query by id must answer in every later state.
    if (info->complete && !listed->empty()) {
      const shapedb::MeshInfo& m = (*listed)[static_cast<std::size_t>(r) % listed->size()];
      shapedb::QueryOptions q;
      q.top = 3;
      auto result = (*db)->QueryById(m.id, q);
      if (!result.ok()) {
        std::fprintf(stderr, "query %s: %s\n", m.name.c_str(), result.status().ToString().c_str());
        return 8;
      }
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 3) return 2;
  const std::string mode = argv[1];
  const std::string db_path = argv[2];
  if (mode == "hold" && argc == 5) return Hold(db_path, argv[3], std::atof(argv[4]));
  if ((mode == "write" && argc == 6) || (mode == "read" && argc == 5)) {
    FILE* log = std::fopen(argv[3], "w");
    if (log == nullptr) return 3;
    const int rc = mode == "write" ? Write(db_path, log, std::strtoull(argv[4], nullptr, 10), std::atoi(argv[5]))
                                   : Read(db_path, log, std::atoi(argv[4]));
    std::fclose(log);
    return rc;
  }
  return 2;
}
