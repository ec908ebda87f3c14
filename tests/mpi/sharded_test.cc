// A sharded database against one database of the same meshes (issue 35): this program runs under
// mpirun with P ranks (ctest runs it on 1, 2 and 3), rank 0 running the tests through the public
// Database interface of a sharded database (the opener shapedb-mpi registers) while the other
// ranks serve its calls, and one database of the same meshes in the same process beside it.
// Every Database method and every QueryOptions field must give what the one database gives,
// and the union of the shards must equal the one database record for record: every mesh's
// records on exactly the shard its id maps to and bit for bit equal, every replicated record
// equal on every shard; only timestamps, timings, the id counter and the shards' commit records
// may differ.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <map>
#include <string>

#include "api/database_impl.h"
#include "frontend/samples.h"
#include "mpi/comm.h"
#include "mpi/sharded_database.h"
#include "shapedb/generator.h"
#include "tests/mpi/shard_compare.h"
#include "tests/store_dump.h"
#include "tests/test_util.h"

namespace shapedb {
namespace {

using frontend::SameValue;
using testing::Differences;
using testing::DumpStore;
using testing::StoreDump;
using testing::TempDir;

int g_ranks = 1;

void ExpectSameQuery(const Result<QueryResult>& want, const Result<QueryResult>& got, const std::string& what) {
  ASSERT_EQ(want.ok(), got.ok()) << what << ": " << want.status().ToString() << " / " << got.status().ToString();
  if (!want.ok()) {
    EXPECT_EQ(want.status().code(), got.status().code()) << what;
    return;
  }
  EXPECT_EQ(want->targets, got->targets) << what;
  EXPECT_EQ(want->candidates, got->candidates) << what;
  EXPECT_EQ(want->stale, got->stale) << what;
  ASSERT_EQ(want->matches.size(), got->matches.size()) << what;
  for (std::size_t i = 0; i < want->matches.size(); ++i) {
    const QueryMatch& a = want->matches[i];
    const QueryMatch& b = got->matches[i];
    EXPECT_TRUE(SameValue(a, b)) << what << " rank " << i + 1 << ": id " << a.id << " / " << b.id << ", score "
                                 << a.score << " / " << b.score;
  }
}

// The database's calls of both kinds side by side: one database, and the same under shards.
class ShardedTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    tmp_ = new TempDir();
    ProceduralOptions po;
    po.models_per_class = 2;
    ASSERT_TRUE(WriteProceduralSet(tmp_->File("models"), po).ok());
    ProceduralOptions extra;
    extra.models_per_class = 1;
    extra.seed = 7;
    extra.first_id = 1000;
    ASSERT_TRUE(WriteProceduralSet(tmp_->File("extra"), extra).ok());
    one_path_ = tmp_->File("one.db");
    sharded_path_ = tmp_->File("sharded");
    OpenBoth();
    for (Database* db : {one_, sharded_}) {
      Result<ImportReport> imported = db->ImportCollection(Cla(), tmp_->File("models"), ImportOptions());
      ASSERT_TRUE(imported.ok()) << imported.status().ToString();
      ASSERT_EQ(imported->inserted, 16u);
      BuildOptions b;
      b.descriptor = DescriptorType::kHsd;  // a quarter of FSD's distinction time; the same path
      Result<BuildReport> built = db->Build(b);
      ASSERT_TRUE(built.ok()) << built.status().ToString();
      reports_.push_back(*built);
    }
  }
  static void TearDownTestSuite() {
    CloseBoth();
    delete tmp_;
  }
  static std::string Cla() { return tmp_->File("models") + "/procedural.cla"; }
  // Half the points and three scales: the same paths at a third of the work.
  static Options Small() {
    Options o;
    DescriptorOptions d;
    d.points = 64;
    d.scales = {0.5, 1.0, 2.0};
    o.descriptors = d;
    return o;
  }
  static void OpenBoth() {
    Result<std::unique_ptr<Database>> one = DatabaseImpl::TEST_OpenOn(one_path_, Small(), nullptr);
    ASSERT_TRUE(one.ok()) << one.status().ToString();
    one_ = one->release();
    Result<std::unique_ptr<Database>> sharded = Database::Open(sharded_path_, Small());  // the sharded opener
    ASSERT_TRUE(sharded.ok()) << sharded.status().ToString();
    sharded_ = sharded->release();
  }
  static void CloseBoth() {
    delete one_;
    delete sharded_;
    one_ = sharded_ = nullptr;
  }
  // Closes both, compares every record, and opens both again.
  static void ExpectSameStores() {
    CloseBoth();
    const StoreDump one = DumpStore(one_path_);
    std::vector<StoreDump> shards;
    for (int r = 0; r < g_ranks; ++r) {
      shards.push_back(DumpStore(mpi::ShardPath(sharded_path_, static_cast<std::uint32_t>(r))));
    }
    // Not vacuous: the one database holds lists, and every shard some of them.
    EXPECT_FALSE(one.at("reverse").empty());
    for (const StoreDump& s : shards) EXPECT_FALSE(s.at("reverse").empty());
    const std::vector<std::string> diff = Differences(one, shards);
    EXPECT_TRUE(diff.empty()) << ::testing::PrintToString(diff);
    OpenBoth();
  }
  static void ExpectBothDeepChecksPass() {
    for (Database* db : {one_, sharded_}) {
      CheckReport r;
      const Status s = db->CheckDeep(&r);
      EXPECT_TRUE(s.ok()) << s.ToString();
      EXPECT_TRUE(r.deep_recomputed);
      EXPECT_GT(r.deep_records, 0u);
    }
  }
  static std::vector<MeshId> Ids() {
    Result<std::vector<MeshInfo>> all = one_->List(ListOptions());
    std::vector<MeshId> ids;
    if (all.ok()) {
      for (const MeshInfo& m : *all) ids.push_back(m.id);
    }
    return ids;
  }

