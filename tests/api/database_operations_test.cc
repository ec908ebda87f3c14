// The operations around the core (issue 19): ImportFolder, Backup, Compact, ClassSubtree and
// the query filters within_class / within_ids.
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>

#include <gtest/gtest.h>

#include "tests/test_util.h"

namespace shapedb {
namespace {

namespace fs = std::filesystem;

// WriteMeshFile into a folder it first creates.
Status WriteMeshAt(const fs::path& path, const Mesh& mesh) {
  fs::create_directories(path.parent_path());
  return WriteMeshFile(path.string(), mesh);
}

void WriteText(const fs::path& path, const std::string& text) {
  fs::create_directories(path.parent_path());
  std::ofstream(path) << text;
}

TEST(ClassSubtreeTest, TakesTheRootAndEveryDescendantInClassOrder) {
  // The hierarchy's order puts a child before its parent once, as a hand-made one may.
  const std::vector<ClassInfo> classes = {{"furniture", "", 0}, {"armchair", "seat", 0}, {"seat", "furniture", 0},
                                          {"table", "furniture", 0}, {"vehicle", "", 0}, {"car", "vehicle", 0}};
  EXPECT_EQ(ClassSubtree(classes, "furniture").value(),
            (std::vector<std::string>{"furniture", "armchair", "seat", "table"}));
  EXPECT_EQ(ClassSubtree(classes, "seat").value(), (std::vector<std::string>{"seat", "armchair"}));
  EXPECT_EQ(ClassSubtree(classes, "car").value(), (std::vector<std::string>{"car"}));
  const Result<std::vector<std::string>> none = ClassSubtree(classes, "boat");
  ASSERT_TRUE(none.status().IsNotFound());
  EXPECT_NE(none.status().message().find("boat"), std::string::npos);
}

TEST(ImportFolderTest, InsertsEveryMeshFileRecursivelyUnclassifiedAndNamesThemUniquely) {
  testing::TempDir dir;
  const fs::path folder = dir.path() / "meshes";
  const Mesh cube = testing::UnitCube();
  ASSERT_OK(WriteMeshAt(folder / "a" / "x.off", cube));
  ASSERT_OK(WriteMeshAt(folder / "b" / "x.obj", GenerateShape("mug", 3).value()));
  ASSERT_OK(WriteMeshAt(folder / "deep" / "er" / "my chair.ply", GenerateShape("chair", 1).value()));
  ASSERT_OK(WriteMeshAt(folder / "c.stl", GenerateShape("table", 2).value()));
  WriteText(folder / "notes.txt", "not a mesh\n");
  WriteText(folder / "broken.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n");  // truncated
  auto db = Database::Open(dir.File("db"), testing::FastOptions()).value();

  std::uint64_t last_done = 0;
  ImportFolderOptions options;
  options.import.progress = [&](std::uint64_t done, std::uint64_t) {
    last_done = done;
    return true;
  };
  const Result<ImportReport> r = db->ImportFolder(folder.string(), options);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->inserted, 4u);
  EXPECT_EQ(r->skipped_existing, 0u);
  ASSERT_EQ(r->failures.size(), 1u);
  EXPECT_EQ(r->failures[0].source, "broken.off");
  EXPECT_NE(r->failures[0].error.message().find("broken.off"), std::string::npos);
  EXPECT_EQ(last_done, 5u);  // the .txt is no job; the broken file is

  std::set<std::string> names;
  for (const MeshInfo& m : db->List().value()) {
    names.insert(m.name);
    EXPECT_TRUE(m.class_name.empty()) << m.name;
    EXPECT_TRUE(fs::path(m.source_path).is_absolute()) << m.source_path;
    EXPECT_TRUE(fs::exists(m.source_path)) << m.source_path;
  }
  // Same stems take their relative path; whitespace becomes '_'.
  EXPECT_EQ(names, (std::set<std::string>{"a/x", "b/x", "c", "my_chair"}));

