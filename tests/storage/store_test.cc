#include "storage/store.h"

#include <map>

#include <capnp/message.h>
#include <capnp/serialize.h>
#include <rocksdb/db.h>

#include <gtest/gtest.h>

#include "storage/codec.h"
#include "storage/distinction_codec.h"
#include "storage/keys.h"
#include "storage/schema/records.capnp.h"
#include "tests/test_util.h"

namespace shapedb::storage {
namespace {

using testing::TempDir;

MeshInfo Info(MeshId id, const std::string& name) {
  MeshInfo m;
  m.id = id;
  m.name = name;
  m.vertex_count = 8;
  m.triangle_count = 12;
  return m;
}

TEST(StoreTest, FirstOpenCreatesEveryColumnFamilyAndTheMetaRecord) {
  TempDir dir;
  const std::string path = dir.File("db");
  {
    Result<std::unique_ptr<Store>> s = Store::Open(path, {});
    ASSERT_TRUE(s.ok()) << s.status().ToString();
    Result<DatabaseMeta> meta = (*s)->ReadMeta(nullptr);
    ASSERT_TRUE(meta.ok());
    EXPECT_EQ(meta->format, "shapedb");
    EXPECT_EQ(meta->next_mesh_id, 1u);
    EXPECT_EQ(meta->schema_version, CurrentSchemaVersion());
  }
  std::vector<std::string> families;
  ASSERT_TRUE(rocksdb::DB::ListColumnFamilies(rocksdb::DBOptions(), path, &families).ok());
  for (int f = 0; f < static_cast<int>(Family::kCount); ++f) {
    EXPECT_NE(std::find(families.begin(), families.end(), kFamilyNames[f]), families.end()) << kFamilyNames[f];
  }
}

std::string MetaOfVersion(std::uint16_t version) {
  capnp::MallocMessageBuilder message;
  auto b = message.initRoot<schema::DatabaseMeta>();
  b.setSchemaVersion(version);
  b.setFormat("shapedb");
  b.setNextMeshId(9);
  const kj::Array<capnp::word> words = capnp::messageToFlatArray(message);
  return std::string(reinterpret_cast<const char*>(words.asBytes().begin()), words.asBytes().size());
}

// A database of an older schema version opens and is marked with the current one, so that
// older libraries refuse it once this one may have written what they cannot read; a newer
// one is refused.
TEST(StoreTest, OpenMarksOlderDatabasesWithTheCurrentSchemaVersionAndRefusesNewerOnes) {
  TempDir dir;
  const std::string path = dir.File("db");
  ASSERT_GE(CurrentSchemaVersion(), 2);
  {
    Result<std::unique_ptr<Store>> s = Store::Open(path, {});
    ASSERT_TRUE(s.ok());
    Store::Batch b;
    b.Put(Family::kMeta, kMetaKey, MetaOfVersion(1));
    ASSERT_TRUE((*s)->Write(b, true).ok());
    Result<DatabaseMeta> meta = (*s)->ReadMeta(nullptr);
    ASSERT_TRUE(meta.ok());
    EXPECT_EQ(meta->schema_version, 1);
  }
  {
    Result<std::unique_ptr<Store>> s = Store::Open(path, {});
    ASSERT_TRUE(s.ok()) << s.status().ToString();
    Result<DatabaseMeta> meta = (*s)->ReadMeta(nullptr);
    ASSERT_TRUE(meta.ok());
    EXPECT_EQ(meta->schema_version, CurrentSchemaVersion());
    EXPECT_EQ(meta->next_mesh_id, 9u);  // nothing else changed
    Store::Batch b;
    b.Put(Family::kMeta, kMetaKey, MetaOfVersion(static_cast<std::uint16_t>(CurrentSchemaVersion() + 1)));
    ASSERT_TRUE((*s)->Write(b, true).ok());
  }
  const Status refused = Store::Open(path, {}).status();
  EXPECT_EQ(refused.code(), Status::Code::kNotSupported) << refused.ToString();
  EXPECT_NE(refused.ToString().find("newer than this library"), std::string::npos) << refused.ToString();
}

TEST(StoreTest, OpenOptionsAreHonoured) {
  TempDir dir;
  StoreOptions no_create;
  no_create.create_if_missing = false;
  EXPECT_TRUE(Store::Open(dir.File("none"), no_create).status().IsNotFound());
  ASSERT_TRUE(Store::Open(dir.File("db"), {}).ok());
  StoreOptions exclusive;
  exclusive.error_if_exists = true;
  EXPECT_TRUE(Store::Open(dir.File("db"), exclusive).status().IsAlreadyExists());
}

TEST(StoreTest, ASecondOpenOfTheSameDirectoryIsRefused) {
  TempDir dir;
  Result<std::unique_ptr<Store>> first = Store::Open(dir.File("db"), {});
  ASSERT_TRUE(first.ok());
  Result<std::unique_ptr<Store>> second = Store::Open(dir.File("db"), {});
  ASSERT_FALSE(second.ok());
  EXPECT_EQ(second.status().code(), Status::Code::kFailedPrecondition) << second.status().ToString();
}

TEST(StoreTest, ARocksDbThatIsNotShapedbIsRefused) {
  TempDir dir;
  rocksdb::Options o;
  o.create_if_missing = true;
  rocksdb::DB* raw = nullptr;
  ASSERT_TRUE(rocksdb::DB::Open(o, dir.File("other"), &raw).ok());
  ASSERT_TRUE(raw->Put(rocksdb::WriteOptions(), "key", "value").ok());
  delete raw;
  Result<std::unique_ptr<Store>> s = Store::Open(dir.File("other"), {});
  ASSERT_FALSE(s.ok());
  EXPECT_TRUE(s.status().IsCorruption()) << s.status().ToString();
}

// Regression (kill tests): a creation killed after RocksDB made its files but before the meta
// record was written leaves an empty RocksDB; it is no database yet, and creating finishes it.
TEST(StoreTest, AnInterruptedCreationIsFinishedNotCorruption) {
  TempDir dir;
  rocksdb::Options o;
  o.create_if_missing = true;
  rocksdb::DB* raw = nullptr;
  ASSERT_TRUE(rocksdb::DB::Open(o, dir.File("db"), &raw).ok());
  delete raw;
  StoreOptions no_create;
  no_create.create_if_missing = false;
  Result<std::unique_ptr<Store>> absent = Store::Open(dir.File("db"), no_create);
  ASSERT_FALSE(absent.ok());
  EXPECT_TRUE(absent.status().IsNotFound()) << absent.status().ToString();
  Result<std::unique_ptr<Store>> created = Store::Open(dir.File("db"), {});
  ASSERT_TRUE(created.ok()) << created.status().ToString();
  EXPECT_TRUE((*created)->ReadMeta(nullptr).ok());
}

TEST(StoreTest, BatchSpansFamiliesAndIsVisibleAllAtOnce) {
  TempDir dir;
  std::unique_ptr<Store> s = Store::Open(dir.File("db"), {}).value();
  const auto before = s->GetSnapshot();
  Store::Batch b;
  b.PutMesh(Info(1, "a"));
  b.PutGeometry(1, testing::UnitCube());
  b.PutName("a", 1);
  b.PutClass({"c", "", 0});
  b.PutMember("c", 1);
  ASSERT_OK(s->Write(b, true));
  EXPECT_TRUE(s->ReadMesh(nullptr, 1).ok());
  EXPECT_TRUE(s->ReadGeometry(nullptr, 1).ok());
  EXPECT_EQ(*s->LookupName(nullptr, "a").value(), 1u);
  EXPECT_TRUE(s->ReadClass(nullptr, "c").value().has_value());
  // The snapshot taken before the write sees none of it.
  EXPECT_TRUE(s->ReadMesh(before.get(), 1).status().IsNotFound());
  EXPECT_TRUE(s->ReadGeometry(before.get(), 1).status().IsNotFound());
  EXPECT_FALSE(s->LookupName(before.get(), "a").value().has_value());
  EXPECT_FALSE(s->ReadClass(before.get(), "c").value().has_value());
}

// Maintained R-lists are written as edits (merge operands) on top of a whole list; reads,
// scans and reopens see the edited list, and an edit with no list under it makes that one
// read Corruption (with why) without stopping later writes or compactions.
TEST(StoreTest, RListEditsMergeIntoTheStoredListAcrossReopens) {
  TempDir dir;
  const std::string key = ScaleMeshPointKey(1, 7, 3);
  const std::string orphan = ScaleMeshPointKey(1, 8, 0);
  const auto read = [&](Store& s, const std::string& k) -> Result<RListRecord> {
    SHAPEDB_ASSIGN_OR_RETURN(std::optional<std::string> raw, s.Get(nullptr, Family::kReverse, k));
    if (!raw) return Status::NotFound("no list");
    return DecodeRList(*raw);
  };
  using Entries = std::vector<std::pair<std::uint64_t, std::uint32_t>>;
  {
    std::unique_ptr<Store> s = Store::Open(dir.File("db"), {}).value();
    Store::Batch b;
    b.Put(Family::kReverse, key, EncodeRList({2, {{1, 0}, {2, 0}, {3, 0}}}));
    b.Merge(Family::kReverse, key, EncodeRListEdit({2, 1, 0, {{9, 4}}, 3}));  // in at 1, cut to 3
    ASSERT_OK(s->Write(b, true));
    const auto before = s->GetSnapshot();
    Store::Batch c;
    c.Merge(Family::kReverse, key, EncodeRListEdit({2, 0, 1, {}, 2}));  // first entry out
    c.Merge(Family::kReverse, orphan, EncodeRListEdit({2, 0, 0, {{5, 5}}, 1}));
    ASSERT_OK(s->Write(c, true));
    EXPECT_EQ(read(*s, key).value().list, (Entries{{9, 4}, {2, 0}}));
    // A snapshot before the second batch sees the first edit only.
    const std::optional<std::string> old = s->Get(before.get(), Family::kReverse, key).value();
    ASSERT_TRUE(old.has_value());
    EXPECT_EQ(DecodeRList(*old).value().list, (Entries{{1, 0}, {9, 4}, {2, 0}}));
    const Status orphaned = read(*s, orphan).status();
    EXPECT_TRUE(orphaned.IsCorruption()) << orphaned.ToString();
    EXPECT_NE(orphaned.message().find("no list"), std::string::npos) << orphaned.ToString();
    int scanned = 0;
    ASSERT_OK(s->ForEachRaw(nullptr, Family::kReverse, [&](std::string_view k, std::string_view v) {
      if (k == key) {
        EXPECT_EQ(DecodeRList(v).value().list, (Entries{{9, 4}, {2, 0}}));
      }
      ++scanned;
      return Status::OK();
    }));
    EXPECT_EQ(scanned, 2);
  }
  // Closing flushed the operands into tables; they still apply, and writes go on.
  std::unique_ptr<Store> s = Store::Open(dir.File("db"), {}).value();
  EXPECT_EQ(read(*s, key).value().list, (Entries{{9, 4}, {2, 0}}));
  EXPECT_TRUE(read(*s, orphan).status().IsCorruption());
  Store::Batch d;
  d.Merge(Family::kReverse, key, EncodeRListEdit({2, 2, 0, {{4, 1}}, 3}));
  d.Delete(Family::kReverse, orphan);
  ASSERT_OK(s->Write(d, true));
  EXPECT_EQ(read(*s, key).value().list, (Entries{{9, 4}, {2, 0}, {4, 1}}));
  EXPECT_TRUE(read(*s, orphan).status().IsNotFound());
}

TEST(StoreTest, KeysAreBigEndianSoScansComeOutInIdOrder) {
  TempDir dir;
  std::unique_ptr<Store> s = Store::Open(dir.File("db"), {}).value();
  Store::Batch b;
  const std::vector<MeshId> ids = {256, 1, 255, 65536, 2, 70000000000ull};
  for (MeshId id : ids) b.PutMesh(Info(id, std::to_string(id)));
  for (MeshId id : ids) b.PutMember("cls", id);
  ASSERT_OK(s->Write(b, false));
  std::vector<MeshId> seen;
  ASSERT_OK(s->ForEachMesh(nullptr, [&](const MeshInfo& m) {
    seen.push_back(m.id);
    return Status::OK();
  }));
  std::vector<MeshId> sorted = ids;
  std::sort(sorted.begin(), sorted.end());
  EXPECT_EQ(seen, sorted);
  seen.clear();
  ASSERT_OK(s->ForEachMember(nullptr, "cls", [&](MeshId id) {
    seen.push_back(id);
    return Status::OK();
  }));
  EXPECT_EQ(seen, sorted);
  EXPECT_EQ(MeshKey(0x0102030405060708ull), std::string("\x01\x02\x03\x04\x05\x06\x07\x08", 8));
}

TEST(StoreTest, MemberPrefixesDoNotCollide) {
  TempDir dir;
  std::unique_ptr<Store> s = Store::Open(dir.File("db"), {}).value();
  Store::Batch b;
  b.PutMember("car", 1);
  b.PutMember("car_sports", 2);
  b.PutMember("ca", 3);
  ASSERT_OK(s->Write(b, false));
  std::vector<MeshId> seen;
  ASSERT_OK(s->ForEachMember(nullptr, "car", [&](MeshId id) {
    seen.push_back(id);
    return Status::OK();
  }));
  EXPECT_EQ(seen, std::vector<MeshId>{1});
}

TEST(StoreTest, DataSurvivesReopen) {
  TempDir dir;
  {
    std::unique_ptr<Store> s = Store::Open(dir.File("db"), {}).value();
    Store::Batch b;
    b.PutMesh(Info(5, "x"));
    b.PutGeometry(5, testing::UnitCube());
    ASSERT_OK(s->Write(b, true));
  }
  std::unique_ptr<Store> s = Store::Open(dir.File("db"), {}).value();
  EXPECT_EQ(s->ReadMesh(nullptr, 5).value().name, "x");
  EXPECT_EQ(s->ReadGeometry(nullptr, 5).value().V, testing::UnitCube().V);
}

// Every record kind has a typed read and write (api/ never builds a key): what is written
// reads back equal, absent records read as nullopt, deletes remove exactly their own records.
TEST(StoreTest, TypedRecordsRoundTripAndDeleteOnlyTheirOwn) {
  TempDir dir;
  std::unique_ptr<Store> s = Store::Open(dir.File("db"), {}).value();
  EXPECT_FALSE(s->ReadDistinctionState(nullptr).value().has_value());
  EXPECT_FALSE(s->ReadLikelihoodModels(nullptr, 2).value().has_value());
  EXPECT_FALSE(s->ReadDescriptorConfig(nullptr).value().has_value());
  EXPECT_FALSE(s->ReadPcaState(nullptr).value().has_value());
  EXPECT_FALSE(s->HasMeshes(nullptr).value());

  DistinctionState state;
  state.generation = 7;
  state.maintained = true;
  state.truncation = 4;
  LikelihoodModel model;
  model.generation = 7;
  engine::RowMatrixXf rows(4, 2);
  rows << 0, 1, 1, 0, 2, 2, 0.5f, 0.25f;
  model.gaussian = engine::FitGaussian(rows).value();
  model.bin_edges = {0.5};
  model.bin_means = {0.1, 0.9};
  model.bin_counts = {3, 4};
  DistinctionRecord d{7, {0.5f, 0.25f}, {-1.f, -2.f}, {0.4f, 0.3f}};
  RtdRecord r{7, {1, 2}, {0.1f, 0.2f, 0.3f, 0.4f}};
  FeatureRecord f{7, {1, 0}, 0.3, false};
  RListRecord list{7, {{2, 1}, {3, 0}}};
  PcaState pca{2, true, 5, 6};
  Store::Batch b;
  b.PutMesh(Info(1, "a"));
  b.PutDistinctionState(state);
  b.PutLikelihood(0, model);
  b.PutLikelihood(1, model);
  for (std::uint8_t k = 0; k < 2; ++k) {
    b.PutDistinction(k, 1, d);
    b.PutRtd(k, 1, r);
    b.PutFeatures(k, 1, f);
    for (std::uint32_t p = 0; p < 2; ++p) b.PutRList(k, 1, p, list);
  }
  b.PutRList(0, 9, 0, list);  // another mesh's list
  b.PutPcaState(pca);
  ASSERT_TRUE(s->Write(b, false).ok());

  EXPECT_TRUE(s->HasMeshes(nullptr).value());
  EXPECT_EQ(s->ReadDistinctionState(nullptr).value()->generation, 7u);
  EXPECT_EQ(s->ReadLikelihoodModels(nullptr, 2).value()->size(), 2u);
  EXPECT_FALSE(s->ReadLikelihoodModels(nullptr, 3).value().has_value()) << "scale index 2 has none";
  EXPECT_EQ(s->ReadLikelihood(nullptr, 1).value()->bin_counts, model.bin_counts);
  EXPECT_EQ(s->ReadDistinction(nullptr, 1, 1).value()->scores, d.scores);
  EXPECT_EQ(s->ReadRtd(nullptr, 1, 1).value()->distances, r.distances);
  EXPECT_EQ(s->ReadFeatures(nullptr, 1, 1).value()->indices, f.indices);
  EXPECT_EQ(*s->ReadScaleRecordBytes(nullptr, ScaleRecord::kRtd, 0, 1).value(), EncodeRtd(r));
  EXPECT_FALSE(s->ReadDistinction(nullptr, 0, 2).value().has_value());
  EXPECT_EQ(s->ReadRList(nullptr, 1, 1, 1).value()->list, list.list);
  EXPECT_EQ(s->ReadPcaState(nullptr).value()->generation, 2u);
  EXPECT_EQ(s->CountRLists(nullptr).value(), 5u);
  std::vector<std::pair<MeshId, std::uint32_t>> seen;
  ASSERT_TRUE(s->ForEachRList(nullptr, 0, [&](MeshId id, std::uint32_t p, RListRecord&& l) {
                 EXPECT_EQ(l.list, list.list);
                 seen.emplace_back(id, p);
                 return Status::OK();
               }).ok());
  EXPECT_EQ(seen, (std::vector<std::pair<MeshId, std::uint32_t>>{{1, 0}, {1, 1}, {9, 0}}));

  // A mesh's scale records go with their lists; other meshes' and scales' stay.
  Store::Batch del;
  del.DeleteScaleRecords(0, 1, 2);
  ASSERT_TRUE(s->Write(del, false).ok());
  EXPECT_FALSE(s->ReadDistinction(nullptr, 0, 1).value().has_value());
  EXPECT_FALSE(s->ReadFeatures(nullptr, 0, 1).value().has_value());
  EXPECT_FALSE(s->ReadRList(nullptr, 0, 1, 0).value().has_value());
  EXPECT_TRUE(s->ReadDistinction(nullptr, 1, 1).value().has_value());
  EXPECT_TRUE(s->ReadRList(nullptr, 0, 9, 0).value().has_value());
  EXPECT_EQ(s->CountRLists(nullptr).value(), 3u);
  Store::Batch all;
  ASSERT_TRUE(s->DeleteEveryRList(&all).ok());
  ASSERT_TRUE(s->Write(all, false).ok());
  EXPECT_EQ(s->CountRLists(nullptr).value(), 0u);

  // A damaged record reads as Corruption naming it, not as absent.
  Store::Batch bad;
  bad.PutScaleRecordBytes(ScaleRecord::kDistinction, 1, 1, "not a record");
  ASSERT_TRUE(s->Write(bad, false).ok());
  const Result<std::optional<DistinctionRecord>> damaged = s->ReadDistinction(nullptr, 1, 1);
  ASSERT_FALSE(damaged.ok());
  EXPECT_TRUE(damaged.status().IsCorruption());
  EXPECT_NE(damaged.status().message().find("distinction of mesh 1 at scale index 1"), std::string::npos)
      << damaged.status().ToString();
}

TEST(StoreTest, DeleteClassificationDropsEveryClassAndMembershipOnly) {
  TempDir dir;
  std::unique_ptr<Store> s = Store::Open(dir.File("db"), {}).value();
  Store::Batch b;
  b.PutMesh(Info(1, "a"));
  b.PutClass(ClassRecord{"chair", "", 0});
  b.PutClass(ClassRecord{"table", "", 1});
  b.PutMember("chair", 1);
  ASSERT_TRUE(s->Write(b, false).ok());
  Store::Batch del;
  ASSERT_TRUE(s->DeleteClassification(&del).ok());
  ASSERT_TRUE(s->Write(del, false).ok());
  EXPECT_FALSE(s->ReadClass(nullptr, "chair").value().has_value());
  EXPECT_FALSE(s->ReadClass(nullptr, "table").value().has_value());
  int members = 0;
  ASSERT_TRUE(s->ForEachMember(nullptr, "chair", [&](MeshId) {
                 ++members;
                 return Status::OK();
               }).ok());
  EXPECT_EQ(members, 0);
  EXPECT_TRUE(s->ReadMesh(nullptr, 1).ok());
}

}  // namespace
}  // namespace shapedb::storage

