// Issue 36 items 2 and 3: in a partly labeled database every mesh is in the lists. An
// unclassified mesh has lists and an RTD of its own and is ranked in every list, but it is not
// scored and is neither a hit nor a miss in a classified mesh's score; its features are
// selected by predicted distinction. Maintenance keeps that exact (check --deep recomputes
// every record from scratch) through inserts, reclassifications and removes, in both modes.
#include <cmath>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "tests/test_util.h"

namespace shapedb {
namespace {

const std::vector<std::string> kFamilies = {"chair", "table", "airplane", "mug"};

// 24 meshes of four families; every third one (and so a third of each family) unclassified.
std::vector<MeshId> InsertPartlyLabeled(Database& db) {
  std::vector<MeshId> ids;
  for (int i = 0; i < 24; ++i) {
    const std::string& family = kFamilies[static_cast<std::size_t>(i) % kFamilies.size()];
    InsertOptions o{.name = family + std::to_string(i)};
    if (i % 3 != 0) {
      o.class_name = family;
      o.create_class = true;
    }
    ids.push_back(db.Insert(GenerateShape(family, static_cast<std::uint64_t>(i)).value(), o).value());
  }
  return ids;
}

void ExpectDeepCheckPasses(Database& db, const std::string& where) {
  CheckReport report;
  const Status s = db.CheckDeep(&report);
  EXPECT_TRUE(s.ok()) << where << ": " << s.ToString();
  EXPECT_TRUE(report.deep_recomputed) << where;
}

// An unclassified mesh in the lists: an RTD over every other mesh, no scores, selected by
// prediction; a classified one scored.
void ExpectListed(Database& db, MeshId id, bool classified, const std::string& where) {
  const MeshDistinction d = db.GetDistinction(id).value();
  for (const ScaleDistinction& s : d.scales) {
    EXPECT_EQ(s.rtd.rows(), static_cast<Eigen::Index>(s.scores.size())) << where << ": mesh " << id;
    EXPECT_EQ(s.selected_by_prediction, !classified) << where << ": mesh " << id;
    for (float score : s.scores) EXPECT_EQ(std::isnan(score), !classified) << where << ": mesh " << id;
  }
}

TEST(PartlyLabeledTest, UnclassifiedMeshesHaveListsOfTheirOwnAndMaintenanceStaysExact) {
  testing::TempDir dir;
  std::vector<MeshId> ids;
  {
    auto db = Database::Open(dir.File("db"), testing::FastOptions()).value();
    ids = InsertPartlyLabeled(*db);
    const BuildReport report = db->Build().value();
    EXPECT_FALSE(report.unsupervised);
    EXPECT_EQ(report.classified_meshes, 16u);
    // Every mesh scored: the unclassified ones against the class the build predicted for them.
    EXPECT_EQ(report.predicted_classes, 8u);
    for (std::size_t i = 0; i < ids.size(); ++i) ExpectListed(*db, ids[i], true, "after the build");
    ExpectDeepCheckPasses(*db, "after the build");
  }
  // Reopened: the maintained state loads the unclassified meshes' lists too.
  auto db = Database::Open(dir.File("db"), testing::FastOptions()).value();
  const MeshId loose = db->Insert(GenerateShape("chair", 90).value(), {.name = "loose"}).value();
  ExpectListed(*db, loose, false, "an unclassified insert");
  ExpectDeepCheckPasses(*db, "after an unclassified insert");
  const MeshId labeled = db->Insert(GenerateShape("mug", 91).value(), {.name = "labeled", .class_name = "mug"}).value();
  ExpectDeepCheckPasses(*db, "after a classified insert");
  // Reclassifications: unclassified to a class, a class to none, a class to another.
  ASSERT_OK(db->SetClass(loose, "chair", {}));
  ExpectListed(*db, loose, true, "classified later");
  ExpectDeepCheckPasses(*db, "after classifying an unclassified mesh");
  ASSERT_OK(db->SetClass(ids[1], "", {}));
  ExpectListed(*db, ids[1], false, "unclassified later");
  ExpectDeepCheckPasses(*db, "after unclassifying a mesh");
  ASSERT_OK(db->SetClass(ids[2], "chair", {}));
  ExpectDeepCheckPasses(*db, "after moving a mesh to another class");
  EXPECT_TRUE(db->GetDistinctionInfo().value().complete);
  // Removes of both kinds.
  ASSERT_OK(db->Remove(ids[3]));  // unclassified
  ExpectDeepCheckPasses(*db, "after removing an unclassified mesh");
  ASSERT_OK(db->Remove(labeled));
  ExpectDeepCheckPasses(*db, "after removing a classified mesh");
  // The unclassified meshes are found by id as by their files.
  QueryOptions o;
  o.top = 5;
  const QueryResult by_id = db->QueryById(ids[0], o).value();
  const QueryResult by_file = db->Query(db->GetGeometry(ids[0]).value(), o).value();
  ASSERT_FALSE(by_id.matches.empty());
  ASSERT_GE(by_file.matches.size(), 2u);
  EXPECT_EQ(by_file.matches[0].id, ids[0]);  // by file, the stored mesh itself first
  EXPECT_EQ(by_id.matches[0].id, by_file.matches[1].id);
  // A rebuild gives what maintenance kept (the deep check compares the two record by record).
  ASSERT_TRUE(db->Build().ok());
  ExpectDeepCheckPasses(*db, "after a rebuild");
}

// Issue 36 item 2: a labeled build predicts each unclassified mesh's class from the labeled
// meshes its lists retrieve and measures its distinction against it. The predictions are stored
// with the state (a reopened database and the deep check's recomputation use them), a label set
// later replaces one (and taken away gives it back), and a mesh inserted after the build has
// none before the next build.
TEST(PartlyLabeledTest, ABuildPredictsTheClassesOfUnclassifiedMeshesFromTheirLists) {
  testing::TempDir dir;
  std::vector<MeshId> ids;
  {
    auto db = Database::Open(dir.File("db"), testing::FastOptions()).value();
    ids = InsertPartlyLabeled(*db);
    const BuildReport report = db->Build().value();
    EXPECT_EQ(report.classified_meshes, 16u);
    EXPECT_EQ(report.predicted_classes, 8u);
    EXPECT_EQ(db->GetDistinctionInfo().value().predicted_classes, 8u);
    int right = 0;
    for (std::size_t i = 0; i < ids.size(); ++i) {
      const std::string& family = kFamilies[i % kFamilies.size()];
      const std::string measured = db->GetDistinction(ids[i]).value().distinction_class;
      if (i % 3 != 0) {
        EXPECT_EQ(measured, family);
      } else {
        EXPECT_FALSE(measured.empty());
        right += measured == family ? 1 : 0;
      }
    }
    EXPECT_GE(right, 7) << "the procedural families are told apart by their lists";
    ExpectDeepCheckPasses(*db, "after the build");
  }
  auto db = Database::Open(dir.File("db"), testing::FastOptions()).value();
  EXPECT_EQ(db->GetDistinctionInfo().value().predicted_classes, 8u);
  ExpectDeepCheckPasses(*db, "reopened");
  const std::string predicted = db->GetDistinction(ids[0]).value().distinction_class;
  ASSERT_OK(db->SetClass(ids[0], predicted == "mug" ? "chair" : "mug", {}));
  EXPECT_NE(db->GetDistinction(ids[0]).value().distinction_class, predicted);
  ExpectDeepCheckPasses(*db, "a predicted mesh labeled");
  ASSERT_OK(db->SetClass(ids[0], "", {}));
  EXPECT_EQ(db->GetDistinction(ids[0]).value().distinction_class, predicted);
  ExpectListed(*db, ids[0], true, "its label taken away");
  ExpectDeepCheckPasses(*db, "its label taken away");
  const MeshId loose = db->Insert(GenerateShape("table", 77).value(), {.name = "loose"}).value();
  EXPECT_EQ(db->GetDistinction(loose).value().distinction_class, "");
  ExpectListed(*db, loose, false, "inserted after the build");
  ExpectDeepCheckPasses(*db, "an unclassified insert");
  ASSERT_OK(db->Remove(ids[3]));
  ExpectDeepCheckPasses(*db, "a predicted mesh removed");
  // The next build predicts every unclassified mesh again: the seven left and the new one.
  EXPECT_EQ(db->Build().value().predicted_classes, 8u);
  EXPECT_FALSE(db->GetDistinction(loose).value().distinction_class.empty());
  ExpectDeepCheckPasses(*db, "rebuilt");
  // Exact mode predicts nothing.
  BuildOptions exact;
  exact.mode = BuildMode::kExact;
  EXPECT_EQ(db->Build(exact).value().predicted_classes, 0u);
  EXPECT_EQ(db->GetDistinction(loose).value().distinction_class, "");
  ExpectDeepCheckPasses(*db, "exact");
}

TEST(PartlyLabeledTest, ExactModeListsUnclassifiedMeshesToo) {
  testing::TempDir dir;
  auto db = Database::Open(dir.File("db"), testing::FastOptions()).value();
  const std::vector<MeshId> ids = InsertPartlyLabeled(*db);
  BuildOptions exact;
  exact.mode = BuildMode::kExact;
  ASSERT_TRUE(db->Build(exact).ok());
  for (std::size_t i = 0; i < ids.size(); ++i) ExpectListed(*db, ids[i], i % 3 != 0, "exact build");
  // Full lists: an RTD reaches rank n = 23, every other mesh.
  EXPECT_EQ(db->GetDistinction(ids[0]).value().scales[0].rtd_ranks.back(), 23);
  ExpectDeepCheckPasses(*db, "exact build");
}

}  // namespace
}  // namespace shapedb
