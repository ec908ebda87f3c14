// Many processes, one database: readers open beside the writer without its lock and see only
// committed states, and a writer waits for another writer's lock for a bounded time.
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <fstream>
#include <set>
#include <sstream>
#include <thread>

#include <gtest/gtest.h>

#include "tests/test_util.h"

extern char** environ;

namespace shapedb {
namespace {

// A child process running process_child with these arguments.
class Child {
 public:
  explicit Child(std::vector<std::string> args) {
    args.insert(args.begin(), SHAPEDB_PROCESS_CHILD_PATH);
    std::vector<char*> argv;
    for (std::string& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    if (posix_spawn(&pid_, argv[0], nullptr, nullptr, argv.data(), environ) != 0) pid_ = -1;
  }
  ~Child() {
    if (pid_ > 0 && !waited_) {
      ::kill(pid_, SIGKILL);
      (void)Wait();
    }
  }
  [[nodiscard]] pid_t pid() const { return pid_; }
  // The exit code, or -1 when it did not exit normally.
  int Wait() {
    int status = 0;
    if (pid_ <= 0 || ::waitpid(pid_, &status, 0) != pid_) return -1;
    waited_ = true;
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  }

 private:
  pid_t pid_ = -1;
  bool waited_ = false;
};

std::vector<std::string> Lines(const std::string& path) {
  std::ifstream in(path);
  std::vector<std::string> out;
  for (std::string line; std::getline(in, line);) out.push_back(line);
  return out;
}

Options Small() { return testing::FastOptions(); }

void InsertSome(Database* db, int n, int first = 0) {
  const std::vector<std::string> shapes = ProceduralClasses();
  for (int i = first; i < first + n; ++i) {
    const std::string& cls = shapes[static_cast<std::size_t>(i) % 4];
    ASSERT_TRUE(db->Insert(GenerateShape(cls, static_cast<std::uint64_t>(i)).value(),
                           {.name = "m" + std::to_string(i), .class_name = cls, .create_class = true})
                    .ok());
  }
}

std::vector<std::string> Names(const Database& db) {
  std::vector<std::string> out;
  for (const MeshInfo& m : db.List().value()) out.push_back(m.name);
  return out;
}

TEST(DatabaseReadersTest, AReaderSeesTheStateAtOpenUntilItRefreshes) {
  testing::TempDir dir;
  const std::string path = dir.File("db");
  auto writer = Database::Open(path, Small()).value();
  InsertSome(writer.get(), 6);
  ASSERT_TRUE(writer->Build().ok());
  Options ro = Small();
  ro.read_only = true;
  auto reader = Database::Open(path, ro).value();
  EXPECT_TRUE(reader->read_only());
  EXPECT_FALSE(writer->read_only());
  EXPECT_EQ(Names(*reader).size(), 6u);
  // The reader queries what the writer built.
  const MeshId first = reader->FindByName("m0").value();
  EXPECT_EQ(reader->QueryById(first).value().matches.size(), 5u);

  InsertSome(writer.get(), 1, 6);
  const MeshId fresh = writer->FindByName("m6").value();
  ASSERT_TRUE(writer->Remove(first).ok());
  // Unchanged until it refreshes: whole states only.
  EXPECT_EQ(Names(*reader).size(), 6u);
  EXPECT_TRUE(reader->Get(first).ok());
  EXPECT_TRUE(reader->FindByName("m6").status().IsNotFound());
  ASSERT_OK(reader->Refresh());
  EXPECT_EQ(Names(*reader), Names(*writer));
  EXPECT_TRUE(reader->Get(first).status().IsNotFound());
  // The writer's insert is a target there too (maintained by default), queryable by id.
  const QueryResult q = reader->QueryById(fresh).value();
  EXPECT_EQ(q.matches.size(), 5u);
  EXPECT_OK(reader->Check());
  EXPECT_OK(writer->Refresh());  // nothing to do on the writer
}

TEST(DatabaseReadersTest, AReaderWritesNothingAndSaysSo) {
  testing::TempDir dir;
  const std::string path = dir.File("db");
  {
    auto writer = Database::Open(path, Small()).value();
    InsertSome(writer.get(), 3);
  }
  Options ro = Small();
  ro.read_only = true;
  auto reader = Database::Open(path, ro).value();
  const MeshId id = reader->FindByName("m0").value();
  EXPECT_TRUE(reader->Insert(testing::UnitCube(), {.name = "cube"}).status().IsNotSupported());
  EXPECT_TRUE(reader->Remove(id).IsNotSupported());
  EXPECT_TRUE(reader->SetClass(id, "other").IsNotSupported());
  EXPECT_TRUE(reader->Build().status().IsNotSupported());
  EXPECT_TRUE(reader->ImportClassification(Classification{}).status().IsNotSupported());
  EXPECT_NE(reader->Build().status().message().find("read-only"), std::string::npos);
  reader.reset();
  auto writer = Database::Open(path, Small()).value();
  EXPECT_EQ(Names(*writer), (std::vector<std::string>{"m0", "m1", "m2"}));
  EXPECT_EQ(writer->Get(id).value().class_name, ProceduralClasses()[0]);
  EXPECT_OK(writer->Check());
}

TEST(DatabaseReadersTest, AReaderNeedsADatabase) {
  testing::TempDir dir;
  Options ro = Small();
  ro.read_only = true;
  EXPECT_TRUE(Database::Open(dir.File("none"), ro).status().IsNotFound());
  EXPECT_FALSE(std::filesystem::exists(dir.File("none")));
}

// Reader threads query a read-only open while another thread refreshes it and a writer
// inserts: every answer is OK and the reader ends at the writer's state (run under TSan too).
TEST(DatabaseReadersTest, ReadersQueryAndRefreshWhileAWriterWorks) {
  testing::TempDir dir;
  const std::string path = dir.File("db");
  auto writer = Database::Open(path, Small()).value();
  InsertSome(writer.get(), 8);
  ASSERT_TRUE(writer->Build().ok());
  Options ro = Small();
  ro.read_only = true;
  auto reader = Database::Open(path, ro).value();
  const MeshId stable = reader->FindByName("m0").value();
  std::atomic<bool> done{false};
  std::atomic<int> failures{0}, queries{0};
  std::vector<std::thread> threads;
  for (int t = 0; t < 2; ++t) {
    threads.emplace_back([&] {
      while (!done.load()) {
        if (!reader->QueryById(stable, {.top = 3}).ok() || !reader->List().ok()) ++failures;
        ++queries;
      }
    });
  }
  threads.emplace_back([&] {
    while (!done.load()) {
      if (!reader->Refresh().ok()) ++failures;
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
  });
  InsertSome(writer.get(), 4, 8);
  while (queries.load() < 10) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  done = true;
  for (std::thread& t : threads) t.join();
  EXPECT_EQ(failures.load(), 0);
  ASSERT_OK(reader->Refresh());
  EXPECT_EQ(Names(*reader), Names(*writer));
}

TEST(DatabaseProcessesTest, AWriterWaitsForAnotherProcessThenNamesIt) {
  testing::TempDir dir;
  const std::string path = dir.File("db");
  { ASSERT_TRUE(Database::Open(path, Small()).ok()); }
  const std::string ready = dir.File("ready");
  Child holder({"hold", path, ready, "2"});
  ASSERT_GT(holder.pid(), 0);
  for (int i = 0; i < 600 && !std::filesystem::exists(ready); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  ASSERT_TRUE(std::filesystem::exists(ready));

  // No wait: fails at once, naming the holder.
  Result<std::unique_ptr<Database>> at_once = Database::Open(path, Small());
  ASSERT_TRUE(at_once.status().IsFailedPrecondition()) << at_once.status().ToString();
  EXPECT_NE(at_once.status().message().find("pid " + std::to_string(holder.pid())), std::string::npos)
      << at_once.status().message();
  EXPECT_NE(at_once.status().message().find("process_child"), std::string::npos) << at_once.status().message();
  // A reader is not kept out.
  Options ro = Small();
  ro.read_only = true;
  EXPECT_TRUE(Database::Open(path, ro).ok());
  // Waiting: opens once the holder has let go.
  Options wait = Small();
  wait.lock_wait_seconds = 60;
  Result<std::unique_ptr<Database>> waited = Database::Open(path, wait);
  EXPECT_TRUE(waited.ok()) << waited.status().ToString();
  EXPECT_EQ(holder.Wait(), 0);

  // A bounded wait ends with the same clear failure, saying how long it waited.
  waited->reset();  // let go, so that another child can take it
  Child longer({"hold", path, dir.File("ready2"), "30"});
  for (int i = 0; i < 600 && !std::filesystem::exists(dir.File("ready2")); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  Options brief = Small();
  brief.lock_wait_seconds = 1;
  const Result<std::unique_ptr<Database>> timed_out = Database::Open(path, brief);
  ASSERT_TRUE(timed_out.status().IsFailedPrecondition()) << timed_out.status().ToString();
  EXPECT_NE(timed_out.status().message().find("waited 1 s"), std::string::npos) << timed_out.status().message();
  EXPECT_NE(timed_out.status().message().find("pid " + std::to_string(longer.pid())), std::string::npos);
}

// Reader processes list and query while a writer process inserts, removes and builds: every
// state a reader saw is one the writer committed, and readers never fail.
TEST(DatabaseProcessesTest, ReadersBesideAWriterSeeOnlyCommittedStates) {
  testing::TempDir dir;
  const std::string path = dir.File("db");
  { ASSERT_TRUE(Database::Open(path, Small()).ok()); }
  Child writer({"write", path, dir.File("writer.log"), "7", "36"});
  std::vector<std::unique_ptr<Child>> readers;
  for (int r = 0; r < 2; ++r) {
    const std::string log = dir.File("reader" + std::to_string(r) + ".log");
    readers.push_back(std::make_unique<Child>(std::vector<std::string>{"read", path, log, "150"}));
  }
  EXPECT_EQ(writer.Wait(), 0);
  for (auto& r : readers) EXPECT_EQ(r->Wait(), 0);
  const std::vector<std::string> committed = Lines(dir.File("writer.log"));
  ASSERT_EQ(committed.size(), 37u);
  const std::set<std::string> states(committed.begin(), committed.end());
  std::set<std::string> seen;
  for (int r = 0; r < 2; ++r) {
    const std::vector<std::string> lines = Lines(dir.File("reader" + std::to_string(r) + ".log"));
    EXPECT_EQ(lines.size(), 150u);
    for (const std::string& line : lines) {
      EXPECT_TRUE(states.count(line)) << "a reader saw a state the writer never committed: " << line;
      seen.insert(line);
    }
  }
  // The readers followed the writer rather than staying on the state they opened on.
  EXPECT_GT(seen.size(), 2u);
}

}  // namespace
}  // namespace shapedb
