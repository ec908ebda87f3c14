// shapedb-mpi, the shapedb command line over a sharded database (issue 35): the same commands,
// flags, names and JSON as shapedb; a run with another number of ranks refused; a rank killed
// in the middle of a write leaving all of it or none on every shard; a sharded `serve` that
// answers as one database's and keeps its state between writes. (tests/mpi/sharded_test.cc
// holds every Database method and QueryOptions field equal to one database's.)
#include <gtest/gtest.h>

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <random>
#include <string>
#include <thread>

#include <nlohmann/json.hpp>

#include "mpi/comm.h"
#include "shapedb/generator.h"
#include "tests/mpi/shard_compare.h"
#include "tests/store_dump.h"
#include "tests/test_util.h"

// After Eigen (through the headers above): httplib includes <resolv.h>, whose _res macro breaks
// Eigen's headers.
#include <httplib.h>

namespace shapedb {
namespace {

using testing::Differences;
using testing::DumpStore;
using testing::StoreDump;
using testing::TempDir;

std::string MpiCommand(int ranks, const std::string& args) {
  return std::string("OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_rmaps_base_oversubscribe=1 ") +
         SHAPEDB_MPIEXEC + " --oversubscribe -np " + std::to_string(ranks) + " " + SHAPEDB_MPI_CLI_PATH + " " + args;
}

// Runs `command`; returns its exit status and puts its output (stdout and stderr) in *out.
int RunShell(const std::string& command, std::string* out) {
  const std::string log =
      std::filesystem::temp_directory_path() / ("shapedb-mpi-test-" + std::to_string(::getpid()) + ".log");
  const int status = std::system((command + " > " + log + " 2>&1").c_str());
  std::string text = testing::ReadFile(log);
  std::filesystem::remove(log);
  if (out != nullptr) *out = text;
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

int RunMpi(int ranks, const std::string& args, std::string* out = nullptr) {
  std::string text;
  const int code = RunShell(MpiCommand(ranks, args), &text);
  if (out != nullptr) *out = text;
  return code;
}

int RunOne(const std::string& args, std::string* out = nullptr) {
  return RunShell(std::string(SHAPEDB_CLI_PATH) + " " + args, out);
}

// The first JSON value of a command's output (mpirun may add its own lines after it), with
// what differs between two runs of the same command (times, timings, paths, sizes on disk,
// how many targets a search looked at) removed.
nlohmann::json Comparable(const std::string& out) {
  nlohmann::json j = nlohmann::json::parse(out, nullptr, false);
  if (j.is_discarded()) {
    // Up to the end of the first top-level value.
    int depth = 0;
    std::size_t end = 0;
    for (std::size_t i = 0; i < out.size(); ++i) {
      if (out[i] == '{' || out[i] == '[') ++depth;
      if (out[i] == '}' || out[i] == ']') {
        if (--depth == 0) {
          end = i + 1;
          break;
        }
      }
    }
    j = nlohmann::json::parse(out.substr(0, end), nullptr, false);
  }
  std::function<void(nlohmann::json&)> strip = [&](nlohmann::json& v) {
    if (v.is_object()) {
      for (auto it = v.begin(); it != v.end();) {
        const std::string& k = it.key();
        if (k.find("seconds") != std::string::npos || k.find("unix_ms") != std::string::npos || k == "path" ||
            k == "disk_bytes" || k == "searched" || k == "bytes" || k == "storage" || k == "records" || k == "input") {
          it = v.erase(it);
        } else {
          strip(*it);
          ++it;
        }
      }
    } else if (v.is_array()) {
      for (auto& x : v) strip(x);
    }
  };
  strip(j);
  return j;
}

struct Collection {
  std::string cla, models;
};

Collection Procedural(const TempDir& tmp, int per_class) {
  ProceduralOptions o;
  o.models_per_class = per_class;
  const std::string dir = tmp.File("models");
  EXPECT_TRUE(WriteProceduralSet(dir, o).ok());
  return {dir + "/procedural.cla", dir};
}

void ExpectStoresEqual(const std::string& one, const std::string& sharded, int ranks, const std::string& when) {
  std::vector<StoreDump> shards;
  for (int r = 0; r < ranks; ++r) shards.push_back(DumpStore(mpi::ShardPath(sharded, static_cast<std::uint32_t>(r))));
  const std::vector<std::string> diff = Differences(DumpStore(one), shards);
  EXPECT_TRUE(diff.empty()) << when << ": " << ::testing::PrintToString(diff);
}

TEST(ShardManifestTest, RoundTripsAndRefusesWhatItDoesNotKnow) {
  TempDir tmp;
  const std::string dir = tmp.path().string();
  EXPECT_TRUE(mpi::ReadManifest(dir).status().IsNotFound());
  mpi::ShardManifest m;
  m.shards = 3;
  m.next_id = 42;
  m.generation = 7;
  m.built = true;
  ASSERT_TRUE(mpi::WriteManifest(dir, m).ok());
  EXPECT_TRUE(IsShardedDatabase(dir));
  Result<mpi::ShardManifest> back = mpi::ReadManifest(dir);
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  EXPECT_EQ(back->shards, 3u);
  EXPECT_EQ(back->next_id, 42u);
  EXPECT_EQ(back->generation, 7u);
  EXPECT_TRUE(back->built);
  const std::string good = testing::ReadFile(mpi::ManifestPath(dir));
  const auto refused = [&](std::string text, const std::string& why) {
    testing::WriteFile(mpi::ManifestPath(dir), text);
    const Status s = mpi::ReadManifest(dir).status();
    EXPECT_TRUE(s.IsCorruption()) << why << ": " << s.ToString();
  };
  const auto replaced = [&](const std::string& from, const std::string& to) {
    std::string t = good;
    const std::size_t at = t.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    if (at != std::string::npos) t.replace(at, from.size(), to);
    return t;
  };
  refused("{", "not JSON");
  refused(replaced("\"version\": 1", "\"version\": 2"), "a newer version");
  refused(replaced("id-mod-shards", "by-name"), "an unknown rule");
  refused(replaced("shapedb-shards", "something-else"), "another format");
  refused(replaced("\"shards\": 3", "\"shards\": 0"), "no shards");
  refused(replaced("\"next_id\": 42", "\"next_id\": \"x\""), "a field of the wrong type");
  // A program without the sharded opener refuses a sharded folder by name.
  testing::WriteFile(mpi::ManifestPath(dir), good);
  const Status plain = Database::Open(dir).status();
  EXPECT_TRUE(plain.IsNotSupported()) << plain.ToString();
  EXPECT_NE(plain.message().find("shapedb-mpi"), std::string::npos) << plain.ToString();
}

// The same commands with the same flags print the same JSON under shapedb and shapedb-mpi,
// names or ids alike, failures as {"error": {...}} alike.
TEST(ShardedCliTest, TakesShapedbsCommandsFlagsAndJson) {
  TempDir tmp;
  const Collection c = Procedural(tmp, 1);
  const std::string one = "--db " + tmp.File("one.db"), sharded = "--db " + tmp.File("sharded");
  const std::string extra_file = c.models + "/db/0/m3/m3.off";
  const std::vector<std::string> commands = {
      "init --json --points 64 --scales 0.5,1,2",
      "import --json " + c.cla + " " + c.models,
      "build --json --descriptor hsd",
      "list --json",
      "list --json --class furniture --limit 2",
      "classes --json",
      "show --json m3",
      "query --json --top 3 --id m1 --id 4",
      "query --json --top 3 --within-class furniture --pairs " + extra_file,
      "classify --json --id 5",
      "insert --json --name again --class nosuch " + extra_file,
      "insert --json --name again --class lamp " + extra_file,
      "set-class --json again nosuch2 --create-class",
      "remove --json 2",
      "remove --json 2",
      "info --json",
      "check --json",
  };
  for (const std::string& command : commands) {
    std::string a, b;
    const int ca = RunOne(one + " " + command, &a);
    const int cb = RunMpi(2, sharded + " " + command, &b);
    EXPECT_EQ(ca, cb) << command << "\n" << a << "\n" << b;
    EXPECT_EQ(Comparable(a), Comparable(b)) << command << "\n" << a << "\n" << b;
  }
}

// A database sharded by round 2 kept its id counter in the manifest, its shards' own counters
// behind it: opened by a writer it is brought up to date once, and the next insert takes the
// manifest's id, as round 2's would have.
TEST(ShardedCliTest, ARoundTwoDatabaseIsMigratedOnItsFirstWrite) {
  TempDir tmp;
  const Collection c = Procedural(tmp, 1);
  const std::string sharded = tmp.File("sharded");
  ASSERT_EQ(RunMpi(2, "--db " + sharded + " init --points 64 --scales 0.5,1,2"), 0);
  ASSERT_EQ(RunMpi(2, "--db " + sharded + " import " + c.cla + " " + c.models), 0);
  Result<mpi::ShardManifest> m = mpi::ReadManifest(sharded);
  ASSERT_TRUE(m.ok());
  ASSERT_LT(m->next_id, 20u);
  m->next_id = 20;  // round 2: ids of models without a file stayed unused
  ASSERT_TRUE(mpi::WriteManifest(sharded, *m).ok());
  std::string out;
  EXPECT_EQ(RunMpi(2, "--db " + sharded + " insert --json " + c.models + "/db/0/m3/m3.off --name again", &out), 0)
      << out;
  EXPECT_NE(out.find("\"id\": 20,"), std::string::npos) << out;
  EXPECT_EQ(RunMpi(2, "--db " + sharded + " check --json", &out), 0) << out;
}

TEST(ShardedCliTest, ARunWithAnotherNumberOfRanksIsRefusedAndChangesNothing) {
  TempDir tmp;
  const Collection c = Procedural(tmp, 1);
  const std::string sharded = tmp.File("sharded");
  ASSERT_EQ(RunMpi(2, "--db " + sharded + " init"), 0);
  const StoreDump before = DumpStore(mpi::ShardPath(sharded, 0));
  std::string out;
  EXPECT_EQ(RunMpi(3, "--db " + sharded + " import " + c.cla + " " + c.models, &out), 1);
  EXPECT_NE(out.find("mpirun -np 2"), std::string::npos) << out;
  EXPECT_EQ(DumpStore(mpi::ShardPath(sharded, 0)), before);
  EXPECT_FALSE(std::filesystem::exists(mpi::ShardPath(sharded, 2)));
  // init refuses a folder that holds a database, as shapedb does.
  EXPECT_EQ(RunMpi(2, "--db " + sharded + " init", &out), 1);
  // A database of one process is no sharded database.
  ASSERT_EQ(RunOne("--db " + tmp.File("one.db") + " init"), 0);
  EXPECT_EQ(RunMpi(2, "--db " + tmp.File("one.db") + " list", &out), 1);
  EXPECT_NE(out.find("not a sharded database"), std::string::npos) << out;
}

TEST(ShardedCliTest, CheckFindsAMeshOnTheWrongShard) {
  TempDir tmp;
  const Collection c = Procedural(tmp, 1);
  const std::string sharded = tmp.File("sharded");
  ASSERT_EQ(RunMpi(2, "--db " + sharded + " init"), 0);
  ASSERT_EQ(RunMpi(2, "--db " + sharded + " import " + c.cla + " " + c.models), 0);
  // A mesh inserted into shard 0 behind the database's back takes shard 0's next id, which maps
  // to shard 1.
  {
    Result<std::unique_ptr<Database>> shard0 = Database::Open(mpi::ShardPath(sharded, 0));
    ASSERT_TRUE(shard0.ok()) << shard0.status().ToString();
    Result<std::vector<MeshInfo>> meshes = (*shard0)->List();
    ASSERT_TRUE(meshes.ok() && !meshes->empty());
    Result<Mesh> g = (*shard0)->GetGeometry(meshes->front().id);
    ASSERT_TRUE(g.ok());
    InsertOptions o;
    o.name = "stray";
    Result<MeshId> id = (*shard0)->Insert(*g, o);
    ASSERT_TRUE(id.ok());
    ASSERT_EQ(*id % 2, 1u);
  }
  std::string out;
  EXPECT_EQ(RunMpi(2, "--db " + sharded + " check --json", &out), 1);
  EXPECT_NE(out.find("maps to shard 1"), std::string::npos) << out;
}

// A built pair: one database and a sharded one of two shards, of the same collection.
class ShardedWriteTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const Collection c = Procedural(tmp_, 2);
    one_ = tmp_.File("one.db");
    sharded_ = tmp_.File("sharded");
    ProceduralOptions o;
    o.models_per_class = 1;
    o.seed = 7;
    o.first_id = 1000;
    Result<Classification> cla = WriteProceduralSet(tmp_.File("extra"), o);
    ASSERT_TRUE(cla.ok());
    for (const ClassNode& n : cla->classes) {
      for (const std::string& m : n.models) {
        files_.push_back(tmp_.File("extra") + "/db/" + std::to_string(std::stoll(m) / 100) + "/m" + m + "/m" + m +
                         ".off");
        classes_.push_back(n.name);
      }
    }
    ASSERT_EQ(RunOne("--db " + one_ + " init --points 64 --scales 0.5,1,2"), 0);
    ASSERT_EQ(RunOne("--db " + one_ + " import " + c.cla + " " + c.models), 0);
    ASSERT_EQ(RunOne("--db " + one_ + " build --descriptor hsd"), 0);
    ASSERT_EQ(RunMpi(2, "--db " + sharded_ + " init --points 64 --scales 0.5,1,2"), 0);
    ASSERT_EQ(RunMpi(2, "--db " + sharded_ + " import " + c.cla + " " + c.models), 0);
    ASSERT_EQ(RunMpi(2, "--db " + sharded_ + " build --descriptor hsd"), 0);
  }
  void ExpectEqual(const std::string& when) {
    std::string out;
    EXPECT_EQ(RunMpi(2, "--db " + sharded_ + " check --deep --json", &out), 0) << when << ": " << out.substr(0, 2000);
    ExpectStoresEqual(one_, sharded_, 2, when);
  }

