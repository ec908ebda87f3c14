// Issue 37 item 1 through the public API: a maintained build over at least
// BuildOptions::approximate_lists_from meshes finds its lists through the HNSW graph
// (index/approximate_lists.h), says so, and stays checkable: the deep check loads the stored
// lists, recomputes every other record from them and samples the lists against exact ones,
// through inserts, reclassifications, removes and a reopen. A build below the size is exact.
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "tests/test_util.h"

namespace shapedb {
namespace {

const std::vector<std::string> kFamilies = {"chair", "table", "airplane", "mug"};

void ExpectDeepCheckPasses(Database& db, bool approximate, const std::string& where) {
  CheckReport report;
  const Status s = db.CheckDeep(&report);
  EXPECT_TRUE(s.ok()) << where << ": " << s.ToString();
  EXPECT_TRUE(report.deep_recomputed) << where;
  EXPECT_EQ(report.lists_sampled > 0, approximate) << where;
  EXPECT_GE(report.list_recall, Options{}.min_list_recall) << where;
}

TEST(DatabaseApproximateListsTest, ABuildAboveTheSizeIsApproximateAndMaintenanceKeepsItCheckable) {
  testing::TempDir dir;
  std::vector<MeshId> ids;
  {
    auto db = Database::Open(dir.File("db"), testing::FastOptions()).value();
    for (int i = 0; i < 20; ++i) {
      const std::string& family = kFamilies[static_cast<std::size_t>(i) % kFamilies.size()];
      InsertOptions o{.name = family + std::to_string(i)};
      if (i % 5 != 0) o.class_name = family, o.create_class = true;
      ids.push_back(db->Insert(GenerateShape(family, static_cast<std::uint64_t>(i)).value(), o).value());
    }
    BuildOptions b;
    b.approximate_lists_from = 21;  // one more than the meshes: exact
    ASSERT_TRUE(db->Build(b).ok());
    EXPECT_FALSE(db->GetDistinctionInfo().value().approximate_lists);
    ExpectDeepCheckPasses(*db, false, "an exact build");
    // An insert takes the lists past the size: only a build decides, so the state stays exact
    // and the deep check recomputes it exactly.
    const MeshId extra = db->Insert(GenerateShape("table", 80).value(), {.name = "extra", .class_name = "table"}).value();
    EXPECT_FALSE(db->GetDistinctionInfo().value().approximate_lists);
    ExpectDeepCheckPasses(*db, false, "an exact state grown past the size");
    ASSERT_OK(db->Remove(extra));
    b.approximate_lists_from = 20;
    ASSERT_TRUE(db->Build(b).ok());
    const DistinctionInfo info = db->GetDistinctionInfo().value();
    EXPECT_TRUE(info.approximate_lists);
    EXPECT_TRUE(info.maintained);
    ExpectDeepCheckPasses(*db, true, "an approximate build");
  }
  auto db = Database::Open(dir.File("db"), testing::FastOptions()).value();
  EXPECT_TRUE(db->GetDistinctionInfo().value().approximate_lists);
  const MeshId loose = db->Insert(GenerateShape("chair", 90).value(), {.name = "loose"}).value();
  ExpectDeepCheckPasses(*db, true, "after an unclassified insert");
  const MeshId labeled = db->Insert(GenerateShape("mug", 91).value(), {.name = "labeled", .class_name = "mug"}).value();
  ExpectDeepCheckPasses(*db, true, "after a classified insert");
  ASSERT_OK(db->SetClass(loose, "chair", {}));
  ASSERT_OK(db->SetClass(ids[1], "", {}));
  ExpectDeepCheckPasses(*db, true, "after reclassifications");
  ASSERT_OK(db->Remove(ids[2]));
  ASSERT_OK(db->Remove(labeled));
  ExpectDeepCheckPasses(*db, true, "after removes");
  EXPECT_TRUE(db->GetDistinctionInfo().value().complete);
  EXPECT_TRUE(db->GetDistinctionInfo().value().approximate_lists);
  // Searched through the default path.
  QueryOptions o;
  o.top = 3;
  const QueryResult r = db->QueryById(ids[4], o).value();
  EXPECT_FALSE(r.matches.empty());
  // An exact mode build has no approximate lists, whatever the size.
  BuildOptions exact;
  exact.mode = BuildMode::kExact;
  exact.approximate_lists_from = 2;
  ASSERT_TRUE(db->Build(exact).ok());
  EXPECT_FALSE(db->GetDistinctionInfo().value().approximate_lists);
}

}  // namespace
}  // namespace shapedb