  // A rerun skips what is stored and fails only on the broken file again.
  const Result<ImportReport> again = db->ImportFolder(folder.string());
  ASSERT_TRUE(again.ok());
  EXPECT_EQ(again->inserted, 0u);
  EXPECT_EQ(again->skipped_existing, 4u);
  EXPECT_EQ(again->failures.size(), 1u);

  EXPECT_TRUE(db->ImportFolder(dir.File("nosuch")).status().IsNotFound());
  EXPECT_OK(db->Check());
}

TEST(ImportFolderTest, CancellingKeepsOnlyWholeMeshes) {
  testing::TempDir dir;
  for (int i = 0; i < 20; ++i) {
    ASSERT_OK(WriteMeshAt(dir.path() / ("in/s" + std::to_string(i) + ".off"), GenerateShape("mug", i).value()));
  }
  auto db = Database::Open(dir.File("db"), testing::FastOptions()).value();
  ImportFolderOptions options;
  options.import.progress = [](std::uint64_t done, std::uint64_t) { return done == 0; };
  EXPECT_TRUE(db->ImportFolder(dir.File("in"), options).status().IsCancelled());
  const std::size_t stored = db->List()->size();
  EXPECT_GT(stored, 0u);
  EXPECT_LT(stored, 20u);
  EXPECT_OK(db->Check());
  const Result<ImportReport> rest = db->ImportFolder(dir.File("in"));
  ASSERT_TRUE(rest.ok());
  EXPECT_EQ(rest->inserted + rest->skipped_existing, 20u);
  EXPECT_EQ(db->List()->size(), 20u);
}

TEST(ImportFolderTest, ClassesFromFoldersMakeAHierarchyOfTheFolders) {
  testing::TempDir dir;
  const fs::path folder = dir.path() / "parts";
  ASSERT_OK(WriteMeshAt(folder / "vehicle" / "car" / "c1.off", GenerateShape("car", 1).value()));
  ASSERT_OK(WriteMeshAt(folder / "vehicle" / "car" / "c2.off", GenerateShape("car", 2).value()));
  ASSERT_OK(WriteMeshAt(folder / "vehicle" / "v.off", GenerateShape("airplane", 1).value()));
  ASSERT_OK(WriteMeshAt(folder / "Chess set" / "king.off", GenerateShape("mug", 1).value()));
  ASSERT_OK(WriteMeshAt(folder / "loose.off", GenerateShape("table", 1).value()));
  auto db = Database::Open(dir.File("db"), testing::FastOptions()).value();
  ImportFolderOptions o;
  o.classes_from_folders = true;
  const Result<ImportReport> r = db->ImportFolder(folder.string(), o);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->inserted, 5u);
  std::map<std::string, std::string> class_of;
  for (const MeshInfo& m : db->List().value()) class_of[m.name] = m.class_name;
  EXPECT_EQ(class_of, (std::map<std::string, std::string>{
                          {"c1", "car"}, {"c2", "car"}, {"v", "vehicle"}, {"king", "Chess_set"}, {"loose", ""}}));
  std::map<std::string, std::string> parent_of;
  for (const ClassInfo& c : db->Classes().value()) parent_of[c.name] = c.parent;
  EXPECT_EQ(parent_of, (std::map<std::string, std::string>{{"Chess_set", ""}, {"car", "vehicle"}, {"vehicle", ""}}));
  EXPECT_OK(db->Check());
  // Folders that clash, with each other or with a stored class, store nothing.
  const fs::path clash = dir.path() / "clash";
  ASSERT_OK(WriteMeshAt(clash / "a" / "car" / "x.off", GenerateShape("car", 3).value()));
  Status s = db->ImportFolder(clash.string(), o).status();
  EXPECT_TRUE(s.IsInvalidArgument()) << s.ToString();
  EXPECT_NE(s.message().find("'car'"), std::string::npos) << s.ToString();
  ASSERT_OK(WriteMeshAt(clash / "b" / "car" / "y.off", GenerateShape("car", 4).value()));
  fs::remove_all(clash / "a");
  ASSERT_OK(WriteMeshAt(clash / "c" / "car" / "z.off", GenerateShape("car", 5).value()));
  s = db->ImportFolder(clash.string(), o).status();
  EXPECT_TRUE(s.IsInvalidArgument()) << s.ToString();
  EXPECT_EQ(db->List()->size(), 5u);
  EXPECT_EQ(db->Classes()->size(), 3u);
}