  static TempDir* tmp_;
  static std::string one_path_, sharded_path_;
  static Database* one_;
  static Database* sharded_;
  static std::vector<BuildReport> reports_;
};

TempDir* ShardedTest::tmp_ = nullptr;
std::string ShardedTest::one_path_, ShardedTest::sharded_path_;
Database* ShardedTest::one_ = nullptr;
Database* ShardedTest::sharded_ = nullptr;
std::vector<BuildReport> ShardedTest::reports_;

MeshInfo WithoutTime(MeshInfo m) {
  m.inserted_unix_ms = 0;
  return m;
}

TEST_F(ShardedTest, ImportAndBuildEqualOneDatabaseRecordForRecord) {
  ASSERT_EQ(reports_.size(), 2u);
  const BuildReport& a = reports_[0];
  const BuildReport& b = reports_[1];
  EXPECT_EQ(a.classified_meshes, b.classified_meshes);
  EXPECT_EQ(a.meshes_compressed, b.meshes_compressed);
  EXPECT_EQ(a.pca_generation, b.pca_generation);
  EXPECT_EQ(a.distinction_generation, b.distinction_generation);
  EXPECT_EQ(a.maintained, b.maintained);
  EXPECT_EQ(a.truncation, b.truncation);
  EXPECT_EQ(a.descriptor, b.descriptor);
  ExpectBothDeepChecksPass();
  ExpectSameStores();
}

