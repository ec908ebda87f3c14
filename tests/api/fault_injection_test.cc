// Fault injection under the whole Database: a file system that fails the Nth write, sync,
// rename or read (once or forever), runs out of space, or loses power and with it every
// unsynced byte; and damaged WAL and table files. Every operation must succeed or return an
// error, never crash; after reopening, the database passes its check and holds the
// acknowledged state (plus, for each failed operation, all or nothing of it), or reports the
// damage as Corruption.
//
// SHAPEDB_FAULT_ROUNDS scales the number of random scenarios per kind (default 6; the long
// form in tests/run_reliability.sh runs many more).
//
// Scenarios start from a database that was closed and reopened, so that its data is read
// from table files (read faults), and reopen it now and then (renames happen at open).
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <string>

#include <gtest/gtest.h>

#include "api/database_impl.h"
#include "engine/common/random.h"
#include "tests/storage/fault_fs.h"
#include "tests/test_util.h"

namespace shapedb {
namespace {

namespace fs = std::filesystem;
using testing::FaultFs;
using testing::FaultKind;
using State = std::map<std::string, std::string>;  // mesh name -> class

int Rounds() {
  const char* env = std::getenv("SHAPEDB_FAULT_ROUNDS");
  return env ? std::max(1, std::atoi(env)) : 3;
}

struct Op {
  enum Kind { kInsert, kRemove, kClass, kBuild, kReopen } kind;
  std::string name, cls;
  bool sync = false;
};

void Apply(const Op& op, State* s) {
  if (op.kind == Op::kInsert) (*s)[op.name] = op.cls;
  if (op.kind == Op::kRemove) s->erase(op.name);
  if (op.kind == Op::kClass && s->contains(op.name)) (*s)[op.name] = op.cls;
}

// Tallies for the printed figures.
struct Tally {
  std::map<std::string, int> scenarios, injected, failed_ops, bad;
};
Tally& Totals() {
  static Tally t;
  return t;
}

class Scenario {
 public:
  explicit Scenario(std::uint64_t seed) : rng_(seed), fs_(std::make_shared<FaultFs>()), env_(testing::EnvOver(fs_)) {}

  std::string path() const { return dir_.File("db"); }
  FaultFs& fs() { return *fs_; }

  // A database with a few classified meshes, built, opened on the fault file system.
  void Setup() {
    auto db = DatabaseImpl::TEST_OpenOn(path(), testing::FastOptions(), env_);
    ASSERT_TRUE(db.ok()) << db.status().ToString();
    db_ = std::move(*db);
    for (int i = 0; i < 4; ++i) {
      Op op{Op::kInsert, "s" + std::to_string(i), i % 2 ? "odd" : "even", true};
      ASSERT_TRUE(Run(op).ok());
      Apply(op, &acked_);
      log_.push_back({op, true});
      synced_prefix_ = log_.size();
    }
    ASSERT_TRUE(db_->Build(MaintainedBuild(true)).ok());
    log_.push_back({Op{Op::kBuild, "", "", false}, true});
    db_.reset();
    ASSERT_TRUE(Run(Op{Op::kReopen, "", "", false}).ok());
  }

  // Most builds keep distinction maintained (R = 3), so that the failing writes carry
  // incremental maintenance; the others switch back to exact batch distinction.
  static BuildOptions MaintainedBuild(bool maintained) {
    BuildOptions o;
    o.mode = maintained ? BuildMode::kMaintained : BuildMode::kExact;
    o.truncation = maintained ? 3 : 0;
    return o;
  }

  Op RandomOp() {
    const double r = rng_.Uniform();
    Op op;
    op.sync = rng_.Uniform() < 0.5;
    if (r < 0.45 || acked_.empty()) {
      op.kind = Op::kInsert;
      op.name = "n" + std::to_string(counter_++);
      op.cls = rng_.Uniform() < 0.5 ? "odd" : "even";
    } else {
      auto it = acked_.begin();
      std::advance(it, rng_.UniformInt(0, static_cast<std::int64_t>(acked_.size()) - 1));
      op.name = it->first;
      if (r < 0.65) {
        op.kind = Op::kRemove;
      } else if (r < 0.82) {
        op.kind = Op::kClass;
        op.cls = rng_.Uniform() < 0.5 ? "odd" : "third";
      } else if (r < 0.9) {
        op.kind = Op::kBuild;
      } else {
        op.kind = Op::kReopen;
      }
    }
    return op;
  }