TEST(BackupTest, CopiesOneCommittedStateThatOpensAsADatabase) {
  testing::TempDir dir;
  auto db = Database::Open(dir.File("db"), testing::FastOptions()).value();
  for (int i = 0; i < 6; ++i) {
    ASSERT_TRUE(db->Insert(GenerateShape(ProceduralClasses()[i % 3], i).value(),
                           {.name = "m" + std::to_string(i), .class_name = ProceduralClasses()[i % 3], .create_class = true})
                    .ok());
  }
  ASSERT_TRUE(db->Build().ok());
  ASSERT_OK(db->Backup(dir.File("backup")));
  // Writes after the backup are not in it.
  ASSERT_OK(db->Remove(1));
  EXPECT_TRUE(db->Backup(dir.File("backup")).IsAlreadyExists());
  EXPECT_TRUE(db->Backup("").IsInvalidArgument());

  Options o = testing::FastOptions();
  o.create_if_missing = false;
  auto copy = Database::Open(dir.File("backup"), o).value();
  EXPECT_EQ(copy->List()->size(), 6u);
  EXPECT_EQ(db->List()->size(), 5u);
  EXPECT_OK(copy->CheckDeep());
  // The copy is live: it queries and takes writes of its own.
  const Result<QueryResult> q = copy->QueryById(1);
  ASSERT_TRUE(q.ok()) << q.status().ToString();
  EXPECT_FALSE(q->matches.empty());
  EXPECT_TRUE(copy->Remove(2).ok());
  EXPECT_EQ(db->List()->size(), 5u);

  Options ro = testing::FastOptions();
  ro.read_only = true;
  auto reader = Database::Open(dir.File("db"), ro).value();
  EXPECT_TRUE(reader->Backup(dir.File("backup2")).IsNotSupported());
  EXPECT_TRUE(reader->Compact().IsNotSupported());
}

TEST(CompactTest, ReclaimsRemovedMeshesAndKeepsTheRest) {
  testing::TempDir dir;
  auto db = Database::Open(dir.File("db"), testing::FastOptions()).value();
  for (int i = 0; i < 8; ++i) ASSERT_TRUE(db->Insert(GenerateShape("chair", i).value(), {}).ok());
  for (MeshId id = 1; id <= 6; ++id) ASSERT_OK(db->Remove(id));
  ASSERT_OK(db->Compact());
  EXPECT_EQ(db->List()->size(), 2u);
  EXPECT_OK(db->Check());
  EXPECT_TRUE(db->Insert(GenerateShape("mug", 1).value(), {}).ok());
}