TEST_F(ShardedTest, ReadsEqualOneDatabase) {
  const std::vector<MeshId> ids = Ids();
  ASSERT_EQ(ids.size(), 16u);
  for (MeshId id : ids) {
    Result<MeshInfo> a = one_->Get(id), b = sharded_->Get(id);
    ASSERT_TRUE(a.ok() && b.ok()) << id;
    EXPECT_TRUE(SameValue(WithoutTime(*a), WithoutTime(*b))) << id;
    Result<Mesh> ga = one_->GetGeometry(id), gb = sharded_->GetGeometry(id);
    ASSERT_TRUE(ga.ok() && gb.ok());
    EXPECT_TRUE(SameValue(*ga, *gb)) << id;
    Result<StoredDescriptors> da = one_->GetDescriptors(id), db = sharded_->GetDescriptors(id);
    ASSERT_TRUE(da.ok() && db.ok());
    EXPECT_TRUE(SameValue(*da, *db)) << id;
    Result<MeshDistinction> xa = one_->GetDistinction(id), xb = sharded_->GetDistinction(id);
    ASSERT_TRUE(xa.ok() && xb.ok());
    EXPECT_TRUE(SameValue(*xa, *xb)) << id;
    Result<std::vector<StorageItem>> sa = one_->MeshStorage(id), sb = sharded_->MeshStorage(id);
    ASSERT_TRUE(sa.ok() && sb.ok());
    EXPECT_EQ(sa->size(), sb->size()) << id;
    Result<MeshId> fa = one_->FindByName(a->name), fb = sharded_->FindByName(a->name);
    ASSERT_TRUE(fa.ok() && fb.ok());
    EXPECT_EQ(*fa, *fb);
    Result<SurfaceDistinction> pa = one_->GetSurfaceDistinction(id, 1.0), pb = sharded_->GetSurfaceDistinction(id, 1.0);
    ASSERT_TRUE(pa.ok() && pb.ok()) << pa.status().ToString() << pb.status().ToString();
    EXPECT_TRUE(SameValue(*pa, *pb)) << id;
  }
  // Reads of what is not there fail alike.
  EXPECT_EQ(one_->Get(999).status().code(), sharded_->Get(999).status().code());
  EXPECT_EQ(one_->FindByName("nosuch").status().code(), sharded_->FindByName("nosuch").status().code());
  EXPECT_TRUE(sharded_->Get(999).status().IsNotFound());
  // Lists: all, a class subtree, pages.
  for (const ListOptions& o :
       {ListOptions{}, ListOptions{"furniture", 0, std::nullopt}, ListOptions{"", 3, 5}, ListOptions{"chair", 0, 1}}) {
    Result<std::vector<MeshInfo>> la = one_->List(o), lb = sharded_->List(o);
    ASSERT_TRUE(la.ok() && lb.ok()) << o.class_name;
    ASSERT_EQ(la->size(), lb->size()) << o.class_name << " after " << o.after;
    for (std::size_t i = 0; i < la->size(); ++i) EXPECT_TRUE(SameValue(WithoutTime((*la)[i]), WithoutTime((*lb)[i])));
  }
  EXPECT_TRUE(sharded_->List(ListOptions{"nosuch", 0, std::nullopt}).status().IsNotFound());
  Result<std::vector<ClassInfo>> ca = one_->Classes(), cb = sharded_->Classes();
  ASSERT_TRUE(ca.ok() && cb.ok());
  EXPECT_TRUE(SameValue(*ca, *cb));
  Result<Classification> ka = one_->GetClassification(), kb = sharded_->GetClassification();
  ASSERT_TRUE(ka.ok() && kb.ok());
  EXPECT_TRUE(SameValue(*ka, *kb));
  Result<PcaInfo> ia = one_->GetPcaInfo(), ib = sharded_->GetPcaInfo();
  ASSERT_TRUE(ia.ok() && ib.ok());
  EXPECT_TRUE(SameValue(*ia, *ib));
  Result<DistinctionInfo> na = one_->GetDistinctionInfo(), nb = sharded_->GetDistinctionInfo();
  ASSERT_TRUE(na.ok() && nb.ok());
  na->seconds = nb->seconds = na->load_seconds = nb->load_seconds = 0;
  EXPECT_TRUE(SameValue(*na, *nb));
  EXPECT_TRUE(SameValue(one_->descriptor_config(), sharded_->descriptor_config()));
  EXPECT_TRUE(SameValue(one_->read_options(), sharded_->read_options()));
  EXPECT_EQ(sharded_->path(), sharded_path_);
  EXPECT_FALSE(sharded_->read_only());
  // A surface the database does not hold: predicted from the (replicated) likelihood models.
  Result<Mesh> shape = GenerateShape("mug", 3);
  ASSERT_TRUE(shape.ok());
  Result<SurfaceDistinction> pa = one_->PredictSurfaceDistinction(*shape, 0.5);
  Result<SurfaceDistinction> pb = sharded_->PredictSurfaceDistinction(*shape, 0.5);
  ASSERT_TRUE(pa.ok() && pb.ok());
  EXPECT_TRUE(SameValue(*pa, *pb));
  CheckReport ra, rb;
  EXPECT_TRUE(one_->Check(&ra).ok());
  const Status checked = sharded_->Check(&rb);
  EXPECT_TRUE(checked.ok()) << checked.ToString();
  EXPECT_EQ(ra.meshes, rb.meshes);
  EXPECT_EQ(ra.classes, rb.classes);
}