  Status Run(const Op& op) {
    if (op.kind == Op::kReopen) {
      db_.reset();
      Options o = testing::FastOptions();
      o.create_if_missing = false;
      Result<std::unique_ptr<Database>> db = DatabaseImpl::TEST_OpenOn(path(), o, env_);
      if (!db.ok()) return db.status();
      db_ = std::move(*db);
      return Status::OK();
    }
    if (!db_) return Status::FailedPrecondition("the database failed to reopen");
    WriteOptions w;
    w.sync = op.sync;
    switch (op.kind) {
      case Op::kInsert: {
        InsertOptions io;
        io.name = op.name;
        io.class_name = op.cls;
        io.create_class = true;
        io.write = w;
        const auto shapes = ProceduralClasses();
        auto mesh = GenerateShape(shapes[static_cast<std::size_t>(counter_ % shapes.size())], counter_);
        if (!mesh.ok()) return mesh.status();
        return db_->Insert(*mesh, io).status();
      }
      case Op::kRemove: {
        Result<MeshId> id = db_->FindByName(op.name);
        if (!id.ok()) return id.status();
        return db_->Remove(*id, w);
      }
      case Op::kClass: {
        Result<MeshId> id = db_->FindByName(op.name);
        if (!id.ok()) return id.status();
        return db_->SetClass(*id, op.cls, {.create_class = true, .write = w});
      }
      case Op::kBuild: return db_->Build(MaintainedBuild(rng_.Uniform() < 0.7)).status();
      case Op::kReopen: break;
    }
    return Status::OK();
  }

  // Runs `n` random operations, recording which were acknowledged; reads in between must
  // succeed with a possible state or fail.
  void RunOps(int n, const std::string& kind) {
    for (int i = 0; i < n; ++i) {
      const Op op = RandomOp();
      const Status s = Run(op);
      log_.push_back({op, s.ok()});
      if (s.ok()) {
        Apply(op, &acked_);
        if (op.sync) synced_prefix_ = log_.size();
      } else {
        ++Totals().failed_ops[kind];
      }
      Result<std::vector<MeshInfo>> listed =
          db_ ? db_->List() : Result<std::vector<MeshInfo>>(Status::FailedPrecondition("closed"));
      if (listed.ok()) {
        EXPECT_TRUE(Possible(ToState(*listed))) << "a read during faults saw a state no operation sequence explains";
      }
    }
  }

  void Close() { db_.reset(); }

  // One acknowledged insert (the log then holds at least this record).
  void InsertOne() {
    Op op{Op::kInsert, "last" + std::to_string(counter_++), "even", true};
    const Status st = Run(op);
    ASSERT_TRUE(st.ok()) << st.ToString();
    Apply(op, &acked_);
    log_.push_back({op, true});
    synced_prefix_ = log_.size();
  }

  // Whether `s` is the acknowledged operations plus all or nothing of each failed one.
  bool Possible(const State& s) const {
    std::vector<std::size_t> failed;
    for (std::size_t i = 0; i < log_.size(); ++i) {
      if (!log_[i].second && log_[i].first.kind != Op::kBuild && log_[i].first.kind != Op::kReopen) failed.push_back(i);
    }
    if (failed.size() > 12) failed.resize(12);  // later failures then count as absent
    for (std::uint64_t mask = 0; mask < (1ull << failed.size()); ++mask) {
      State t = base_;
      std::size_t f = 0;
      for (std::size_t i = 0; i < log_.size(); ++i) {
        bool take = log_[i].second;
        if (f < failed.size() && failed[f] == i) take = (mask >> f++) & 1;
        if (take) Apply(log_[i].first, &t);
      }
      if (t == s) return true;
    }
    return false;
  }