  TempDir tmp_;
  std::string one_, sharded_;
  std::vector<std::string> files_, classes_;
};

TEST_F(ShardedWriteTest, ARankKilledDuringAnInsertLeavesAllOrNothingOnEveryShard) {
  const std::string insert = " insert " + files_[0] + " --class " + classes_[0];
  // Killed after preparing, before the commit point: after recovery, nothing of it.
  for (const char* rank : {"0", "1"}) {
    ::setenv("SHAPEDB_MPI_KILL_AT", "prepared", 1);
    ::setenv("SHAPEDB_MPI_KILL_RANK", rank, 1);
    EXPECT_NE(RunMpi(2, "--db " + sharded_ + insert), 0);
    ::unsetenv("SHAPEDB_MPI_KILL_AT");
    ExpectEqual(std::string("killed after preparing, rank ") + rank);
  }
  // Killed after the commit point: after recovery, all of it (one database takes the insert).
  ASSERT_EQ(RunOne("--db " + one_ + insert), 0);
  ::setenv("SHAPEDB_MPI_KILL_AT", "committed", 1);
  ::setenv("SHAPEDB_MPI_KILL_RANK", "1", 1);
  EXPECT_NE(RunMpi(2, "--db " + sharded_ + insert), 0);
  ::unsetenv("SHAPEDB_MPI_KILL_AT");
  ::unsetenv("SHAPEDB_MPI_KILL_RANK");
  ExpectEqual("killed after the commit point");
}

// The pids of the ranks of a shapedb-mpi run on `dir` (from /proc), rank 0's first when
// `rank0_first`.
std::vector<pid_t> RankPids(const std::string& dir) {
  std::vector<pid_t> out;
  for (const auto& e : std::filesystem::directory_iterator("/proc")) {
    const std::string name = e.path().filename().string();
    if (name.empty() || !std::all_of(name.begin(), name.end(), ::isdigit)) continue;
    std::string cmdline = testing::ReadFile(e.path().string() + "/cmdline");
    std::replace(cmdline.begin(), cmdline.end(), '\0', ' ');
    if (cmdline.find("shapedb-mpi ") != std::string::npos && cmdline.find("mpiexec") == std::string::npos &&
        cmdline.find("mpirun") == std::string::npos && cmdline.find(dir) != std::string::npos) {
      out.push_back(static_cast<pid_t>(std::stol(name)));
    }
  }
  return out;
}

TEST_F(ShardedWriteTest, ARankKilledAtRandomMomentsOfInsertsNeverLeavesShardsThatDisagree) {
  std::mt19937 rng(7);
  int killed = 0;
  for (std::size_t trial = 0; trial < 3; ++trial) {
    const std::string insert = " insert " + files_[trial] + " --class " + classes_[trial];
    Result<mpi::ShardManifest> before = mpi::ReadManifest(sharded_);
    ASSERT_TRUE(before.ok());
    const pid_t child = ::fork();
    ASSERT_GE(child, 0);
    if (child == 0) {
      const std::string cmd = MpiCommand(2, "--db " + sharded_ + insert) + " > /dev/null 2>&1";
      ::execl("/bin/sh", "sh", "-c", cmd.c_str(), static_cast<char*>(nullptr));
      ::_exit(127);
    }
    // Once the ranks run (bounded wait), a random moment of the insert, then one random rank.
    for (int i = 0; i < 300 && RankPids(sharded_).empty(); ++i)
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    const int delay_ms = static_cast<int>(rng() % 700);
    std::this_thread::sleep_for(std::chrono::milliseconds(delay_ms));
    const std::vector<pid_t> ranks = RankPids(sharded_);
    if (!ranks.empty() && ::kill(ranks[rng() % ranks.size()], SIGKILL) == 0) ++killed;
    int status = 0;
    ::waitpid(child, &status, 0);
    // After recovery the shards hold the database with the insert (its commit reached the
    // manifest) or without it; one database takes it when it was committed.
    Result<mpi::ShardManifest> after = mpi::ReadManifest(sharded_);
    ASSERT_TRUE(after.ok());
    const bool committed = after->generation > before->generation;
    if (committed) {
      ASSERT_EQ(RunOne("--db " + one_ + insert), 0);
    }
    std::cout << "trial " << trial << ": killed after " << delay_ms << " ms, "
              << (committed ? "committed" : "not committed") << "\n";
    ExpectEqual("trial " + std::to_string(trial) + (committed ? " (committed)" : " (not committed)"));
    if (HasFailure()) return;
  }
  EXPECT_GT(killed, 0);
}

// Rank 0 of a shapedb-mpi run on `dir`, by the rank MPI gave it (0: none found).
pid_t RankZero(const std::string& dir) {
  for (pid_t pid : RankPids(dir)) {
    std::string env = testing::ReadFile("/proc/" + std::to_string(pid) + "/environ");
    std::replace(env.begin(), env.end(), '\0', '\n');
    if (("\n" + env).find("\nOMPI_COMM_WORLD_RANK=0\n") != std::string::npos) return pid;
  }
  return 0;
}

TEST_F(ShardedWriteTest, ServeAnswersAsOneDatabaseAndKeepsItsStateBetweenWrites) {
  const std::string log = tmp_.File("serve.log");
  const std::string token_file = tmp_.File("token");
  testing::WriteFile(token_file, "secret-token\n");
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    const std::string cmd =
        MpiCommand(2, "--db " + sharded_ + " serve --port 0 --token-file " + token_file) + " > " + log + " 2>&1";
    ::execl("/bin/sh", "sh", "-c", cmd.c_str(), static_cast<char*>(nullptr));
    ::_exit(127);
  }
  int port = 0;
  for (int i = 0; i < 600 && port == 0; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    const std::string text = testing::ReadFile(log);
    const std::string key = "127.0.0.1:";
    const std::size_t at = text.find(key);
    if (at != std::string::npos) port = std::atoi(text.c_str() + at + key.size());
  }
  ASSERT_GT(port, 0) << testing::ReadFile(log);
  httplib::Client client("127.0.0.1", port);
  client.set_read_timeout(120, 0);
  const auto same = [&](const std::string& route, const std::string& query_args, const std::string& what) {
    const httplib::Result got = client.Get(route);
    ASSERT_TRUE(got) << what;
    std::string want;
    RunOne("--db " + one_ + " " + query_args + " --json", &want);
    EXPECT_EQ(Comparable(got->body), Comparable(want)) << what << "\n" << got->body << "\n" << want;
  };
  same("/api/query?id=1&top=5", "query --id 1 --top 5", "a query");
  same("/api/query?id=2&top=5&candidates=4", "query --id 2 --top 5 --candidates 4", "the candidate stage");
  const httplib::Result missing = client.Get("/api/query?id=999999");
  ASSERT_TRUE(missing);
  EXPECT_EQ(missing->status, 404) << missing->body;
  // Writes with the token, each as one database takes them; the maintained state stays loaded
  // (load_seconds does not grow after the first write).
  const httplib::Headers bearer{{"Authorization", "Bearer secret-token"}};
  const httplib::MultipartFormDataItems upload{{"mesh", testing::ReadFile(files_[0]), "upload.off", ""}};
  const httplib::Result anonymous = client.Post("/api/meshes?class=" + classes_[0], upload);
  ASSERT_TRUE(anonymous);
  EXPECT_EQ(anonymous->status, 401) << anonymous->body;
  const httplib::Result added = client.Post("/api/meshes?class=" + classes_[0], bearer, upload);
  ASSERT_TRUE(added);
  ASSERT_EQ(added->status, 201) << added->body;
  const httplib::Result status1 = client.Get("/api/status");
  ASSERT_TRUE(status1);
  const httplib::Result removed = client.Delete("/api/meshes/3", bearer);
  ASSERT_TRUE(removed);
  EXPECT_EQ(removed->status, 200) << removed->body;
  const httplib::Result status2 = client.Get("/api/status");
  ASSERT_TRUE(status2);
  const nlohmann::json s1 = nlohmann::json::parse(status1->body, nullptr, false);
  const nlohmann::json s2 = nlohmann::json::parse(status2->body, nullptr, false);
  ASSERT_TRUE(s1.contains("distinction")) << status1->body;
  EXPECT_EQ(s1["distinction"]["load_seconds"], s2["distinction"]["load_seconds"]) << status2->body;
  // Ctrl-C stops it: rank 0 takes the signal, stops the server and then the other ranks.
  const pid_t zero = RankZero(sharded_);
  ASSERT_GT(zero, 0);
  ASSERT_EQ(::kill(zero, SIGINT), 0);
  int status = -1;
  for (int i = 0; i < 600; ++i) {
    if (::waitpid(child, &status, WNOHANG) == child) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  ASSERT_TRUE(WIFEXITED(status)) << "the server did not stop";
  EXPECT_EQ(WEXITSTATUS(status), 0) << testing::ReadFile(log);
  // One database takes the same writes (an upload records its source as the server does).
  InsertOptions o;
  o.class_name = classes_[0];
  o.name = "upload";
  o.source_path = "upload:upload.off";
  {
    Result<std::unique_ptr<Database>> db = Database::Open(one_);
    ASSERT_TRUE(db.ok());
    Result<ImportedMesh> m = ReadMeshFile(files_[0]);
    ASSERT_TRUE(m.ok());
    ASSERT_TRUE((*db)->Insert(m->mesh, o).ok());
    ASSERT_TRUE((*db)->Remove(3, WriteOptions()).ok());
  }
  ExpectEqual("after an insert and a remove through serve");
}

}  // namespace
}  // namespace shapedb