// Every QueryOptions field, each set away from its default in one of these.
std::vector<std::pair<std::string, QueryOptions>> QueryVariants(const Database& db, const std::vector<MeshId>& ids) {
  std::vector<std::pair<std::string, QueryOptions>> out;
  const auto add = [&](std::string name, auto&& set) {
    QueryOptions o;
    set(o);
    out.emplace_back(std::move(name), o);
  };
  add("defaults", [](QueryOptions&) {});
  add("candidates", [](QueryOptions& o) {
    o.candidates = 4;
    o.candidate_neighbors = 8;
    o.candidate_probes = 2;
  });
  add("exhaustive top", [](QueryOptions& o) {
    o.exhaustive = true;
    o.top = 20;
  });
  add("k scales", [](QueryOptions& o) {
    o.k = 2;
    o.scales = {0.5, 1.0};
  });
  add("scale weights", [&](QueryOptions& o) {
    o.scale_weights.assign(db.descriptor_config().scales.size(), 1.0);
    o.scale_weights[0] = 0.5;
    o.scale_weights.back() = 2.0;
  });
  add("fast", [](QueryOptions& o) {
    o.fast = true;
    o.fast_features = 8;
    o.min_length = 0.2;
  });
  add("no rank", [](QueryOptions& o) { o.use_rank = false; });
  // Targets bring all their points (most of a search's work), for a few query features.
  add("all points", [](QueryOptions& o) {
    o.distinct = false;
    o.fast = true;
    o.fast_features = 4;
    o.k = 2;
  });
  add("rank terms", [](QueryOptions& o) {
    o.max_target_features = 6;
    o.max_rank = 40;
    o.alpha_rank = 0.5;
    o.gamma_rank = 2;
    o.distinction_weight = 0.5;
  });
  add("thresholds", [](QueryOptions& o) {
    o.missing_cost = 0;
    o.max_radius = 0.3;
    o.max_normal = 0.4;
    o.max_length = 0.3;
    o.max_orientation = 0.5;
  });
  add("within class, pairs", [](QueryOptions& o) {
    o.within_class = "furniture";
    o.pairs = true;
    o.top = 3;
  });
  add("within ids", [&](QueryOptions& o) {
    o.within_ids = {ids[1], ids[4], ids[7], ids[10], ids[13]};
    o.candidates = 3;
  });
  return out;
}