  // Whether `s` is the state after the first j logged operations, for some j >= the last
  // synced acknowledged one, or any j when `synced_survive` is false (operations after a
  // power cut failed and never count).
  bool PossibleAfterPowerLoss(const State& s, bool synced_survive = true) const {
    State t = base_;
    for (std::size_t j = 0; j <= log_.size(); ++j) {
      if (j > 0 && log_[j - 1].second) Apply(log_[j - 1].first, &t);
      if ((j >= synced_prefix_ || !synced_survive) && t == s) return true;
    }
    return false;
  }

  void MarkBase() {
    base_ = acked_;
    log_.clear();
    synced_prefix_ = 0;
  }
  const State& acked() const { return acked_; }

  static State ToState(const std::vector<MeshInfo>& meshes) {
    State s;
    for (const MeshInfo& m : meshes) s[m.name] = m.class_name;
    return s;
  }

  engine::Rng& rng() { return rng_; }

 private:
  testing::TempDir dir_;
  engine::Rng rng_;
  std::shared_ptr<FaultFs> fs_;
  std::shared_ptr<rocksdb::Env> env_;
  std::unique_ptr<Database> db_;
  State base_, acked_;
  std::vector<std::pair<Op, bool>> log_;
  std::size_t synced_prefix_ = 0;
  std::uint64_t counter_ = 0;
};

// Reopens the database on the plain file system. Returns the state, or nullopt when the
// damage was reported as Corruption (at open or by the check); any other failure is a test
// failure.
std::optional<State> Reopen(const std::string& path, bool damage_expected, std::string* why) {
  Options o = testing::FastOptions();
  o.create_if_missing = false;
  Result<std::unique_ptr<Database>> db = Database::Open(path, o);
  if (!db.ok()) {
    *why = db.status().ToString();
    EXPECT_TRUE(damage_expected && db.status().IsCorruption()) << "reopen failed: " << *why;
    return std::nullopt;
  }
  CheckReport report;
  // Deep: stored distinction (maintained or exact) must equal a computation from scratch.
  const Status check = (*db)->CheckDeep(&report);
  if (!check.ok()) {
    *why = check.ToString();
    EXPECT_TRUE(damage_expected && check.IsCorruption()) << "check failed: " << *why;
    return std::nullopt;
  }
  Result<std::vector<MeshInfo>> listed = (*db)->List();
  if (!listed.ok()) {
    *why = listed.status().ToString();
    EXPECT_TRUE(damage_expected && listed.status().IsCorruption()) << *why;
    return std::nullopt;
  }
  // The reopened database takes writes again.
  auto mesh = GenerateShape(ProceduralClasses().front(), 1);
  if (!mesh.ok()) return std::nullopt;
  InsertOptions io;
  io.name = "after_reopen";
  EXPECT_TRUE((*db)->Insert(*mesh, io).ok());
  EXPECT_TRUE((*db)->Remove((*db)->FindByName("after_reopen").value()).ok());
  return Scenario::ToState(*listed);
}

struct FaultCase {
  FaultKind kind;
  bool forever;
};

class FaultInjectionTest : public ::testing::TestWithParam<FaultCase> {};

TEST_P(FaultInjectionTest, FailedOperationsAreAllOrNothingAndNothingAcknowledgedIsLost) {
  const FaultCase c = GetParam();
  const std::string label = std::string(testing::FaultKindName(c.kind)) + (c.forever ? "-forever" : "-once");
  for (int round = 0; round < Rounds(); ++round) {
    Scenario s(1000 * static_cast<std::uint64_t>(c.kind) + 17 * static_cast<std::uint64_t>(round) + c.forever);
    ASSERT_NO_FATAL_FAILURE(s.Setup());
    s.MarkBase();
    // Reads are far more frequent than the others; spread the trigger over the run.
    const std::int64_t span = c.kind == FaultKind::kRead     ? 150
                              : c.kind == FaultKind::kWrite  ? 120
                              : c.kind == FaultKind::kRename ? 3
                                                             : 12;
    s.fs().Arm(c.kind, static_cast<std::uint64_t>(s.rng().UniformInt(1, span)), c.forever);
    s.RunOps(8, label);
    s.Close();
    const std::uint64_t injected = s.fs().injected(c.kind);
    s.fs().Heal();
    std::string why;
    const std::optional<State> state = Reopen(s.path(), /*damage_expected=*/false, &why);
    ++Totals().scenarios[label];
    Totals().injected[label] += static_cast<int>(injected);
    if (!state || !s.Possible(*state)) {
      ++Totals().bad[label];
      ADD_FAILURE() << label << " round " << round << ": after reopening, the state is not the acknowledged one ("
                    << why << ")";
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Kinds, FaultInjectionTest,
                         ::testing::Values(FaultCase{FaultKind::kWrite, false}, FaultCase{FaultKind::kWrite, true},
                                           FaultCase{FaultKind::kSync, false}, FaultCase{FaultKind::kSync, true},
                                           FaultCase{FaultKind::kRename, false}, FaultCase{FaultKind::kRename, true},
                                           FaultCase{FaultKind::kRead, false}, FaultCase{FaultKind::kRead, true}),
                         [](const ::testing::TestParamInfo<FaultCase>& p) {
                           return std::string(testing::FaultKindName(p.param.kind)) +
                                  (p.param.forever ? "Forever" : "Once");
                         });

TEST(FaultInjection, DiskFullFailsWritesAndLosesNothing) {
  for (int round = 0; round < Rounds(); ++round) {
    Scenario s(7000 + static_cast<std::uint64_t>(round));
    ASSERT_NO_FATAL_FAILURE(s.Setup());
    s.MarkBase();
    s.fs().SetSpaceLeft(s.rng().UniformInt(0, 400000));
    s.RunOps(8, "disk-full");
    s.Close();
    Totals().injected["disk-full"] += static_cast<int>(s.fs().no_space_refusals());
    s.fs().Heal();
    std::string why;
    const std::optional<State> state = Reopen(s.path(), false, &why);
    ++Totals().scenarios["disk-full"];
    if (!state || !s.Possible(*state)) {
      ++Totals().bad["disk-full"];
      ADD_FAILURE() << "disk full, round " << round << ": " << why;
    }
  }
}

TEST(FaultInjection, PowerLossKeepsEverySyncedWriteAndAPrefixOfTheRest) {
  for (int round = 0; round < Rounds(); ++round) {
    Scenario s(8000 + static_cast<std::uint64_t>(round));
    ASSERT_NO_FATAL_FAILURE(s.Setup());
    s.MarkBase();
    s.RunOps(static_cast<int>(s.rng().UniformInt(1, 8)), "power-loss");
    s.fs().CutPower();
    s.RunOps(2, "power-loss");  // fail: the machine is off
    s.Close();
    s.fs().DropUnsyncedData();
    s.fs().Heal();
    ++Totals().injected["power-loss"];
    std::string why;
    const std::optional<State> state = Reopen(s.path(), false, &why);
    ++Totals().scenarios["power-loss"];
    if (!state || !s.PossibleAfterPowerLoss(*state)) {
      ++Totals().bad["power-loss"];
      ADD_FAILURE() << "power loss, round " << round << ": a synced write was lost or the state is no prefix (" << why
                    << ")";
    }
  }
}

// The newest file whose name ends with `suffix`, or empty.
std::string Newest(const std::string& dir, const std::string& suffix) {
  std::string best;
  fs::file_time_type t{};
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string p = e.path().string();
    if (p.size() < suffix.size() || p.compare(p.size() - suffix.size(), suffix.size(), suffix) != 0) continue;
    if (fs::file_size(p) == 0) continue;
    if (best.empty() || e.last_write_time() > t) {
      best = p;
      t = e.last_write_time();
    }
  }
  return best;
}

void FlipByte(const std::string& file, std::uint64_t offset, std::uint8_t mask) {
  std::fstream f(file, std::ios::in | std::ios::out | std::ios::binary);
  f.seekg(static_cast<std::streamoff>(offset));
  char c = 0;
  f.get(c);
  f.seekp(static_cast<std::streamoff>(offset));
  f.put(static_cast<char>(c ^ static_cast<char>(mask)));
}

enum class Damage { kFlipWal, kTruncateWal, kFlipTable, kTruncateTable };

std::string DamageName(Damage d) {
  switch (d) {
    case Damage::kFlipWal: return "FlipWal";
    case Damage::kTruncateWal: return "TruncateWal";
    case Damage::kFlipTable: return "FlipTable";
    case Damage::kTruncateTable: return "TruncateTable";
  }
  return "?";
}

class DamagedFileTest : public ::testing::TestWithParam<Damage> {};

// A damaged log or table: the database reports Corruption, or holds exactly the acknowledged
// state. A log cut short is what a crash leaves, so there a prefix of the acknowledged
// operations is also correct (RocksDB's point-in-time recovery); a cut table is reported.
TEST_P(DamagedFileTest, IsReportedOrHarmless) {
  const Damage d = GetParam();
  const bool wal = d == Damage::kFlipWal || d == Damage::kTruncateWal;
  const char* label[] = {"flip-wal", "truncate-wal", "flip-sst", "truncate-sst"};
  int reported = 0, harmless = 0;
  for (int round = 0; round < 2 * Rounds(); ++round) {
    Scenario s(9000 + 100 * static_cast<std::uint64_t>(d) + static_cast<std::uint64_t>(round));
    ASSERT_NO_FATAL_FAILURE(s.Setup());  // logged too: a cut log may lose the setup's writes
    s.RunOps(6, label[static_cast<int>(d)]);
    ASSERT_NO_FATAL_FAILURE(s.InsertOne());
    // A clean close flushes the log into tables; for log damage, "crash" instead (no flush),
    // so that the acknowledged writes live only in the log.
    if (wal) s.fs().CutPower();
    s.Close();
    s.fs().Heal();
    const std::string file = Newest(s.path(), wal ? ".log" : ".sst");
    ASSERT_FALSE(file.empty());
    const auto size = static_cast<std::int64_t>(fs::file_size(file));
    if (d == Damage::kFlipWal || d == Damage::kFlipTable) {
      FlipByte(file, static_cast<std::uint64_t>(s.rng().UniformInt(0, size - 1)),
               static_cast<std::uint8_t>(1u << s.rng().UniformInt(0, 7)));
    } else {
      fs::resize_file(file, static_cast<std::uintmax_t>(s.rng().UniformInt(0, size - 1)));
    }
    ++Totals().injected[label[static_cast<int>(d)]];
    ++Totals().scenarios[label[static_cast<int>(d)]];
    std::string why;
    const std::optional<State> state = Reopen(s.path(), /*damage_expected=*/true, &why);
    if (!state) {
      ++reported;
      continue;
    }
    const bool ok = *state == s.acked() ||
                    (d == Damage::kTruncateWal && s.PossibleAfterPowerLoss(*state, /*synced_survive=*/false));
    if (ok) {
      ++harmless;
    } else {
      ++Totals().bad[label[static_cast<int>(d)]];
      ADD_FAILURE() << label[static_cast<int>(d)] << " round " << round << " (" << file
                    << "): the database opened and passed its check with a state that is not the acknowledged one";
    }
  }
  std::printf("[fault injection] %s: %d reported as corruption, %d harmless\n", label[static_cast<int>(d)], reported,
              harmless);
}

INSTANTIATE_TEST_SUITE_P(Files, DamagedFileTest,
                         ::testing::Values(Damage::kFlipWal, Damage::kTruncateWal, Damage::kFlipTable,
                                           Damage::kTruncateTable),
                         [](const ::testing::TestParamInfo<Damage>& p) { return DamageName(p.param); });

// Prints the figures once every scenario ran.
class PrintTotals : public ::testing::Environment {
 public:
  void TearDown() override {
    for (const auto& [kind, n] : Totals().scenarios) {
      std::printf(
          "[fault injection] %-14s scenarios %4d  faults injected %5d  failed operations %4d  bad outcomes %d\n",
          kind.c_str(), n, Totals().injected[kind], Totals().failed_ops[kind], Totals().bad[kind]);
    }
  }
};
const auto* const kPrintTotals = ::testing::AddGlobalTestEnvironment(new PrintTotals);

}  // namespace
}  // namespace shapedb
