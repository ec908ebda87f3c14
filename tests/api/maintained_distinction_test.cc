// Maintained distinction as a subsystem (api/maintained_distinction.h): when it is live, what
// it loads, that Drop forgets everything not committed, and the write helper's rule that a
// write failing after maintenance began drops the in-memory state.
#include "api/maintained_distinction.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "tests/api/built_store.h"
#include "tests/api/database_test_peer.h"

namespace shapedb {
namespace {

std::shared_ptr<const PcaSet> StoredBases(const storage::Store& store, const storage::DescriptorConfig& config) {
  auto set = std::make_shared<PcaSet>();
  set->state = store.ReadPcaState(nullptr).value().value();
  for (DescriptorType t : {DescriptorType::kSd, DescriptorType::kHsd, DescriptorType::kFsd}) {
    for (std::size_t k = 0; k < config.options.scales.size(); ++k) {
      set->bases.emplace(std::make_pair(static_cast<int>(t), static_cast<int>(k)),
                         store.ReadPca(nullptr, t, static_cast<std::uint8_t>(k)).value().value());
    }
  }
  return set;
}

// Every scale's lists and scores, for comparing two in-memory states.
std::vector<index::RListMaintainer::Snapshot> Export(const MaintainedState& s) {
  std::vector<index::RListMaintainer::Snapshot> out;
  for (const auto& m : s.scales) out.push_back(m->Export());
  return out;
}

void ExpectSame(const std::vector<index::RListMaintainer::Snapshot>& a,
                const std::vector<index::RListMaintainer::Snapshot>& b) {
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t k = 0; k < a.size(); ++k) {
    EXPECT_TRUE(a[k].lists == b[k].lists) << "scale " << k;
    // An unclassified mesh's descriptors are listed with NaN scores: equal when both are NaN.
    EXPECT_TRUE(std::equal(a[k].scores.begin(), a[k].scores.end(), b[k].scores.begin(), b[k].scores.end(),
                           [](const auto& x, const auto& y) {
                             return x.first == y.first &&
                                    (x.second == y.second || (std::isnan(x.second) && std::isnan(y.second)));
                           }))
        << "scale " << k;
  }
}

TEST(MaintainedDistinctionTest, NotLiveOnAnExactDatabase) {
  testing::TempDir dir;
  testing::BuiltStore b = testing::MakeBuiltStore(dir.File("db"), /*maintained=*/false);
  MaintainedDistinction m(b.store.get(), &b.config, LocalShards());
  EXPECT_FALSE(m.Ready(*StoredBases(*b.store, b.config)).value());
  EXPECT_EQ(m.state(), nullptr);
  EXPECT_EQ(m.load_seconds(), 0.0);
}

TEST(MaintainedDistinctionTest, NotLiveOnOtherBasesThanTheListsWereBuiltOn) {
  testing::TempDir dir;
  testing::BuiltStore b = testing::MakeBuiltStore(dir.File("db"), /*maintained=*/true);
  MaintainedDistinction m(b.store.get(), &b.config, LocalShards());
  auto other = std::make_shared<PcaSet>(*StoredBases(*b.store, b.config));
  other->state.generation += 1;
  EXPECT_FALSE(m.Ready(*other).value());
  other->state.generation -= 1;
  other->state.complete = false;
  EXPECT_FALSE(m.Ready(*other).value());
  EXPECT_EQ(m.state(), nullptr);
}

TEST(MaintainedDistinctionTest, LoadsTheStoredListsAndDropForgetsWhatWasNotCommitted) {
  testing::TempDir dir;
  testing::BuiltStore b = testing::MakeBuiltStore(dir.File("db"), /*maintained=*/true);
  MaintainedDistinction m(b.store.get(), &b.config, LocalShards());
  const std::shared_ptr<const PcaSet> bases = StoredBases(*b.store, b.config);
  ASSERT_TRUE(m.Ready(*bases).value());
  ASSERT_NE(m.state(), nullptr);
  EXPECT_GT(m.load_seconds(), 0.0);
  EXPECT_EQ(m.state()->meshes.size(), 12u);
  ASSERT_EQ(m.state()->scales.size(), b.config.options.scales.size());
  // Every mesh is in the lists, the unclassified one too.
  for (const auto& s : m.state()->scales) EXPECT_EQ(s->mesh_count(), 12u);
  const auto loaded = Export(*m.state());
  // A removal staged into a batch that is never written...
  std::vector<MeshInfo> meshes;
  ASSERT_TRUE(b.store
                  ->ForEachMesh(nullptr,
                                [&](const MeshInfo& i) {
                                  meshes.push_back(i);
                                  return Status::OK();
                                })
                  .ok());
  storage::Store::Batch batch;
  WriteStats stats;
  ASSERT_TRUE(m.Remove(meshes.front(), &batch, &stats).ok());
  EXPECT_FALSE(batch.empty());
  EXPECT_GT(stats.lists_changed, 0u);
  EXPECT_EQ(m.state()->meshes.count(meshes.front().id), 0u);
  // ...is forgotten by Drop: the next Ready loads the committed state again.
  m.Drop();
  EXPECT_EQ(m.state(), nullptr);
  ASSERT_TRUE(m.Ready(*bases).value());
  EXPECT_EQ(m.state()->meshes.count(meshes.front().id), 1u);
  ExpectSame(Export(*m.state()), loaded);
  // Adopting nothing is the same as dropping.
  m.Adopt(nullptr);
  EXPECT_EQ(m.state(), nullptr);
  EXPECT_EQ(m.load_seconds(), 0.0);
}

// The write helper's rules, on a maintained database whose state a first insert loaded.
class MaintainedWriteTest : public ::testing::Test {
 protected:
  void SetUp() override {
    testing::MakeBuiltStore(dir_.File("db"), /*maintained=*/true).store.reset();
    db_ = Database::Open(dir_.File("db"), testing::FastOptions()).value();
    ASSERT_TRUE(Insert("a", 100).ok());
    ASSERT_NE(state(), nullptr);
  }
  Status Insert(const std::string& name, std::uint64_t seed) {
    return db_->Insert(GenerateShape(cls_, seed).value(), {.name = name, .class_name = cls_, .create_class = true})
        .status();
  }
  DatabaseImpl& impl() { return dynamic_cast<DatabaseImpl&>(*db_); }
  const MaintainedState* state() { return DatabaseTestPeer::Maintained(impl()); }

