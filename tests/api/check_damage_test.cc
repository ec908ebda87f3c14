// Check() on deliberately damaged stores: every kind of damage is reported as Corruption
// naming the family and key, and nothing crashes.
#include <gtest/gtest.h>

#include "engine/common/random.h"
#include "storage/store.h"
#include "tests/store_dump.h"
#include "tests/test_util.h"

namespace shapedb {
namespace {

using storage::Family;
using storage::MeshKey;

class CheckDamageTest : public ::testing::Test {
 protected:
  void SetUp() override {
    path_ = dir_.File("db");
    auto db = Database::Open(path_, testing::FastOptions()).value();
    for (int i = 0; i < 4; ++i) {
      ASSERT_TRUE(db->Insert(GenerateShape("car", static_cast<std::uint64_t>(i)).value(),
                             {.name = "m" + std::to_string(i), .class_name = i < 2 ? "car" : "truck", .create_class = true})
                      .ok());
    }
    ASSERT_OK(db->Check());
  }

  // Applies raw changes to the closed store, then runs Check through a fresh Database.
  Status Damage(const std::function<void(storage::Store::Batch&)>& change, CheckReport* report) {
    {
      Result<std::unique_ptr<storage::Store>> store = storage::Store::Open(path_, {});
      EXPECT_TRUE(store.ok()) << store.status().ToString();
      if (!store.ok()) return store.status();
      storage::Store::Batch b;
      change(b);
      EXPECT_OK((*store)->Write(b, true));
    }
    Result<std::unique_ptr<Database>> db = Database::Open(path_, testing::FastOptions());
    if (!db.ok()) return db.status();
    return (*db)->Check(report);
  }

  void ExpectProblem(const std::function<void(storage::Store::Batch&)>& change, const std::string& expected) {
    CheckReport report;
    const Status s = Damage(change, &report);
    EXPECT_TRUE(s.IsCorruption()) << s.ToString();
    bool found = false;
    for (const std::string& p : report.problems) found |= p.find(expected) != std::string::npos;
    EXPECT_TRUE(found) << "no problem mentions '" << expected
                       << "'; first: " << (report.problems.empty() ? "(none)" : report.problems[0]);
  }

  testing::TempDir dir_;
  std::string path_;
};

TEST_F(CheckDamageTest, GarbageMeshRecord) {
  ExpectProblem([](auto& b) { b.Put(Family::kMeshes, MeshKey(2), "garbage!"); }, "meshes[2]: Corruption");
}

TEST_F(CheckDamageTest, TruncatedGeometryRecord) {
  ExpectProblem([](auto& b) { b.Put(Family::kGeometry, MeshKey(3), std::string(24, '\x01')); }, "geometry[3]");
}

TEST_F(CheckDamageTest, OrphanedGeometryAndMissingMesh) {
  ExpectProblem([](auto& b) { b.DeleteMesh(1); }, "geometry[1]: orphaned");
}

TEST_F(CheckDamageTest, MissingGeometry) {
  ExpectProblem([](auto& b) { b.DeleteGeometry(4); }, "meshes[4]: geometry record is missing");
}

TEST_F(CheckDamageTest, NameEntryPointingNowhere) {
  ExpectProblem([](auto& b) { b.PutName("ghost", 77); }, "names['ghost']: orphaned");
}

TEST_F(CheckDamageTest, MissingNameEntry) {
  ExpectProblem([](auto& b) { b.DeleteName("m0"); }, "name entry 'm0' is missing");
}

TEST_F(CheckDamageTest, MembershipOfTheWrongClass) {
  ExpectProblem([](auto& b) { b.PutMember("truck", 1); }, "mesh's class is 'car'");
}

TEST_F(CheckDamageTest, MissingMembership) {
  ExpectProblem([](auto& b) { b.DeleteMember("car", 2); }, "membership entry of class 'car' is missing");
}

TEST_F(CheckDamageTest, ClassWithAMissingParent) {
  ExpectProblem([](auto& b) { b.PutClass({"truck", "vehicle", 1}); }, "parent 'vehicle' does not exist");
}

TEST_F(CheckDamageTest, MeshIdBeyondTheCounter) {
  ExpectProblem(
      [](auto& b) {
        MeshInfo m;
        m.id = 500;
        m.name = "future";
        b.PutMesh(m);
        b.PutName("future", 500);
        b.PutGeometry(500, Mesh{});
      },
      "meshes[500]: id is not below the next id");
}

TEST_F(CheckDamageTest, DamagedRecordsReadThroughTheApiGiveCorruptionNotACrash) {
  {
    auto store = storage::Store::Open(path_, {}).value();
    storage::Store::Batch b;
    b.Put(Family::kMeshes, MeshKey(1), std::string(64, '\xee'));
    b.Put(Family::kGeometry, MeshKey(2), std::string(64, '\x00'));
    ASSERT_OK(store->Write(b, true));
  }
  auto db = Database::Open(path_, testing::FastOptions()).value();
  EXPECT_TRUE(db->Get(1).status().IsCorruption());
  EXPECT_TRUE(db->GetGeometry(2).status().IsCorruption());
  EXPECT_TRUE(db->List().status().IsCorruption());
}

TEST_F(CheckDamageTest, RandomBitFlipsInEveryRecordNeverCrash) {
  namespace fs = std::filesystem;
  const testing::StoreDump clean = testing::DumpStore(path_);
  const std::string pristine = dir_.File("pristine");
  fs::copy(path_, pristine, fs::copy_options::recursive);
  std::vector<std::pair<std::string, std::pair<std::string, std::string>>> records;
  for (const auto& [family, entries] : clean) {
    for (const auto& kv : entries) {
      if (!kv.second.empty()) records.emplace_back(family, kv);
    }
  }
  engine::Rng rng(3);
  int corruptions = 0;
  for (int iter = 0; iter < 60; ++iter) {
    const auto& [family, kv] =
        records[static_cast<std::size_t>(rng.UniformInt(0, static_cast<std::int64_t>(records.size()) - 1))];
    std::string value = kv.second;
    for (int k = 0; k < 3; ++k) {
      value[static_cast<std::size_t>(rng.UniformInt(0, static_cast<std::int64_t>(value.size()) - 1))] ^=
          static_cast<char>(1 << rng.UniformInt(0, 7));
    }
    const auto f =
        static_cast<Family>(std::find(std::begin(storage::kFamilyNames), std::end(storage::kFamilyNames), family) -
                            std::begin(storage::kFamilyNames));
    CheckReport report;
    // Damaged meta makes Open itself fail with Corruption; any other record shows in Check.
    const Status s = Damage([&](auto& b) { b.Put(f, kv.first, value); }, &report);
    EXPECT_TRUE(s.ok() || s.IsCorruption() || s.code() == Status::Code::kNotSupported) << s.ToString();
    corruptions += s.ok() ? 0 : 1;
    fs::remove_all(path_);
    fs::copy(pristine, path_, fs::copy_options::recursive);
  }
  EXPECT_GT(corruptions, 10);
}

}  // namespace
}  // namespace shapedb
