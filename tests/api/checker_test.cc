// The checker (api/checker.h) on its own: a consistent store passes; the id counter, and each
// kind of distinction record, are compared with what they must be; a record that decodes but
// differs from a computation from scratch is found only by the deep check.
#include "api/checker.h"

#include <cmath>
#include <limits>

#include <gtest/gtest.h>

#include "tests/api/built_store.h"

namespace shapedb {
namespace {

MeshId FirstClassified(const storage::Store& store) {
  MeshId id = 0;
  EXPECT_TRUE(store
                  .ForEachMesh(nullptr,
                               [&](const MeshInfo& m) {
                                 if (id == 0 && !m.class_name.empty()) id = m.id;
                                 return Status::OK();
                               })
                  .ok());
  return id;
}

TEST(CheckerTest, AConsistentStorePassesEveryCheck) {
  for (bool maintained : {false, true}) {
    testing::TempDir dir;
    testing::BuiltStore b = testing::MakeBuiltStore(dir.File("db"), maintained);
    const Checker checker(b.store.get(), &b.config);
    CheckReport r;
    ASSERT_TRUE(checker.CheckStore(&r).ok());
    ASSERT_TRUE(checker.CheckIdCounter(b.store->ReadMeta(nullptr).value().next_mesh_id, &r).ok());
    ASSERT_TRUE(checker.CheckDistinction(&r, *LocalShards()).ok());
    EXPECT_TRUE(r.problems.empty()) << r.problems.front();
    EXPECT_EQ(r.meshes, 12u);
    EXPECT_GT(r.records, 12u);
    EXPECT_TRUE(Checker::Verdict(r).ok());
  }
}

TEST(CheckerTest, AnIdCounterThatDiffersFromTheStoreIsAProblem) {
  testing::TempDir dir;
  testing::BuiltStore b = testing::MakeBuiltStore(dir.File("db"), false);
  const Checker checker(b.store.get(), &b.config);
  CheckReport r;
  ASSERT_TRUE(checker.CheckIdCounter(b.store->ReadMeta(nullptr).value().next_mesh_id - 1, &r).ok());
  ASSERT_EQ(r.problems.size(), 1u);
  EXPECT_NE(r.problems.front().find("next mesh id"), std::string::npos) << r.problems.front();
  const Status v = Checker::Verdict(r);
  EXPECT_TRUE(v.IsCorruption());
  EXPECT_NE(v.message().find("1 problem(s) found"), std::string::npos) << v.ToString();
}

// A score changed by one ulp decodes and cross-checks fine: only the recomputation sees it.
TEST(CheckerTest, OnlyTheDeepCheckFindsADistinctionRecordThatDiffersFromScratch) {
  for (bool maintained : {false, true}) {
    testing::TempDir dir;
    testing::BuiltStore b = testing::MakeBuiltStore(dir.File("db"), maintained);
    const MeshId id = FirstClassified(*b.store);
    storage::DistinctionRecord d = b.store->ReadDistinction(nullptr, 1, id).value().value();
    // Upward: a maintained state keeps gains (above 1 where a list holds several hits).
    d.scores[3] = std::nextafter(d.scores[3], std::numeric_limits<float>::infinity());
    storage::Store::Batch batch;
    batch.PutDistinction(1, id, d);
    ASSERT_TRUE(b.store->Write(batch, false).ok());
    const Checker checker(b.store.get(), &b.config);
    CheckReport r;
    ASSERT_TRUE(checker.CheckStore(&r).ok());
    EXPECT_TRUE(r.problems.empty()) << r.problems.front();
    ASSERT_TRUE(checker.CheckDistinction(&r, *LocalShards()).ok());
    ASSERT_EQ(r.problems.size(), 1u);
    EXPECT_EQ(r.problems.front(), "deep: distinction of mesh " + std::to_string(id) +
                                      " at scale index 1 differs from a computation from scratch");
  }
}

TEST(CheckerTest, TheDeepCheckFindsAMissingRList) {
  testing::TempDir dir;
  testing::BuiltStore b = testing::MakeBuiltStore(dir.File("db"), /*maintained=*/true);
  const MeshId id = FirstClassified(*b.store);
  ASSERT_TRUE(b.store->ReadRList(nullptr, 0, id, 5).value().has_value());
  storage::Store::Batch batch;
  batch.DeleteRList(0, id, 5);
  ASSERT_TRUE(b.store->Write(batch, false).ok());
  const Checker checker(b.store.get(), &b.config);
  CheckReport r;
  ASSERT_TRUE(checker.CheckDistinction(&r, *LocalShards()).ok());
  ASSERT_EQ(r.problems.size(), 2u);
  EXPECT_NE(r.problems[0].find("R-lists stored"), std::string::npos) << r.problems[0];
  EXPECT_EQ(r.problems[1], "deep: R-list of point 5 of mesh " + std::to_string(id) + " at scale index 0 is missing");
}

// Approximate lists are not recomputed but loaded, and a sample is compared with exact lists:
// a sound database passes (on 12 meshes the graph proposes every mesh, so recall is 1), an
// entry at a descriptor other than its mesh's nearest is found, and so is a list out of order.
TEST(CheckerTest, TheDeepCheckSamplesApproximateListsAndFindsACorruptedOne) {
  testing::TempDir dir;
  testing::BuiltStore b =
      testing::MakeBuiltStore(dir.File("db"), /*maintained=*/true, DescriptorType::kHsd, /*approximate_lists_from=*/2);
  ASSERT_TRUE(b.store->ReadDistinctionState(nullptr).value().value().approximate_lists());
  const Checker checker(b.store.get(), &b.config);
  {
    CheckReport r;
    ASSERT_TRUE(checker.CheckDistinction(&r, *LocalShards()).ok());
    EXPECT_TRUE(r.problems.empty()) << r.problems.front();
    EXPECT_TRUE(r.deep_recomputed);
    EXPECT_GT(r.lists_sampled, 0u);
    EXPECT_EQ(r.list_recall, 1.0);
  }
  const MeshId id = FirstClassified(*b.store);
  const storage::RListRecord good = b.store->ReadRList(nullptr, 0, id, 0).value().value();
  ASSERT_GE(good.list.size(), 2u);
  // Every list is sampled (fewer than kDeepListSample per scale here), so the corrupted one is.
  storage::RListRecord moved = good;
  moved.list.back().second = (moved.list.back().second + 1) % static_cast<std::uint32_t>(b.config.options.points);
  storage::RListRecord swapped = good;
  std::swap(swapped.list[0], swapped.list[1]);
  for (const auto& [bad, want] : {std::pair{moved, std::string("is not its mesh's nearest")},
                                  std::pair{swapped, std::string("out of order")}}) {
    storage::Store::Batch batch;
    batch.PutRList(0, id, 0, bad);
    ASSERT_TRUE(b.store->Write(batch, false).ok());
    CheckReport r;
    ASSERT_TRUE(checker.CheckDistinction(&r, *LocalShards()).ok());
    ASSERT_FALSE(r.problems.empty()) << want;
    bool named = false;
    for (const std::string& p : r.problems) named = named || p.find(want) != std::string::npos;
    EXPECT_TRUE(named) << want << ": " << r.problems.front();
    storage::Store::Batch restore;
    restore.PutRList(0, id, 0, good);
    ASSERT_TRUE(b.store->Write(restore, false).ok());
  }
}

}  // namespace
}  // namespace shapedb