  testing::TempDir dir_;
  std::unique_ptr<Database> db_;
  const std::string cls_ = ProceduralClasses().front();
};

// The failure rule: a write that fails after the maintained state was updated drops it, and
// the next write starts again from the committed state.
TEST_F(MaintainedWriteTest, AWriteFailingAfterMaintenanceBeganDropsTheState) {
  // An insert whose mesh was never compressed: maintenance records the mesh, then fails.
  Result<PreparedMesh> p = DatabaseTestPeer::Prepare(impl(), GenerateShape(cls_, 101).value(), {.name = "b"});
  ASSERT_TRUE(p.ok());
  p->info.id = 9999;
  p->info.class_name = cls_;
  p->compressed.clear();
  std::vector<PreparedMesh> bad;
  bad.push_back(std::move(p).value());
  const Status s = DatabaseTestPeer::WriteInsert(impl(), bad);
  EXPECT_EQ(s.code(), Status::Code::kFailedPrecondition) << s.ToString();
  EXPECT_EQ(state(), nullptr) << "the touched state must be dropped";
  // Nothing of it was written, and the next write reloads and stays exact.
  EXPECT_TRUE(db_->Get(9999).status().IsNotFound());
  ASSERT_TRUE(Insert("c", 102).ok());
  ASSERT_NE(state(), nullptr);
  EXPECT_EQ(state()->meshes.count(9999), 0u);
  CheckReport report;
  const Status deep = db_->CheckDeep(&report);
  EXPECT_TRUE(deep.ok()) << deep.ToString();
}

// A write that fails before maintenance began (a taken name) keeps the state: dropping it
// would cost a reload for nothing.
TEST_F(MaintainedWriteTest, AWriteFailingBeforeMaintenanceKeepsTheState) {
  const MaintainedState* before = state();
  EXPECT_TRUE(Insert("a", 101).IsAlreadyExists());
  EXPECT_EQ(state(), before);
}

}  // namespace
}  // namespace shapedb