TEST_F(ShardedTest, QueriesEqualOneDatabaseUnderEveryOption) {
  const std::vector<MeshId> ids = Ids();
  ASSERT_EQ(ids.size(), 16u);
  const std::string file = tmp_->File("extra") + "/db/10/m1000/m1000.off";
  for (const auto& [name, o] : QueryVariants(*one_, ids)) {
    for (MeshId id : {ids[0], ids[5], ids[11]}) {
      ExpectSameQuery(one_->QueryById(id, o), sharded_->QueryById(id, o), name + ", mesh " + std::to_string(id));
    }
    ExpectSameQuery(one_->QueryFile(file, o), sharded_->QueryFile(file, o), name + ", a file");
  }
  // Every stored mesh under the candidate stage (each shard's candidates chosen as one
  // database's), and classification from its matches.
  QueryOptions o;
  o.candidates = 5;
  for (MeshId id : ids) {
    ExpectSameQuery(one_->QueryById(id, o), sharded_->QueryById(id, o), "candidates, mesh " + std::to_string(id));
    if (id % 4 != 1) continue;
    Result<ClassifyResult> a = one_->ClassifyById(id, o), b = sharded_->ClassifyById(id, o);
    ASSERT_TRUE(a.ok() && b.ok());
    EXPECT_EQ(a->class_name, b->class_name);
    EXPECT_TRUE(SameValue(a->classes, b->classes));
  }
  Result<Mesh> shape = GenerateShape("chair", 11);
  ASSERT_TRUE(shape.ok());
  Result<ClassifyResult> a = one_->Classify(*shape, o), b = sharded_->Classify(*shape, o);
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_TRUE(SameValue(a->classes, b->classes));
  // What one database refuses, the shards refuse alike.
  QueryOptions unknown;
  unknown.within_ids = {ids[0], 777};
  EXPECT_TRUE(sharded_->QueryById(ids[1], unknown).status().IsNotFound());
  unknown = QueryOptions();
  unknown.within_class = "nosuch";
  EXPECT_TRUE(sharded_->QueryById(ids[1], unknown).status().IsNotFound());
  EXPECT_TRUE(sharded_->QueryById(999, QueryOptions()).status().IsNotFound());
  QueryOptions weights;
  weights.scale_weights = {1.0};
  EXPECT_TRUE(sharded_->QueryById(ids[1], weights).status().IsInvalidArgument());
}

TEST_F(ShardedTest, BackupCompactAndReadersSeeOneCommit) {
  const std::string copy = tmp_->File("backup");
  ASSERT_TRUE(sharded_->Backup(copy).ok());
  ASSERT_TRUE(sharded_->Compact().ok());
  {
    Options o;
    o.read_only = true;
    Result<std::unique_ptr<Database>> reader = Database::Open(copy, o);
    ASSERT_TRUE(reader.ok()) << reader.status().ToString();
    EXPECT_TRUE((*reader)->read_only());
    Result<std::vector<MeshInfo>> a = sharded_->List(ListOptions()), b = (*reader)->List(ListOptions());
    ASSERT_TRUE(a.ok() && b.ok());
    EXPECT_EQ(a->size(), b->size());
    EXPECT_TRUE((*reader)->Insert(testing::UnitCube(), InsertOptions()).status().IsNotSupported());
    EXPECT_TRUE((*reader)->CheckDeep(nullptr).ok());
  }
  // A reader of the live database catches up with the writer at Refresh.
  Options o;
  o.read_only = true;
  Result<std::unique_ptr<Database>> reader = Database::Open(sharded_path_, o);
  ASSERT_TRUE(reader.ok()) << reader.status().ToString();
  Result<std::vector<MeshInfo>> before = (*reader)->List(ListOptions());
  ASSERT_TRUE(before.ok());
  Result<Mesh> shape = GenerateShape("lamp", 5);
  ASSERT_TRUE(shape.ok());
  InsertOptions named;
  named.name = "for-the-reader";
  Result<MeshId> added = sharded_->Insert(*shape, named);
  ASSERT_TRUE(added.ok()) << added.status().ToString();
  ASSERT_TRUE((*reader)->Refresh().ok());
  Result<MeshId> seen = (*reader)->FindByName("for-the-reader");
  ASSERT_TRUE(seen.ok()) << seen.status().ToString();
  EXPECT_EQ(*seen, *added);
  ASSERT_TRUE(sharded_->Remove(*added, WriteOptions()).ok());
  // The one database took none of this: the writes' test compares stores afterwards, so the
  // same insert and remove go there too.
  Result<MeshId> mirrored = one_->Insert(*shape, named);
  ASSERT_TRUE(mirrored.ok());
  EXPECT_EQ(*mirrored, *added);
  ASSERT_TRUE(one_->Remove(*mirrored, WriteOptions()).ok());
}

