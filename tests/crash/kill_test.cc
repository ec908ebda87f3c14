// Kill tests: a child process works on a database through the library and is killed with
// SIGKILL at random moments; after each kill the database must open, pass its deep check
// (stored distinction, maintained or exact, equal to a computation from scratch), hold every
// acknowledged operation and either all or nothing of the one in flight.
// SHAPEDB_KILLS sets the number of kills (default 25; the long form runs hundreds).
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <map>
#include <optional>
#include <sstream>
#include <thread>

#include <gtest/gtest.h>

#include "engine/common/random.h"
#include "tests/test_util.h"

namespace shapedb {
namespace {

struct Op {
  std::string kind, name, cls;
  bool acked = false;
};

std::vector<Op> ReadLog(const std::string& path) {
  std::vector<Op> ops;
  std::ifstream in(path);
  std::string line;
  while (std::getline(in, line)) {
    if (line == "A") {
      if (!ops.empty()) ops.back().acked = true;
      continue;
    }
    std::istringstream s(line);
    std::string p;
    Op op;
    s >> p >> op.kind >> op.name >> op.cls;
    ops.push_back(op);
  }
  return ops;
}

// The expected name -> class map after the acknowledged operations.
void Apply(const Op& op, std::map<std::string, std::string>* state) {
  if (op.kind == "insert") (*state)[op.name] = op.cls;
  if (op.kind == "remove") state->erase(op.name);
  if (op.kind == "class" && state->contains(op.name)) (*state)[op.name] = op.cls;
}

TEST(KillTest, EveryAcknowledgedOperationSurvivesSigkill) {
  const char* env = std::getenv("SHAPEDB_KILLS");
  const int kills = env ? std::atoi(env) : 25;
  testing::TempDir dir;
  const std::string db = dir.File("db"), log = dir.File("ops.log");
  engine::Rng rng(2024);
  int inflight_applied = 0, inflight_absent = 0, acked_total = 0, maintained_rounds = 0;
  std::size_t verified_before = 0;  // log entries already counted in earlier rounds
  for (int round = 0; round < kills; ++round) {
    const pid_t pid = fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
      const std::string seed = std::to_string(round + 1);
      execl(SHAPEDB_CRASH_CHILD_PATH, "crash_child", db.c_str(), log.c_str(), seed.c_str(), "1000",
            static_cast<char*>(nullptr));
      _exit(127);
    }
    // Most kills come early; every fifth round runs long enough for builds to finish and for
    // maintained inserts, removes and reclassifications to follow them.
    std::this_thread::sleep_for(
        std::chrono::milliseconds(round % 5 == 4 ? rng.UniformInt(1500, 4000) : rng.UniformInt(80, 600)));
    kill(pid, SIGKILL);
    int status = 0;
    waitpid(pid, &status, 0);
    ASSERT_TRUE(WIFSIGNALED(status) || (WIFEXITED(status) && WEXITSTATUS(status) == 0))
        << "the child failed on its own with exit code " << (WIFEXITED(status) ? WEXITSTATUS(status) : -1);

    const std::vector<Op> ops = ReadLog(log);
    std::map<std::string, std::string> expected;
    std::optional<Op> pending;
    for (std::size_t i = 0; i < ops.size(); ++i) {
      const Op& op = ops[i];
      if (op.acked) {
        Apply(op, &expected);
        if (i >= verified_before) ++acked_total;
      } else {
        ASSERT_FALSE(pending.has_value()) << "two unacknowledged operations in the log";
        pending = op;
        // The next child starts after it: the log must say whether it happened. Decide from
        // the database below, then record it as acknowledged or drop it.
      }
    }
    Options o;
    o.create_if_missing = false;
    Result<std::unique_ptr<Database>> opened = Database::Open(db, o);
    if (!opened.ok() && opened.status().IsNotFound()) continue;  // killed before the first open finished
    ASSERT_TRUE(opened.ok()) << "round " << round << ": " << opened.status().ToString();
    CheckReport report;
    // Deep: stored distinction, maintained or exact, must equal a computation from scratch.
    const Status check = (*opened)->CheckDeep(&report);
    ASSERT_TRUE(check.ok()) << "round " << round << ": " << check.ToString();
    const DistinctionInfo dinfo = (*opened)->GetDistinctionInfo().value();
    if (dinfo.maintained && dinfo.complete) ++maintained_rounds;
    std::map<std::string, std::string> actual;
    for (const MeshInfo& m : (*opened)->List().value()) actual[m.name] = m.class_name;
    if (pending && pending->kind != "build") {
      // A build changes no name or class; its all-or-nothing property is the check above.
      std::map<std::string, std::string> with = expected;
      Apply(*pending, &with);
      const bool applied = actual == with && with != expected;
      const bool absent = actual == expected;
      ASSERT_TRUE(applied || absent || (with == expected && actual == expected))
          << "round " << round << ": the database matches neither the acknowledged state nor it plus the in-flight "
          << pending->kind << " " << pending->name;
      (applied ? inflight_applied : inflight_absent) += 1;
    } else {
      ASSERT_EQ(actual, expected) << "round " << round << ": an acknowledged operation is missing";
    }
    // Rewrite the log as the state the database is in, so the next round starts clean.
    // The pending operation is always the last entry; it is kept only when it took effect.
    std::ofstream rewrite(log, std::ios::trunc);
    std::size_t kept = 0;
    for (std::size_t i = 0; i < ops.size(); ++i) {
      const bool in_flight_applied = !ops[i].acked && i + 1 == ops.size() && actual != expected;
      if (!ops[i].acked && !in_flight_applied) continue;
      rewrite << "P " << ops[i].kind << " " << ops[i].name << " " << ops[i].cls << "\nA\n";
      ++kept;
    }
    verified_before = kept;
  }
  // After all the kills the database still builds and answers queries.
  auto final_db = Database::Open(db).value();
  ASSERT_TRUE(final_db->Build().ok());
  EXPECT_OK(final_db->Check());
  const std::vector<MeshInfo> meshes = final_db->List().value();
  if (!meshes.empty()) {
    EXPECT_TRUE(final_db->QueryById(meshes.front().id).ok());
  }
  std::printf(
      "[kill test] %d kills, %d acknowledged operations verified, in-flight operation applied %d times, absent %d "
      "times; "
      "%d kills found maintained distinction complete (and deep-checked it)\n",
      kills, acked_total, inflight_applied, inflight_absent, maintained_rounds);
}

}  // namespace
}  // namespace shapedb
