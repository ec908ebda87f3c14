#include "shapedb/database.h"

#include <gtest/gtest.h>

#include "tests/store_dump.h"
#include "tests/test_util.h"

namespace shapedb {
namespace {

using testing::DumpStore;
using testing::TempDir;
using testing::UnitCube;

std::unique_ptr<Database> OpenDb(const std::string& path) {
  Result<std::unique_ptr<Database>> db = Database::Open(path, testing::FastOptions());
  EXPECT_TRUE(db.ok()) << db.status().ToString();
  return db.ok() ? std::move(db).value() : nullptr;
}

TEST(DatabaseTest, InsertGetAndGeometryRoundTrip) {
  TempDir dir;
  auto db = OpenDb(dir.File("db"));
  const Mesh chair = GenerateShape("chair", 1).value();
  Result<MeshId> id = db->Insert(chair, {.name = "chair1", .class_name = "chair", .create_class = true});
  ASSERT_TRUE(id.ok()) << id.status().ToString();
  EXPECT_EQ(*id, 1u);
  Result<MeshInfo> info = db->Get(*id);
  ASSERT_TRUE(info.ok());
  EXPECT_EQ(info->name, "chair1");
  EXPECT_EQ(info->class_name, "chair");
  EXPECT_EQ(info->source_format, "memory");
  EXPECT_EQ(info->vertex_count, static_cast<std::uint64_t>(chair.V.rows()));
  EXPECT_EQ(info->triangle_count, static_cast<std::uint64_t>(chair.F.rows()));
  EXPECT_NEAR(info->stats.area, ComputeMeshStats(chair).value().area, 1e-12);
  EXPECT_GT(info->inserted_unix_ms, 0);
  Result<Mesh> geometry = db->GetGeometry(*id);
  ASSERT_TRUE(geometry.ok());
  EXPECT_EQ(geometry->V, chair.V);
  EXPECT_EQ(geometry->F, chair.F);
  EXPECT_EQ(db->FindByName("chair1").value(), *id);
  EXPECT_TRUE(db->FindByName("nope").status().IsNotFound());
  EXPECT_TRUE(db->Get(99).status().IsNotFound());
  EXPECT_OK(db->Check());
}

TEST(DatabaseTest, InsertFileNamesTheMeshAfterTheFile) {
  TempDir dir;
  const std::string file = dir.File("m1231.off");
  ASSERT_OK(WriteMeshFile(file, UnitCube()));
  auto db = OpenDb(dir.File("db"));
  Result<MeshId> id = db->InsertFile(file);
  ASSERT_TRUE(id.ok()) << id.status().ToString();
  const MeshInfo info = db->Get(*id).value();
  EXPECT_EQ(info.name, "m1231");
  EXPECT_EQ(info.source_path, file);
  EXPECT_EQ(info.source_format, "off");
  EXPECT_EQ(info.class_name, "");
}

TEST(DatabaseTest, InMemoryMeshWithoutANameGetsOneFromItsId) {
  TempDir dir;
  auto db = OpenDb(dir.File("db"));
  const MeshId id = db->Insert(UnitCube(), {}).value();
  EXPECT_EQ(db->Get(id).value().name, "mesh" + std::to_string(id));
}

TEST(DatabaseTest, FailedInsertsLeaveTheDatabaseExactlyAsItWas) {
  TempDir dir;
  const std::string path = dir.File("db");
  {
    auto db = OpenDb(path);
    ASSERT_TRUE(db->Insert(UnitCube(), {.name = "taken", .class_name = "box", .create_class = true}).ok());
  }
  const auto before = DumpStore(path);
  const std::string bad = dir.File("bad.off");
  testing::WriteFile(bad, "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n");
  Mesh nan_mesh = UnitCube();
  nan_mesh.V(0, 0) = std::nan("");
  {
    auto db = OpenDb(path);
    EXPECT_TRUE(db->Insert(UnitCube(), {.name = "taken"}).status().IsAlreadyExists());
    EXPECT_TRUE(db->InsertFile(bad).status().IsInvalidArgument());
    EXPECT_TRUE(db->InsertFile(dir.File("missing.off")).status().IsNotFound());
    EXPECT_TRUE(db->Insert(nan_mesh, {.name = "nan"}).status().IsInvalidArgument());
    EXPECT_TRUE(db->Insert(Mesh{}, {.name = "empty"}).status().IsInvalidArgument());
    EXPECT_TRUE(db->Insert(UnitCube(), {.name = "has space"}).status().IsInvalidArgument());
    EXPECT_TRUE(db->Insert(UnitCube(), {.name = "ok", .class_name = "bad class", .create_class = true}).status().IsInvalidArgument());
    EXPECT_TRUE(db->Remove(42).IsNotFound());
    EXPECT_TRUE(db->SetClass(42, "x").IsNotFound());
  }
  EXPECT_EQ(DumpStore(path), before);
}

TEST(DatabaseTest, RemoveDeletesEverythingAndIdsAreNeverReused) {
  TempDir dir;
  const std::string path = dir.File("db");
  MeshId first = 0;
  {
    auto db = OpenDb(path);
    first = db->Insert(UnitCube(), {.name = "a", .class_name = "box", .create_class = true}).value();
    const MeshId second = db->Insert(UnitCube(), {.name = "b", .class_name = "box", .create_class = true}).value();
    ASSERT_OK(db->Remove(second));
    EXPECT_TRUE(db->Get(second).status().IsNotFound());
    EXPECT_TRUE(db->GetGeometry(second).status().IsNotFound());
    EXPECT_TRUE(db->FindByName("b").status().IsNotFound());
    EXPECT_EQ(db->Classes().value().at(0).member_count, 1u);
    EXPECT_OK(db->Check());
    // The name is free again, the id is not.
    EXPECT_EQ(db->Insert(UnitCube(), {.name = "b"}).value(), second + 1);
    ASSERT_OK(db->Remove(second + 1));
  }
  auto db = OpenDb(path);
  EXPECT_EQ(db->Insert(UnitCube(), {.name = "c"}).value(), first + 3);
  EXPECT_OK(db->Check());
}

TEST(DatabaseTest, EverythingPersistsAcrossReopen) {
  TempDir dir;
  const std::string path = dir.File("db");
  std::vector<MeshInfo> before;
  {
    auto db = OpenDb(path);
    for (int i = 0; i < 5; ++i) {
      ASSERT_TRUE(db->Insert(GenerateShape("mug", static_cast<std::uint64_t>(i)).value(),
                             {.name = "mug" + std::to_string(i), .class_name = "mug", .create_class = true, .write = {.sync = true}})
                      .ok());
    }
    before = db->List().value();
  }
  auto db = OpenDb(path);
  const std::vector<MeshInfo> after = db->List().value();
  ASSERT_EQ(after.size(), before.size());
  for (std::size_t i = 0; i < after.size(); ++i) {
    EXPECT_EQ(after[i].id, before[i].id);
    EXPECT_EQ(after[i].name, before[i].name);
    EXPECT_EQ(after[i].stats.center, before[i].stats.center);
    EXPECT_EQ(db->GetGeometry(after[i].id).value().V, GenerateShape("mug", i).value().V);
  }
  EXPECT_EQ(db->Classes().value().at(0).member_count, 5u);
}

TEST(DatabaseTest, SetClassMovesTheMembershipAndCreatesUnknownClasses) {
  TempDir dir;
  auto db = OpenDb(dir.File("db"));
  const MeshId id = db->Insert(UnitCube(), {.name = "m1", .class_name = "box", .create_class = true}).value();
  ASSERT_OK(db->SetClass(id, "cube", {.create_class = true}));
  EXPECT_EQ(db->Get(id).value().class_name, "cube");
  std::vector<ClassInfo> classes = db->Classes().value();
  ASSERT_EQ(classes.size(), 2u);
  EXPECT_EQ(classes[0].name, "box");
  EXPECT_EQ(classes[0].member_count, 0u);
  EXPECT_EQ(classes[1].name, "cube");
  EXPECT_EQ(classes[1].member_count, 1u);
  ASSERT_OK(db->SetClass(id, ""));
  EXPECT_EQ(db->Get(id).value().class_name, "");
  EXPECT_OK(db->Check());
}

TEST(DatabaseTest, ImportClassificationReplacesTheHierarchyAndMatchesBenchmarkIds) {
  TempDir dir;
  auto db = OpenDb(dir.File("db"));
  const MeshId a = db->Insert(UnitCube(), {.name = "m12", .class_name = "old", .create_class = true}).value();
  const MeshId b = db->Insert(UnitCube(), {.name = "plain"}).value();
  const MeshId c = db->Insert(UnitCube(), {.name = "m99", .class_name = "old", .create_class = true}).value();
  const Classification cla =
      ParseClassification("PSB 1\n3 2\nfurniture 0 0\nchair furniture 2\n12\nplain\ntable furniture 0\n", "t.cla")
          .value();
  Result<ClassificationReport> r = db->ImportClassification(cla, {.replace = true});
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->classified, 2u);
  EXPECT_EQ(r->unclassified, 1u);
  EXPECT_EQ(r->reclassified, 3u);
  EXPECT_EQ(r->created_classes, (std::vector<std::string>{"furniture", "chair", "table"}));
  EXPECT_EQ(db->Get(a).value().class_name, "chair");
  EXPECT_EQ(db->Get(b).value().class_name, "chair");
  EXPECT_EQ(db->Get(c).value().class_name, "");
  const std::vector<ClassInfo> classes = db->Classes().value();
  ASSERT_EQ(classes.size(), 3u);
  EXPECT_EQ(classes[0].name, "furniture");
  EXPECT_EQ(classes[1].parent, "furniture");
  EXPECT_EQ(classes[1].member_count, 2u);
  const Classification back = db->GetClassification().value();
  ASSERT_EQ(back.classes.size(), 3u);
  EXPECT_EQ(back.classes[1].models, (std::vector<std::string>{"12", "plain"}));
  EXPECT_OK(db->Check());
  Classification invalid = cla;
  invalid.classes[1].parent = "nowhere";
  EXPECT_TRUE(db->ImportClassification(invalid).status().IsInvalidArgument());
}

TEST(DatabaseTest, ImportClassificationMergesLabelsThatArriveInParts) {
  TempDir dir;
  auto db = OpenDb(dir.File("db"));
  const MeshId a = db->Insert(UnitCube(), {.name = "m1", .class_name = "box", .create_class = true}).value();
  const MeshId b = db->Insert(UnitCube(), {.name = "D00016"}).value();
  const MeshId c = db->Insert(UnitCube(), {.name = "other"}).value();
  // Model "D00016" by its name, "3" (mesh "other" has id 3) by its id; mesh m1 keeps its class.
  ASSERT_EQ(c, 3u);
  const Classification part =
      ParseClassification("PSB 1\n2 2\nbox 0 1\nD00016\nseat 0 1\n3\n", "part.cla").value();
  Result<ClassificationReport> r = db->ImportClassification(part);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->classified, 3u);
  EXPECT_EQ(r->unclassified, 0u);
  EXPECT_EQ(r->reclassified, 2u);
  EXPECT_EQ(r->created_classes, std::vector<std::string>{"seat"});
  EXPECT_EQ(db->Get(a).value().class_name, "box");
  EXPECT_EQ(db->Get(b).value().class_name, "box");
  EXPECT_EQ(db->Get(c).value().class_name, "seat");
  EXPECT_OK(db->Check());
  // The same again changes nothing.
  r = db->ImportClassification(part);
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->reclassified, 0u);
  EXPECT_TRUE(r->created_classes.empty());
  // GetClassification and ImportClassification round-trip: unclassified by a replace, then
  // classified again by the stored classification, everything is as it was.
  const Classification whole = db->GetClassification().value();
  const std::vector<MeshInfo> before = db->List().value();
  ASSERT_OK(db->ImportClassification(Classification{}, {.replace = true}).status());
  EXPECT_TRUE(db->Classes().value().empty());
  ASSERT_OK(db->ImportClassification(whole).status());
  const std::vector<MeshInfo> after = db->List().value();
  ASSERT_EQ(after.size(), before.size());
  for (std::size_t i = 0; i < after.size(); ++i) EXPECT_EQ(after[i].class_name, before[i].class_name);
  EXPECT_EQ(FormatClassification(db->GetClassification().value()), FormatClassification(whole));
  EXPECT_OK(db->Check());
}