// Every write through the shards leaves them equal to one database that took the same writes
// through its own maintained path (which its tests hold equal to a rebuild), record for
// record; what one database refuses, the shards refuse and change nothing.
TEST_F(ShardedTest, WritesKeepTheShardsEqualToOneDatabase) {
  std::vector<MeshId> ids = Ids();
  const auto both = [&](auto&& write, const std::string& what) {
    auto a = write(*one_);
    auto b = write(*sharded_);
    ASSERT_EQ(a.ok(), b.ok()) << what << ": " << a.status().ToString() << " / " << b.status().ToString();
    if (!a.ok()) {
      EXPECT_EQ(a.status().code(), b.status().code()) << what << ": " << b.status().ToString();
    }
  };
  // Inserts of a mesh and of a file, classified and not.
  Result<Mesh> chair = GenerateShape("chair", 21);
  ASSERT_TRUE(chair.ok());
  InsertOptions classified;
  classified.class_name = "chair";
  both([&](Database& db) { return db.Insert(*chair, classified); }, "insert a mesh");
  const std::string file = tmp_->File("extra") + "/db/10/m1001/m1001.off";
  both([&](Database& db) { return db.InsertFile(file, InsertOptions()); }, "insert a file unclassified");
  // Refused alike: a name taken, an unknown class, one created explicitly.
  both([&](Database& db) { return db.InsertFile(file, InsertOptions()); }, "a name taken");
  InsertOptions unknown;
  unknown.class_name = "nosuch";
  unknown.name = "x1";
  both([&](Database& db) { return db.Insert(*chair, unknown); }, "an unknown class");
  unknown.create_class = true;
  both([&](Database& db) { return db.Insert(*chair, unknown); }, "a class created");
  // Class changes: into another class, out of every class, back, and refused.
  both([&](Database& db) { return Result<int>(db.SetClass(ids[2], "mug", SetClassOptions())); }, "set-class");
  both([&](Database& db) { return Result<int>(db.SetClass(ids[3], "", SetClassOptions())); }, "unclassify");
  both([&](Database& db) { return Result<int>(db.SetClass(ids[3], "table", SetClassOptions())); }, "classify again");
  both([&](Database& db) { return Result<int>(db.SetClass(ids[4], "nosuch2", SetClassOptions())); }, "unknown");
  // Removes (classified and not) and one of a mesh that is not there.
  both([&](Database& db) { return Result<int>(db.Remove(ids[6], WriteOptions())); }, "remove");
  both([&](Database& db) { return Result<int>(db.Remove(999, WriteOptions())); }, "remove a missing mesh");
  // Imports into the built database: a classified collection and an unclassified folder.
  both(
      [&](Database& db) {
        ImportOptions o;
        o.skip_existing = true;
        return db.ImportCollection(tmp_->File("extra") + "/procedural.cla", tmp_->File("extra"), o);
      },
      "import into a built database");
  both(
      [&](Database& db) {
        ImportFolderOptions o;
        o.import.skip_existing = true;
        o.classes_from_folders = true;
        return db.ImportFolder(tmp_->File("extra") + "/db/10", o);
      },
      "import a folder");
  ExpectBothDeepChecksPass();
  ExpectSameStores();
  for (MeshId id : Ids()) {
    ExpectSameQuery(one_->QueryById(id, QueryOptions()), sharded_->QueryById(id, QueryOptions()),
                    "after the writes, mesh " + std::to_string(id));
  }
  // A whole classification: distinction goes stale alike, and a build makes it current again.
  Result<Classification> cla = one_->GetClassification();
  ASSERT_TRUE(cla.ok());
  // Merged (the same classes: nothing changes), then replacing (one class loses its meshes): the same reports and stores.
  for (bool replace : {false, true}) {
    if (replace) cla->classes.back().models.clear();
    Result<ClassificationReport> ra = one_->ImportClassification(*cla, {.replace = replace});
    Result<ClassificationReport> rb = sharded_->ImportClassification(*cla, {.replace = replace});
    ASSERT_TRUE(ra.ok() && rb.ok()) << rb.status().ToString();
    EXPECT_TRUE(SameValue(*ra, *rb));
    ExpectSameStores();
  }
  // A model naming no mesh fails alike, changing nothing.
  cla->classes.front().models.push_back("nosuch");
  EXPECT_TRUE(one_->ImportClassification(*cla, {.replace = true}).status().IsNotFound());
  const Status missing = sharded_->ImportClassification(*cla, {.replace = true}).status();
  EXPECT_TRUE(missing.IsNotFound()) << missing.ToString();
  ExpectSameStores();
  EXPECT_TRUE(sharded_->QueryById(Ids()[0], QueryOptions())->stale);
  BuildOptions b;
  b.descriptor = DescriptorType::kHsd;
  ASSERT_TRUE(one_->Build(b).ok());
  Result<BuildReport> rebuilt = sharded_->Build(b);
  ASSERT_TRUE(rebuilt.ok()) << rebuilt.status().ToString();
  // Exact distinction needs every mesh in one process: refused on shards, changing nothing.
  if (g_ranks > 1) {
    BuildOptions exact;
    exact.mode = BuildMode::kExact;
    EXPECT_TRUE(sharded_->Build(exact).status().IsNotSupported());
  }
  ExpectBothDeepChecksPass();
  ExpectSameStores();

  // Every label removed (issue 36): both build unsupervised distinction (pseudo-classes fitted
  // on shard 0 over every shard's GHSDs), and stay equal through an insert (its pseudo-class
  // from the shard that described it), a label (which unsupervised distinction does not use)
  // and a remove.
  Classification none;
  ASSERT_TRUE(one_->ImportClassification(none, {.replace = true}).ok());
  ASSERT_TRUE(sharded_->ImportClassification(none, {.replace = true}).ok());
  Result<BuildReport> ua = one_->Build(b);
  Result<BuildReport> ub = sharded_->Build(b);
  ASSERT_TRUE(ua.ok() && ub.ok()) << ub.status().ToString();
  EXPECT_TRUE(ua->unsupervised);
  EXPECT_TRUE(ub->unsupervised);
  EXPECT_EQ(ua->pseudo_classes, ub->pseudo_classes);
  ExpectSameStores();
  Result<Mesh> mug = GenerateShape("mug", 33);
  ASSERT_TRUE(mug.ok());
  both([&](Database& db) { return db.Insert(*mug, InsertOptions()); }, "insert without labels");
  ids = Ids();
  both([&](Database& db) { return Result<int>(db.SetClass(ids[1], "mug", {.create_class = true})); }, "a label");
  both([&](Database& db) { return Result<int>(db.Remove(ids[2], WriteOptions())); }, "remove without labels");
  ExpectBothDeepChecksPass();
  ExpectSameStores();
  for (MeshId id : Ids()) {
    ExpectSameQuery(one_->QueryById(id, QueryOptions()), sharded_->QueryById(id, QueryOptions()),
                    "unsupervised, mesh " + std::to_string(id));
  }
  ExpectSameQuery(one_->Query(*mug, QueryOptions()), sharded_->Query(*mug, QueryOptions()), "unsupervised, a file");
}

}  // namespace
}  // namespace shapedb

int main(int argc, char** argv) {
  const shapedb::mpi::MpiSession session(&argc, &argv);
  const shapedb::mpi::Comm comm;
  if (comm.rank() != 0) return shapedb::mpi::RunFollower(comm);
  shapedb::g_ranks = comm.size();
  shapedb::SetShardedOpener(shapedb::mpi::ShardedOpenerOn(comm));
  ::testing::InitGoogleTest(&argc, argv);
  const int code = RUN_ALL_TESTS();
  shapedb::SetShardedOpener(nullptr);
  shapedb::mpi::StopFollowers(comm);
  return code;
}