namespace shapedb::storage {
namespace {

// A sharded write keeps its prepared batch as bytes (mpi/sharded_commit.h): decoding must give
// back the same changes, merges included, and refuse bytes Encode did not make.
TEST(StoreBatchTest, AnEncodedBatchDecodesToTheSameChanges) {
  TempDir dir;
  StoreOptions o;
  const auto open = [&](const std::string& name) {
    Result<std::unique_ptr<Store>> s = Store::Open(dir.File(name), o);
    EXPECT_TRUE(s.ok()) << s.status().ToString();
    return std::move(s).value();
  };
  std::unique_ptr<Store> direct = open("direct"), decoded = open("decoded");
  RListRecord list;
  list.generation = 3;
  list.list = {{7, 1}, {9, 2}, {11, 0}};
  RListEdit edit;
  edit.generation = 3;
  edit.position = 1;
  edit.erase = 1;
  edit.inserted = {{13, 4}};
  edit.length = 3;
  for (Store* s : {direct.get(), decoded.get()}) {
    Store::Batch setup;
    setup.PutMesh(Info(5, "gone"));
    setup.PutRList(0, 1, 0, list);
    ASSERT_TRUE(s->Write(setup, true).ok());
  }
  Store::Batch batch;
  batch.PutMesh(Info(1, "one"));
  batch.PutName("one", 1);
  batch.DeleteMesh(5);
  batch.MergeRListEdit(0, 1, 0, EncodeRListEdit(edit));
  batch.Put(Family::kMeta, kPendingKey, std::string("\0binary\xff", 8));
  const std::string bytes = batch.Encode();
  Result<Store::Batch> back = Store::Batch::Decode(bytes);
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  EXPECT_EQ(back->Encode(), bytes);
  EXPECT_EQ(back->size_bytes(), batch.size_bytes());
  ASSERT_TRUE(direct->Write(batch, true).ok());
  ASSERT_TRUE(decoded->Write(*back, true).ok());
  for (int f = 0; f < static_cast<int>(Family::kCount); ++f) {
    std::map<std::string, std::string> a, b;
    for (auto [store, out] : {std::pair{direct.get(), &a}, std::pair{decoded.get(), &b}}) {
      ASSERT_TRUE(store
                      ->ForEachRaw(nullptr, static_cast<Family>(f),
                                   [&](std::string_view k, std::string_view v) {
                                     if (k != kMetaKey) out->emplace(std::string(k), std::string(v));
                                     return Status::OK();
                                   })
                      .ok());
    }
    EXPECT_EQ(a, b) << kFamilyNames[f];
  }
  Result<std::optional<RListRecord>> merged = decoded->ReadRList(nullptr, 0, 1, 0);
  ASSERT_TRUE(merged.ok() && merged->has_value());
  EXPECT_EQ((*merged)->list, (std::vector<std::pair<std::uint64_t, std::uint32_t>>{{7, 1}, {13, 4}, {11, 0}}));
  for (const std::string& bad : {std::string(), std::string("shapedb-batch-1"), bytes.substr(0, bytes.size() - 1),
                                 bytes + "x", std::string("not a batch at all")}) {
    EXPECT_TRUE(Store::Batch::Decode(bad).status().IsCorruption()) << bad.size();
  }
}

}  // namespace
}  // namespace shapedb::storage
