// Live by default (issue 17): a database's first build is maintained, later plain builds keep
// its mode, and from then on every insert, classified or not, is a query target and
// queryable by id in the same write; exact databases stay exact until asked otherwise.
#include <gtest/gtest.h>

#include "engine/common/random.h"
#include "tests/test_util.h"

namespace shapedb {
namespace {

class DatabaseLiveTest : public ::testing::Test {
 protected:
  void SetUp() override {
    db_ = Database::Open(path(), testing::FastOptions()).value();
    for (int i = 0; i < 10; ++i) ASSERT_TRUE(Insert(i, /*classified=*/i != 9).ok());
  }
  std::string path() const { return dir_.File("db"); }
  static std::string Class(int i) { return ProceduralClasses()[static_cast<std::size_t>(i) % 4]; }
  Result<MeshId> Insert(int i, bool classified) {
    return db_->Insert(GenerateShape(Class(i), static_cast<std::uint64_t>(i)).value(),
                       {.name = "m" + std::to_string(i), .class_name = classified ? Class(i) : "", .create_class = true});
  }
  static BuildOptions Mode(BuildMode mode, int truncation = 0) {
    BuildOptions o;
    o.mode = mode;
    o.truncation = truncation;
    return o;
  }
  testing::TempDir dir_;
  std::unique_ptr<Database> db_;
};

TEST_F(DatabaseLiveTest, TheFirstBuildIsMaintainedAndLaterPlainBuildsKeepTheMode) {
  BuildReport r = db_->Build().value();
  EXPECT_TRUE(r.maintained);
  EXPECT_EQ(r.truncation, 128);
  DistinctionInfo info = db_->GetDistinctionInfo().value();
  EXPECT_TRUE(info.maintained && info.complete);
  EXPECT_EQ(info.truncation, 128);
  // A plain build keeps the mode and its R.
  ASSERT_TRUE(db_->Build(Mode(BuildMode::kMaintained, 4)).ok());
  r = db_->Build().value();
  EXPECT_TRUE(r.maintained);
  EXPECT_EQ(r.truncation, 4);
  // Exact stays exact through plain builds until a maintained one.
  r = db_->Build(Mode(BuildMode::kExact)).value();
  EXPECT_FALSE(r.maintained);
  EXPECT_EQ(r.truncation, 0);
  r = db_->Build().value();
  EXPECT_FALSE(r.maintained);
  EXPECT_EQ(db_->GetDistinctionInfo().value().truncation, 0);
  // An exact database opened again (as one built before live-by-default) keeps working, and
  // a plain build keeps it exact.
  db_.reset();
  db_ = Database::Open(path(), testing::FastOptions()).value();
  EXPECT_FALSE(db_->GetDistinctionInfo().value().maintained);
  EXPECT_FALSE(db_->Build().value().maintained);
  r = db_->Build(Mode(BuildMode::kMaintained)).value();
  EXPECT_TRUE(r.maintained);
  EXPECT_EQ(r.truncation, 128);
  EXPECT_OK(db_->CheckDeep());
}

// Every insert, classified or not, is a query target and can be queried by id from the write
// that inserts it; a mesh's own file finds it first.
TEST_F(DatabaseLiveTest, AnInsertIsATargetAndQueryableInItsOwnWrite) {
  ASSERT_TRUE(db_->Build().ok());
  for (const bool classified : {true, false}) {
    const Mesh mesh = GenerateShape("airplane", classified ? 5150 : 5151).value();
    const std::string file = dir_.File(classified ? "new.off" : "new-unclassified.off");
    ASSERT_OK(WriteMeshFile(file, mesh));
    const MeshId id = db_->InsertFile(file, {.class_name = classified ? "airplane" : "", .create_class = true}).value();
    EXPECT_TRUE(db_->GetDistinctionInfo().value().complete);
    const MeshDistinction d = db_->GetDistinction(id).value();
    EXPECT_EQ(d.scales.front().selected_by_prediction, !classified);
    const QueryResult by_id = db_->QueryById(id, {}).value();
    EXPECT_FALSE(by_id.stale);
    EXPECT_FALSE(by_id.matches.empty());
    const QueryResult by_file = db_->QueryFile(file, {}).value();
    ASSERT_FALSE(by_file.matches.empty());
    EXPECT_EQ(by_file.matches.front().id, id) << (classified ? "classified" : "unclassified");
    EXPECT_EQ(by_file.targets, db_->List().value().size());
  }
  EXPECT_OK(db_->CheckDeep());
}

// Random inserts (classified and not), removes, reclassifications and reopens on a database
// that is maintained only because it is the default: check --deep holds after each.
TEST_F(DatabaseLiveTest, DefaultMaintenanceStaysExactThroughRandomWritesAndReopens) {
  ASSERT_TRUE(db_->Build().ok());
  engine::Rng rng(17);
  int next = 10;
  for (int step = 0; step < 12; ++step) {
    const double u = rng.Uniform();
    const std::vector<MeshInfo> meshes = db_->List().value();
    if (u < 0.45 || meshes.size() < 4) {
      ASSERT_TRUE(Insert(next, rng.Uniform() < 0.7).ok());
      ++next;
    } else if (u < 0.7) {
      const MeshInfo& m =
          meshes[static_cast<std::size_t>(rng.UniformInt(0, static_cast<std::int64_t>(meshes.size()) - 1))];
      ASSERT_OK(db_->Remove(m.id));
    } else if (u < 0.85) {
      const MeshInfo& m =
          meshes[static_cast<std::size_t>(rng.UniformInt(0, static_cast<std::int64_t>(meshes.size()) - 1))];
      ASSERT_OK(db_->SetClass(m.id, m.class_name.empty() ? Class(step) : "", {.create_class = true}));
    } else {
      db_.reset();
      db_ = Database::Open(path(), testing::FastOptions()).value();
    }
    const DistinctionInfo info = db_->GetDistinctionInfo().value();
    EXPECT_TRUE(info.maintained && info.complete) << "step " << step;
    CheckReport report;
    const Status s = db_->CheckDeep(&report);
    ASSERT_TRUE(s.ok()) << "step " << step << ": " << s.ToString();
  }
}

}  // namespace
}  // namespace shapedb