// 16 meshes: chair and table under furniture, airplane under vehicle, mug at top level.
class QueryFilterTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new testing::TempDir();
    db_ = Database::Open(dir_->File("db"), testing::FastOptions()).value().release();
    const std::vector<std::string> leaves = {"chair", "table", "airplane", "mug"};
    Classification cla;
    cla.classes = {{"furniture", "", {}}, {"chair", "furniture", {}}, {"table", "furniture", {}},
                   {"vehicle", "", {}},   {"airplane", "vehicle", {}}, {"mug", "", {}}};
    for (int i = 0; i < 16; ++i) {
      const std::string& leaf = leaves[static_cast<std::size_t>(i) % 4];
      ASSERT_TRUE(db_->Insert(GenerateShape(leaf, i).value(), {.name = "m" + std::to_string(i)}).ok());
      cla.classes[cla.Find(leaf)].models.push_back(std::to_string(i));
    }
    ASSERT_TRUE(db_->ImportClassification(cla).ok());
    ASSERT_TRUE(db_->Build().ok());
  }
  static void TearDownTestSuite() {
    delete db_;
    delete dir_;
  }
  static QueryOptions All() {
    QueryOptions o;
    o.top = 100;
    o.exhaustive = true;
    return o;
  }
  static std::vector<MeshId> Ids(const QueryResult& r) {
    std::vector<MeshId> ids;
    for (const QueryMatch& m : r.matches) ids.push_back(m.id);
    return ids;
  }
  static testing::TempDir* dir_;
  static Database* db_;
};
testing::TempDir* QueryFilterTest::dir_ = nullptr;
Database* QueryFilterTest::db_ = nullptr;

TEST_F(QueryFilterTest, AClassFilterGivesTheFullRankingRestrictedToTheSubtree) {
  const QueryResult all = db_->QueryById(1, All()).value();
  QueryOptions o = All();
  o.within_class = "furniture";
  const QueryResult furniture = db_->QueryById(1, o).value();
  std::vector<MeshId> expected;
  for (const QueryMatch& m : all.matches) {
    if (m.class_name == "chair" || m.class_name == "table") expected.push_back(m.id);
  }
  EXPECT_EQ(Ids(furniture), expected);
  EXPECT_EQ(furniture.targets, 7u);  // 8 furniture meshes but the query
  o.within_class = "airplane";
  for (const QueryMatch& m : db_->QueryById(1, o)->matches) EXPECT_EQ(m.class_name, "airplane");
  o.within_class = "nosuch";
  const Status unknown = db_->QueryById(1, o).status();
  EXPECT_TRUE(unknown.IsNotFound()) << unknown.ToString();
  EXPECT_TRUE(db_->Query(GenerateShape("mug", 99).value(), o).status().IsNotFound());
}

TEST_F(QueryFilterTest, AnIdFilterAndBothTogether) {
  const QueryResult all = db_->QueryById(2, All()).value();
  QueryOptions o = All();
  o.within_ids = {3, 4, 5, 6, 7, 2};  // the query itself matches nothing
  std::vector<MeshId> expected;
  for (MeshId id : Ids(all)) {
    if (id >= 3 && id <= 7) expected.push_back(id);
  }
  EXPECT_EQ(Ids(db_->QueryById(2, o).value()), expected);
  // An id that names no stored mesh is a mistake, not an empty filter.
  QueryOptions unknown = o;
  unknown.within_ids.push_back(999);
  const Status s = db_->QueryById(2, unknown).status();
  EXPECT_TRUE(s.IsNotFound()) << s.ToString();
  EXPECT_NE(s.message().find("999"), std::string::npos) << s.ToString();
  o.within_class = "mug";  // mugs are ids 4, 8, 12, 16
  EXPECT_EQ(Ids(db_->QueryById(2, o).value()), (std::vector<MeshId>{4}));
}

TEST_F(QueryFilterTest, FiltersHoldThroughTheCandidateStageAndClassify) {
  QueryOptions o;  // the default: candidate stage on
  o.candidates = 2;
  o.within_class = "vehicle";
  const Mesh plane = GenerateShape("airplane", 77).value();
  const QueryResult r = db_->Query(plane, o).value();
  EXPECT_FALSE(r.matches.empty());
  EXPECT_LE(r.candidates, 2u);
  for (const QueryMatch& m : r.matches) EXPECT_EQ(m.class_name, "airplane");
  o.within_class = "furniture";
  const ClassifyResult c = db_->Classify(plane, o).value();
  EXPECT_TRUE(c.class_name == "chair" || c.class_name == "table") << c.class_name;
}

}  // namespace
}  // namespace shapedb