TEST(DatabaseTest, ImportClassificationChangesNothingOnAnyFailure) {
  TempDir dir;
  const std::string path = dir.File("db");
  {
    auto db = OpenDb(path);
    ASSERT_TRUE(db->Insert(UnitCube(), {.name = "m1", .class_name = "box", .create_class = true}).ok());
    ASSERT_TRUE(db->Insert(UnitCube(), {.name = "plain"}).ok());
  }
  const auto before = DumpStore(path);
  {
    auto db = OpenDb(path);
    // A model that names no mesh: the error lists it, and the others are not applied either.
    Status s = db->ImportClassification(
                     ParseClassification("PSB 1\n1 3\nseat 0 3\nplain\nnosuch\n77\n", "t.cla").value())
                   .status();
    EXPECT_TRUE(s.IsNotFound()) << s.ToString();
    EXPECT_NE(s.message().find("nosuch, 77"), std::string::npos) << s.ToString();
    s = db->ImportClassification(ParseClassification("PSB 1\n1 1\nseat 0 1\nnosuch\n", "t.cla").value(),
                                 {.replace = true})
            .status();
    EXPECT_TRUE(s.IsNotFound()) << s.ToString();
    // Two models naming one mesh ("1" is m1 by name).
    s = db->ImportClassification(ParseClassification("PSB 1\n1 2\nseat 0 2\nm1\n1\n", "t.cla").value())
            .status();
    EXPECT_TRUE(s.IsInvalidArgument()) << s.ToString();
    // A stored class under another parent, when merging.
    s = db->ImportClassification(
              ParseClassification("PSB 1\n2 1\nthings 0 0\nbox things 1\nplain\n", "t.cla").value())
            .status();
    EXPECT_TRUE(s.IsInvalidArgument()) << s.ToString();
    EXPECT_NE(s.message().find("'box'"), std::string::npos) << s.ToString();
  }
  EXPECT_EQ(DumpStore(path), before);
}

