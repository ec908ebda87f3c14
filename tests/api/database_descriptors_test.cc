// Descriptors in the store: what an insert keeps, what a build compresses, and how both stay
// consistent across inserts, removes, reopens and interrupted builds.
#include <gtest/gtest.h>

#include "engine/descriptors/pca.h"
#include "storage/store.h"
#include "tests/api/database_test_peer.h"
#include "tests/store_dump.h"
#include "tests/test_util.h"

namespace shapedb {
namespace {

std::unique_ptr<Database> OpenDb(const std::string& path) {
  return Database::Open(path, testing::FastOptions()).value();
}

void InsertSome(Database& db, int n, int first = 0) {
  const std::vector<std::string> classes = ProceduralClasses();
  for (int i = first; i < first + n; ++i) {
    const std::string cls = classes[static_cast<std::size_t>(i) % classes.size()];
    ASSERT_TRUE(db.Insert(GenerateShape(cls, static_cast<std::uint64_t>(i)).value(),
                          {.name = "m" + std::to_string(i), .class_name = cls, .create_class = true})
                    .ok());
  }
}

TEST(DatabaseDescriptorsTest, InsertStoresSamplesRawHsdAndGlobals) {
  testing::TempDir dir;
  auto db = OpenDb(dir.File("db"));
  const Mesh mesh = GenerateShape("chair", 3).value();
  const MeshId id = db->Insert(mesh, {.name = "c"}).value();
  const StoredDescriptors s = db->GetDescriptors(id).value();
  EXPECT_EQ(s.positions.rows(), 16);
  EXPECT_EQ(s.scales, (std::vector<double>{0.5, 1.0, 2.0}));
  ASSERT_EQ(s.hsd.size(), 3u);
  EXPECT_EQ(s.pca_generation, 0u);
  EXPECT_TRUE(s.compressed[1].empty());
  // The same computation in memory, rounded as the store rounds it.
  const ShapeDescription d = Describe(mesh, db->descriptor_config()).value();
  EXPECT_LT((s.positions - d.positions).cwiseAbs().maxCoeff(), 1e-6);
  for (std::size_t k = 0; k < 3; ++k) {
    EXPECT_EQ(s.hsd[k], RoundToHalf(d.hsd[k]));
    EXPECT_EQ(s.sd[k].cols(), 32);
    for (int c = 0; c < 32; ++c) EXPECT_EQ(s.sd[k].col(c), s.hsd[k].col(c * 16));
  }
  const GlobalDescriptors g = DescribeGlobal(mesh).value();
  EXPECT_LT((s.ghsd - g.ghsd).norm(), 1e-6);
  EXPECT_LT((s.d2 - g.d2).norm(), 1e-6);
  EXPECT_NEAR(s.mean_distance, d.mean_distance, 1e-12);
  // The same geometry always gets the same samples.
  const MeshId twin = db->Insert(mesh, {.name = "twin"}).value();
  EXPECT_EQ(db->GetDescriptors(twin).value().positions, s.positions);
  std::vector<StorageItem> storage = db->MeshStorage(id).value();
  std::uint64_t raw = 0;
  for (const StorageItem& item : storage) raw += item.what == "raw-hsd" ? item.bytes : 0;
  EXPECT_GT(raw, 3u * 16 * 512 * 2);  // float16 raw HSD at 3 scales
  EXPECT_OK(db->Check());
}

TEST(DatabaseDescriptorsTest, BuildFitsBasesAndCompressesEveryMesh) {
  testing::TempDir dir;
  auto db = OpenDb(dir.File("db"));
  InsertSome(*db, 10);
  Result<BuildReport> r = db->Build();
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->pca_generation, 1u);
  EXPECT_EQ(r->meshes_compressed, 10u);
  const PcaInfo info = db->GetPcaInfo().value();
  EXPECT_TRUE(info.complete);
  ASSERT_EQ(info.bases.size(), 9u);
  for (const PcaBasisInfo& b : info.bases) {
    // SD and HSD ~10% of their dimensions; FSD as many as HSD (CompressedDimension).
    const int want = b.type == DescriptorType::kSd ? 3 : 51;
    EXPECT_EQ(b.output_dim, want) << DescriptorTypeName(b.type);
    EXPECT_GT(b.explained_variance, 0.5);
    EXPECT_LE(b.explained_variance, 1.0 + 1e-4);
  }
  for (const MeshInfo& m : db->List().value()) {
    const StoredDescriptors s = db->GetDescriptors(m.id).value();
    EXPECT_EQ(s.pca_generation, 1u);
    for (int t = 0; t < 3; ++t) ASSERT_EQ(s.compressed[t].size(), 3u);
    EXPECT_EQ(s.compressed[1][0].rows(), 16);
    EXPECT_EQ(s.compressed[1][0].cols(), 51);
  }
  EXPECT_OK(db->Check());
}

TEST(DatabaseDescriptorsTest, InsertAfterBuildCompressesExactlyAsTheBuildWould) {
  testing::TempDir dir;
  const std::string path = dir.File("db");
  {
    auto db = OpenDb(path);
    InsertSome(*db, 8);
    ASSERT_TRUE(db->Build().ok());
    InsertSome(*db, 2, 100);
  }
  auto db = OpenDb(path);  // bases reloaded from the store
  const MeshId late = db->FindByName("m101").value();
  const StoredDescriptors s = db->GetDescriptors(late).value();
  ASSERT_EQ(s.pca_generation, 1u);
  // Recompress from the stored raw HSD with the stored basis: identical coordinates.
  db.reset();
  {
    auto raw = storage::Store::Open(path, {}).value();
    for (std::uint8_t k = 0; k < 3; ++k) {
      const auto rec = raw->Get(nullptr, storage::Family::kModels, storage::PcaKey(DescriptorType::kHsd, k)).value();
      ASSERT_TRUE(rec.has_value());
      const storage::PcaRecord basis = storage::DecodePca(*rec).value();
      const storage::DescriptorBlock hsd =
          raw->ReadDescriptor(nullptr, storage::DescriptorKind::kRawHsd, k, late).value();
      const storage::DescriptorBlock stored =
          raw->ReadDescriptor(nullptr, storage::DescriptorKind::kPcaHsd, k, late).value();
      EXPECT_EQ(stored.values, basis.model.Project(hsd.values)) << "scale " << int(k);
    }
  }
  db = OpenDb(path);
  // A forced rebuild gives a new generation and still a consistent store.
  BuildOptions refit;
  refit.refit = true;
  EXPECT_EQ(db->Build(refit).value().pca_generation, 2u);
  EXPECT_OK(db->Check());
}

// A mesh is compressed while it is prepared, outside the writer lock; when the bases change
// before it is committed (a refit in between), the commit compresses it again with the new
// ones, so its stored coordinates are what the new bases give.
TEST(DatabaseDescriptorsTest, AMeshPreparedBeforeARefitIsCompressedWithTheNewBases) {
  testing::TempDir dir;
  auto db = OpenDb(dir.File("db"));
  InsertSome(*db, 8);
  ASSERT_TRUE(db->Build().ok());
  auto* impl = dynamic_cast<DatabaseImpl*>(db.get());
  ASSERT_NE(impl, nullptr);
  const std::string cls = ProceduralClasses().front();
  Result<PreparedMesh> p =
      DatabaseTestPeer::Prepare(*impl, GenerateShape(cls, 77).value(), {.name = "late", .class_name = cls, .create_class = true});
  ASSERT_TRUE(p.ok()) << p.status().ToString();
  EXPECT_EQ(p->compressed_generation, std::optional<std::uint64_t>(1));
  EXPECT_FALSE(p->compressed.empty());
  BuildOptions refit;
  refit.refit = true;
  ASSERT_EQ(db->Build(refit).value().pca_generation, 2u);
  std::vector<PreparedMesh> one;
  one.push_back(std::move(p).value());
  const Result<std::vector<MeshId>> ids = DatabaseTestPeer::CommitMeshes(*impl, std::move(one));
  ASSERT_TRUE(ids.ok()) << ids.status().ToString();
  const StoredDescriptors s = db->GetDescriptors(ids->front()).value();
  EXPECT_EQ(s.pca_generation, 2u);
  EXPECT_OK(db->Check());
  db.reset();
  auto raw = storage::Store::Open(dir.File("db"), {}).value();
  for (std::uint8_t k = 0; k < 3; ++k) {
    const auto rec = raw->Get(nullptr, storage::Family::kModels, storage::PcaKey(DescriptorType::kHsd, k)).value();
    ASSERT_TRUE(rec.has_value());
    const storage::PcaRecord basis = storage::DecodePca(*rec).value();
    ASSERT_EQ(basis.generation, 2u);
    const storage::DescriptorBlock hsd =
        raw->ReadDescriptor(nullptr, storage::DescriptorKind::kRawHsd, k, ids->front()).value();
    const storage::DescriptorBlock stored =
        raw->ReadDescriptor(nullptr, storage::DescriptorKind::kPcaHsd, k, ids->front()).value();
    EXPECT_EQ(stored.values, basis.model.Project(hsd.values)) << "scale " << int(k);
  }
}

TEST(DatabaseDescriptorsTest, InterruptedBuildResumesAndTheStoreStaysConsistent) {
  testing::TempDir dir;
  const std::string path = dir.File("db");
  auto db = OpenDb(path);
  InsertSome(*db, 12);
  BuildOptions stop;
  stop.progress = [](std::uint64_t done, std::uint64_t) { return done < 4; };
  EXPECT_TRUE(db->Build(stop).status().IsCancelled());
  const PcaInfo half = db->GetPcaInfo().value();
  EXPECT_FALSE(half.complete);
  EXPECT_EQ(half.generation, 1u);
  EXPECT_OK(db->Check());  // an unfinished build is a state, not damage
  EXPECT_EQ(db->GetDescriptors(1).value().pca_generation, 0u);
  // Inserts meanwhile get no compressed descriptors; the resumed build covers them too.
  InsertSome(*db, 1, 50);
  db.reset();
  db = OpenDb(path);
  Result<BuildReport> r = db->Build();
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_TRUE(r->resumed);
  EXPECT_EQ(r->pca_generation, 1u);
  EXPECT_LT(r->meshes_compressed, 13u);
  EXPECT_GE(r->meshes_compressed, 9u);
  EXPECT_TRUE(db->GetPcaInfo().value().complete);
  EXPECT_EQ(db->GetDescriptors(db->FindByName("m50").value()).value().pca_generation, 1u);
  EXPECT_OK(db->Check());
}

TEST(DatabaseDescriptorsTest, RemoveDeletesEveryDescriptorRecord) {
  testing::TempDir dir;
  const std::string path = dir.File("db");
  {
    auto db = OpenDb(path);
    InsertSome(*db, 4);
    ASSERT_TRUE(db->Build().ok());
    ASSERT_OK(db->Remove(2));
    EXPECT_TRUE(db->GetDescriptors(2).status().IsNotFound());
    EXPECT_TRUE(db->MeshStorage(2).status().IsNotFound());
    EXPECT_OK(db->Check());
  }
  const testing::StoreDump dump = testing::DumpStore(path);
  for (const char* family : {"samples", "descriptors"}) {
    for (const auto& [key, value] : dump.at(family)) {
      EXPECT_NE(key.substr(key.size() - 8), storage::MeshKey(2)) << family;
    }
  }
}

TEST(DatabaseDescriptorsTest, TheConfigurationIsFixedAtCreation) {
  testing::TempDir dir;
  const std::string path = dir.File("db");
  { auto db = OpenDb(path); }
  Options other;
  other.descriptors.emplace();
  other.descriptors->points = 64;
  other.descriptors->scales = {1.0};
  // Other descriptor options for an existing database are refused, never silently replaced.
  const Status refused = Database::Open(path, other).status();
  EXPECT_TRUE(refused.IsInvalidArgument()) << refused.ToString();
  EXPECT_NE(refused.message().find("points"), std::string::npos) << refused.ToString();
  // Its own (or none) open it.
  EXPECT_EQ(Database::Open(path, testing::FastOptions()).value()->descriptor_config().points, 16);
  auto db = Database::Open(path).value();
  EXPECT_EQ(db->descriptor_config().points, 16);
  EXPECT_EQ(db->descriptor_config().scales.size(), 3u);
  Options bad;
  bad.descriptors.emplace();
  bad.descriptors->points = 3;
  EXPECT_TRUE(Database::Open(dir.File("new"), bad).status().IsInvalidArgument());
}

TEST(DatabaseDescriptorsTest, CheckFindsMissingAndStaleDescriptors) {
  testing::TempDir dir;
  const std::string path = dir.File("db");
  {
    auto db = OpenDb(path);
    InsertSome(*db, 3);
    ASSERT_TRUE(db->Build().ok());
  }
  {
    auto raw = storage::Store::Open(path, {}).value();
    storage::Store::Batch b;
    b.DeleteDescriptor(storage::DescriptorKind::kRawHsd, 2, 1);
    storage::DescriptorBlock stale = raw->ReadDescriptor(nullptr, storage::DescriptorKind::kPcaSd, 0, 2).value();
    stale.pca_generation = 7;
    b.PutDescriptor(storage::DescriptorKind::kPcaSd, 0, 2, stale);
    b.Delete(storage::Family::kSamples, storage::MeshKey(3));
    ASSERT_OK(raw->Write(b, true));
  }
  auto db = OpenDb(path);
  CheckReport report;
  EXPECT_TRUE(db->Check(&report).IsCorruption());
  std::string all;
  for (const std::string& p : report.problems) all += p + "\n";
  EXPECT_NE(all.find("meshes[1]: raw HSD at scale index 2 is missing"), std::string::npos) << all;
  EXPECT_NE(all.find("compressed with generation 7, the current is 1"), std::string::npos) << all;
  EXPECT_NE(all.find("meshes[3]: samples are missing"), std::string::npos) << all;
}

}  // namespace
}  // namespace shapedb
