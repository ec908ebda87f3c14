// Issue 36 item 1: a database with no labels builds (distinction measured against pseudo-classes
// of global shape, every mesh with lists and RTDs of its own) and answers queries by file and by
// id through the default path; maintenance keeps it exact through inserts, removes and labels;
// labels count from the next build on.
#include <algorithm>
#include <cmath>
#include <map>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "tests/test_util.h"

namespace shapedb {
namespace {

const std::vector<std::string> kFamilies = {"chair", "table", "airplane", "mug"};

// 24 meshes of four shape families, none classified.
std::vector<MeshId> InsertUnlabeled(Database& db, int count = 24) {
  std::vector<MeshId> ids;
  for (int i = 0; i < count; ++i) {
    const std::string& family = kFamilies[static_cast<std::size_t>(i) % kFamilies.size()];
    ids.push_back(db.Insert(GenerateShape(family, static_cast<std::uint64_t>(i)).value(),
                            {.name = family + std::to_string(i)})
                      .value());
  }
  return ids;
}

std::string FamilyOf(const std::string& name) {
  return name.substr(0, name.find_first_of("0123456789"));
}

TEST(UnsupervisedDistinctionTest, AnUnlabeledDatabaseBuildsAndAnswersByFileAndById) {
  testing::TempDir dir;
  auto db = Database::Open(dir.File("db"), testing::FastOptions()).value();
  const std::vector<MeshId> ids = InsertUnlabeled(*db);
  const BuildReport report = db->Build().value();
  EXPECT_EQ(report.classified_meshes, 0u);
  EXPECT_TRUE(report.unsupervised);
  EXPECT_GE(report.pseudo_classes, 2u);
  EXPECT_GT(report.distinction_generation, 0u);
  const DistinctionInfo info = db->GetDistinctionInfo().value();
  EXPECT_TRUE(info.unsupervised);
  EXPECT_TRUE(info.complete);
  EXPECT_EQ(info.pseudo_classes, report.pseudo_classes);
  // Every mesh has scores (measured, not predicted) and an RTD of its own.
  const MeshDistinction d = db->GetDistinction(ids[3]).value();
  ASSERT_FALSE(d.scales.empty());
  EXPECT_FALSE(d.scales[0].selected_by_prediction);
  EXPECT_TRUE(std::none_of(d.scales[0].scores.begin(), d.scales[0].scores.end(),
                           [](float s) { return std::isnan(s); }));
  EXPECT_GT(d.scales[0].rtd.size(), 0);

  QueryOptions o;
  o.top = 11;
  int same_family_first = 0;
  for (std::size_t i = 0; i < ids.size(); ++i) {
    const MeshInfo me = db->Get(ids[i]).value();
    const QueryResult by_id = db->QueryById(ids[i], o).value();
    const QueryResult by_file = db->Query(db->GetGeometry(ids[i]).value(), o).value();
    ASSERT_EQ(by_id.matches.size(), 11u);
    std::vector<MeshId> a, b;
    for (const QueryMatch& m : by_id.matches) a.push_back(m.id);
    for (const QueryMatch& m : by_file.matches) {
      if (m.id != ids[i]) b.push_back(m.id);  // by file the stored mesh itself is a target
    }
    a.resize(10);
    b.resize(10);
    const auto agree =
        std::count_if(a.begin(), a.end(), [&](MeshId m) { return std::find(b.begin(), b.end(), m) != b.end(); });
    EXPECT_GE(agree, 9) << me.name;
    same_family_first += FamilyOf(by_id.matches.front().name) == FamilyOf(me.name) ? 1 : 0;
  }
  // Four families of six: a random order finds the family first 5/23 of the time.
  EXPECT_GE(same_family_first, 18) << "of " << ids.size();
  EXPECT_OK(db->CheckDeep());
}

TEST(UnsupervisedDistinctionTest, MaintenanceStaysExactThroughInsertsRemovesLabelsAndReopening) {
  testing::TempDir dir;
  const std::vector<MeshId> ids = [&] {
    auto db = Database::Open(dir.File("db"), testing::FastOptions()).value();
    std::vector<MeshId> out = InsertUnlabeled(*db, 16);
    EXPECT_TRUE(db->Build().value().unsupervised);
    return out;
  }();
  // Reopened: the maintained state is loaded with every mesh's pseudo-class.
  auto db = Database::Open(dir.File("db"), testing::FastOptions()).value();
  const MeshId added = db->Insert(GenerateShape("mug", 99).value(), {.name = "mug99"}).value();
  EXPECT_OK(db->CheckDeep());
  // The new mesh is in the lists at once: a query finds it.
  const QueryResult r = db->QueryById(added, {}).value();
  EXPECT_FALSE(r.matches.empty());
  EXPECT_OK(db->Remove(ids[5]));
  EXPECT_OK(db->CheckDeep());
  // A label changes nothing in unsupervised distinction: it counts from the next build on.
  EXPECT_OK(db->SetClass(ids[0], "chair", {.create_class = true}));
  EXPECT_OK(db->SetClass(ids[4], "chair", {}));
  EXPECT_OK(db->CheckDeep());
  EXPECT_TRUE(db->GetDistinctionInfo().value().unsupervised);
  EXPECT_TRUE(db->GetDistinctionInfo().value().complete);
  // Two labels: the next build measures distinction against the classes.
  const BuildReport labeled = db->Build().value();
  EXPECT_FALSE(labeled.unsupervised);
  EXPECT_EQ(labeled.classified_meshes, 2u);
  EXPECT_FALSE(db->GetDistinctionInfo().value().unsupervised);
  EXPECT_OK(db->CheckDeep());
  // Every label removed: the next build is unsupervised again, over every mesh (the labeled
  // distinction is not left behind).
  EXPECT_OK(db->SetClass(ids[0], "", {}));
  EXPECT_OK(db->SetClass(ids[4], "", {}));
  // Until then the labeled state is checked as it was built (not as an unsupervised one).
  EXPECT_FALSE(db->GetDistinctionInfo().value().unsupervised);
  EXPECT_OK(db->CheckDeep());
  EXPECT_TRUE(db->Build().value().unsupervised);
  EXPECT_TRUE(db->GetDistinctionInfo().value().unsupervised);
  EXPECT_FALSE(db->QueryById(ids[1], {}).value().matches.empty());
  EXPECT_OK(db->CheckDeep());
}

TEST(UnsupervisedDistinctionTest, ExactModeBuildsWithoutLabelsToo) {
  testing::TempDir dir;
  auto db = Database::Open(dir.File("db"), testing::FastOptions()).value();
  const std::vector<MeshId> ids = InsertUnlabeled(*db, 12);
  BuildOptions b;
  b.mode = BuildMode::kExact;
  const BuildReport report = db->Build(b).value();
  EXPECT_TRUE(report.unsupervised);
  EXPECT_FALSE(report.maintained);
  EXPECT_FALSE(db->QueryById(ids[2], {}).value().matches.empty());
  EXPECT_OK(db->CheckDeep());
}

TEST(UnsupervisedDistinctionTest, OneMeshIsNotEnoughToBuild) {
  testing::TempDir dir;
  auto db = Database::Open(dir.File("db"), testing::FastOptions()).value();
  InsertUnlabeled(*db, 1);
  const Result<BuildReport> report = db->Build();
  EXPECT_TRUE(report.status().IsFailedPrecondition()) << report.status().ToString();
  EXPECT_EQ(db->GetDistinctionInfo().value().generation, 0u);
}

}  // namespace
}  // namespace shapedb