TEST(DatabaseTest, ImportCollectionStoresEveryModelWithItsClassAndIsResumable) {
  TempDir dir;
  const std::string models = dir.File("models");
  const Classification cla = WriteProceduralSet(models, {.seed = 5, .models_per_class = 3}).value();
  auto db = OpenDb(dir.File("db"));
  std::uint64_t last_total = 0, calls = 0;
  ImportOptions o;
  o.progress = [&](std::uint64_t, std::uint64_t total) {
    last_total = total;
    ++calls;
    return true;
  };
  Result<ImportReport> r = db->ImportCollection(models + "/procedural.cla", models, o);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->inserted, cla.model_count());
  EXPECT_TRUE(r->failures.empty());
  EXPECT_EQ(last_total, cla.model_count());
  EXPECT_GT(calls, 1u);
  const Classification back = db->GetClassification().value();
  EXPECT_EQ(FormatClassification(back), FormatClassification(cla));
  Result<ImportReport> again = db->ImportCollection(models + "/procedural.cla", models, {});
  ASSERT_TRUE(again.ok());
  EXPECT_EQ(again->inserted, 0u);
  EXPECT_EQ(again->skipped_existing, cla.model_count());
  EXPECT_OK(db->Check());
}

TEST(DatabaseTest, ImportCollectionReportsMissingAndBrokenModelsAndCancels) {
  TempDir dir;
  const std::string models = dir.File("models");
  const Classification cla = WriteProceduralSet(models, {.seed = 5, .models_per_class = 4}).value();
  std::filesystem::remove(models + "/db/0/m1/m1.off");
  testing::WriteFile(models + "/db/0/m2/m2.off", "OFF\n3 1 0\n0 0 0\n");
  auto db = OpenDb(dir.File("db"));
  Result<ImportReport> r = db->ImportCollection(models + "/procedural.cla", models, {});
  ASSERT_TRUE(r.ok());
  ASSERT_EQ(r->failures.size(), 2u);
  EXPECT_EQ(r->failures[0].source, "1");
  EXPECT_EQ(r->failures[1].source, "2");
  EXPECT_NE(r->failures[1].error.message().find("m2.off"), std::string::npos) << r->failures[1].error.message();
  EXPECT_EQ(r->inserted, cla.model_count() - 2);

  auto db2 = OpenDb(dir.File("db2"));
  ImportOptions cancel;
  cancel.progress = [](std::uint64_t done, std::uint64_t) { return done == 0; };
  Result<ImportReport> c = db2->ImportCollection(models + "/procedural.cla", models, cancel);
  EXPECT_TRUE(c.status().IsCancelled());
  const std::size_t committed = db2->List().value().size();
  EXPECT_GT(committed, 0u);
  EXPECT_LT(committed, cla.model_count());
  EXPECT_OK(db2->Check());
}

TEST(DatabaseTest, OpeningAMissingDatabaseWithoutCreateFails) {
  TempDir dir;
  Options o;
  o.create_if_missing = false;
  EXPECT_TRUE(Database::Open(dir.File("nothing"), o).status().IsNotFound());
}

}  // namespace
}  // namespace shapedb
