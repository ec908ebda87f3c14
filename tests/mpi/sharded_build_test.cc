// The sharded database against one database of the same meshes (issue 22): shapedb-mpi under
// mpirun with 2 and 3 ranks imports and builds, and the union of the shards must equal the
// single database record for record: every mesh's records (its own, descriptors, lists, scores,
// RTDs, selections, R-lists) on exactly the shard its id maps to and bit for bit equal, every
// replicated record (classes, PCA bases, likelihood models, distinction state) equal on every
// shard; only timestamps, timings and the id counter may differ.
#include <gtest/gtest.h>

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <iostream>
#include <cstdlib>
#include <thread>
#include <filesystem>
#include <map>
#include <random>
#include <string>

#include <nlohmann/json.hpp>

#include "mpi/shards.h"
#include "shapedb/generator.h"
#include "storage/codec.h"
#include "storage/descriptor_codec.h"
#include "storage/distinction_codec.h"
#include "tests/store_dump.h"
#include "tests/test_util.h"

// After Eigen (through the headers above): httplib includes <resolv.h>, whose _res macro breaks
// Eigen's headers.
#include <httplib.h>

namespace shapedb {
namespace {

using testing::DumpStore;
using testing::StoreDump;
using testing::TempDir;

// Runs shapedb-mpi on `ranks` ranks; returns its exit status and puts its output in *out.
int RunMpi(int ranks, const std::string& args, std::string* out = nullptr) {
  const std::string log = std::filesystem::temp_directory_path() /
                          ("shapedb-mpi-test-" + std::to_string(::getpid()) + ".log");
  const std::string cmd = std::string("OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_rmaps_base_oversubscribe=1 ") +
                          SHAPEDB_MPIEXEC + " --oversubscribe -np " + std::to_string(ranks) + " " +
                          SHAPEDB_MPI_CLI_PATH + " " + args + " > " + log + " 2>&1";
  const int status = std::system(cmd.c_str());
  std::string text = testing::ReadFile(log);
  std::filesystem::remove(log);
  if (out != nullptr) *out = text;
  if (status != 0) std::cerr << cmd << "\n" << text;
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

// The families whose records belong to one mesh (on its shard alone), and those every shard
// holds alike.
bool PerMesh(const std::string& family) {
  return family != "meta" && family != "classes" && family != "models";
}

// A record with what may differ between two builds of the same meshes (timestamps, timings,
// the id counter, a shard's own creation) cleared.
std::string Normalized(const std::string& family, const std::string& key, const std::string& value) {
  if (family == "meta") {
    Result<storage::DatabaseMeta> m = storage::DecodeMeta(value);
    if (!m.ok()) return value;
    m->next_mesh_id = 0;
    m->created_unix_ms = 0;
    return storage::EncodeMeta(*m);
  }
  if (family == "meshes") {
    Result<MeshInfo> m = storage::DecodeMesh(value);
    if (!m.ok()) return value;
    m->inserted_unix_ms = 0;
    return storage::EncodeMesh(*m);
  }
  if (family == "models" && key == storage::kPcaStateKey) {
    Result<storage::PcaState> s = storage::DecodePcaState(value);
    if (!s.ok()) return value;
    s->started_unix_ms = s->completed_unix_ms = 0;
    return storage::EncodePcaState(*s);
  }
  if (family == "models" && key == storage::kDistinctionStateKey) {
    Result<storage::DistinctionState> s = storage::DecodeDistinctionState(value);
    if (!s.ok()) return value;
    s->built_unix_ms = 0;
    s->seconds = 0;
    return storage::EncodeDistinctionState(*s);
  }
  return value;
}

// Every difference between the single database and the shards, as readable lines (at most a
// few per family).
std::vector<std::string> Differences(const StoreDump& single, const std::vector<StoreDump>& shards) {
  std::vector<std::string> out;
  for (const auto& [family, records] : single) {
    int reported = 0;
    const auto problem = [&](const std::string& what) {
      if (reported++ < 5) out.push_back(family + ": " + what);
    };
    if (PerMesh(family)) {
      std::map<std::string, std::pair<std::string, std::size_t>> united;  // key -> value, shard
      for (std::size_t s = 0; s < shards.size(); ++s) {
        for (const auto& [k, v] : shards[s].at(family)) {
          if (!united.emplace(k, std::make_pair(v, s)).second) problem("a key is on two shards");
        }
      }
      for (const auto& [k, v] : records) {
        const auto it = united.find(k);
        if (it == united.end()) {
          problem("a record of the single database is on no shard");
        } else if (Normalized(family, k, it->second.first) != Normalized(family, k, v)) {
          problem("a record on shard " + std::to_string(it->second.second) + " differs");
        }
      }
      if (united.size() != records.size()) {
        problem(std::to_string(united.size()) + " records on the shards, " + std::to_string(records.size()) +
                " in the single database");
      }
      continue;
    }
    for (std::size_t s = 0; s < shards.size(); ++s) {
      const auto& theirs = shards[s].at(family);
      if (theirs.size() != records.size()) problem("shard " + std::to_string(s) + " holds another number of records");
      for (const auto& [k, v] : records) {
        const auto it = theirs.find(k);
        if (it == theirs.end()) {
          problem("shard " + std::to_string(s) + " lacks a record");
        } else if (Normalized(family, k, it->second) != Normalized(family, k, v)) {
          problem("shard " + std::to_string(s) + " differs at key " + k);
        }
      }
    }
  }
  return out;
}

struct Collection {
  std::string cla, models;
};

// The build options of both sides of a comparison, and shapedb-mpi build's flag for them.
// The tests build on HSD unless they say otherwise: its distinction takes about a quarter of
// FSD's (the default's) time, and the sharded path is the same for both (the state's type
// names the compressed descriptors); TwoShardsEqualOneDatabaseOnFsd covers FSD.
BuildOptions BuildOn(DescriptorType d) {
  BuildOptions o;
  o.descriptor = d;
  return o;
}
std::string BuildFlag(DescriptorType d) { return std::string(" build --descriptor ") + DescriptorTypeName(d); }

// The same meshes into one database (built by the library) and into a sharded one of `ranks`
// shards (by shapedb-mpi), distinction on `descriptor`; then the comparison.
void ExpectShardsEqualSingle(const Collection& c, int ranks, std::size_t expected_meshes,
                             DescriptorType descriptor = DescriptorType::kHsd) {
  TempDir tmp;
  const std::string single = tmp.File("single.db"), sharded = tmp.File("sharded");
  {
    Result<std::unique_ptr<Database>> db = Database::Open(single);
    ASSERT_TRUE(db.ok()) << db.status().ToString();
    Result<ImportReport> imported = (*db)->ImportCollection(c.cla, c.models, ImportOptions());
    ASSERT_TRUE(imported.ok()) << imported.status().ToString();
    ASSERT_EQ(imported->inserted, expected_meshes);
    ASSERT_TRUE(imported->failures.empty());
    Result<BuildReport> built = (*db)->Build(BuildOn(descriptor));
    ASSERT_TRUE(built.ok()) << built.status().ToString();
    ASSERT_EQ(built->descriptor, descriptor);
  }
  ASSERT_EQ(RunMpi(ranks, "--shards " + sharded + " init"), 0);
  std::string out;
  ASSERT_EQ(RunMpi(ranks, "--shards " + sharded + " --json import " + c.cla + " " + c.models, &out), 0);
  EXPECT_NE(out.find("\"inserted\":" + std::to_string(expected_meshes)), std::string::npos) << out;
  ASSERT_EQ(RunMpi(ranks, "--shards " + sharded + " --json" + BuildFlag(descriptor), &out), 0);
  EXPECT_NE(out.find("\"meshes\":" + std::to_string(expected_meshes)), std::string::npos) << out;
  EXPECT_EQ(RunMpi(ranks, "--shards " + sharded + " --json check --deep", &out), 0) << out.substr(0, 2000);
  EXPECT_NE(out.find("\"deep_recomputed\":true"), std::string::npos) << out.substr(0, 2000);
  EXPECT_NE(out.find("\"ok\":true"), std::string::npos) << out.substr(0, 2000);

  // Sharded queries by id equal the single database's, for every mesh: exhaustive, and with the
  // candidate stage choosing a fifth of the targets (its index probes 8 of its groups).
  const auto compare = [&](const std::string& flags, const QueryOptions& o, const nlohmann::json& got,
                           const QueryResult& want, const std::string& what) {
    ASSERT_EQ(got["matches"].size(), want.matches.size()) << flags << " " << what;
    EXPECT_EQ(got["targets"].get<std::uint64_t>(), want.targets) << flags << " " << what;
    EXPECT_EQ(got["candidates"].get<std::uint64_t>(), want.candidates) << flags << " " << what;
    if (!o.exhaustive) {
      EXPECT_LT(want.candidates, want.targets) << "the candidate stage ran";
    }
    for (std::size_t i = 0; i < want.matches.size(); ++i) {
      EXPECT_EQ(got["matches"][i]["id"].get<MeshId>(), want.matches[i].id) << flags << " " << what << " rank " << i;
      EXPECT_EQ(got["matches"][i]["cost"].get<double>(), want.matches[i].cost) << flags << " " << what << " rank " << i;
      EXPECT_EQ(got["matches"][i]["matched"].get<int>(), want.matches[i].matched) << flags << " " << what;
    }
  };
  const int candidates = std::max<int>(2, static_cast<int>(expected_meshes / 5));
  for (const bool exhaustive : {true, false}) {
    QueryOptions o;
    o.exhaustive = exhaustive;
    o.top = 12;
    if (!exhaustive) o.candidates = candidates;
    const std::string flags = exhaustive ? " --exhaustive" : " --candidates " + std::to_string(candidates);
    Result<std::unique_ptr<Database>> db = Database::Open(single);
    ASSERT_TRUE(db.ok());
    Result<std::vector<MeshInfo>> meshes = (*db)->List();
    ASSERT_TRUE(meshes.ok());
    std::string ids;
    for (const MeshInfo& m : *meshes) ids += " --id " + std::to_string(m.id);
    ASSERT_EQ(RunMpi(ranks, "--shards " + sharded + " --json query -n 12" + flags + ids, &out), 0);
    const nlohmann::json all = nlohmann::json::parse(out.substr(0, out.find('\n')), nullptr, false);
    ASSERT_TRUE(all.is_array()) << out.substr(0, 2000);
    ASSERT_EQ(all.size(), meshes->size());
    for (std::size_t q = 0; q < meshes->size(); ++q) {
      Result<QueryResult> want = (*db)->QueryById((*meshes)[q].id, o);
      ASSERT_TRUE(want.ok()) << want.status().ToString();
      compare(flags, o, all[q], *want, "query " + std::to_string((*meshes)[q].id));
    }

    // A query from a file equals the single database's too (its RTDs measured over every shard).
    ProceduralOptions po;
    po.models_per_class = 1;
    po.seed = 9;
    po.first_id = 5000;
    if (!std::filesystem::exists(tmp.File("query"))) {
      ASSERT_TRUE(WriteProceduralSet(tmp.File("query"), po).ok());
    }
    const std::string file = tmp.File("query") + "/db/50/m5000/m5000.off";
    Result<QueryResult> want = (*db)->QueryFile(file, o);
    ASSERT_TRUE(want.ok()) << want.status().ToString();
    ASSERT_EQ(RunMpi(ranks, "--shards " + sharded + " --json query -n 12" + flags + " " + file, &out), 0);
    const nlohmann::json got = nlohmann::json::parse(out.substr(0, out.find('\n')), nullptr, false);
    ASSERT_TRUE(got.is_array() && got.size() == 1) << out.substr(0, 2000);
    compare(flags, o, got[0], *want, file);
  }

  const StoreDump one = DumpStore(single);
  std::vector<StoreDump> shards;
  for (int r = 0; r < ranks; ++r) shards.push_back(DumpStore(mpi::ShardPath(sharded, static_cast<std::uint32_t>(r))));
  // Not vacuous: the single database holds lists, and every shard holds some of them.
  ASSERT_FALSE(one.at("reverse").empty());
  ASSERT_FALSE(one.at("distinction").empty());
  for (const StoreDump& s : shards) EXPECT_FALSE(s.at("reverse").empty());
  const std::vector<std::string> diff = Differences(one, shards);
  EXPECT_TRUE(diff.empty()) << ::testing::PrintToString(diff);
}

Collection Procedural(const TempDir& tmp, int per_class) {
  ProceduralOptions o;
  o.models_per_class = per_class;
  const std::string dir = tmp.File("models");
  Result<Classification> cla = WriteProceduralSet(dir, o);
  EXPECT_TRUE(cla.ok()) << cla.status().ToString();
  return {dir + "/procedural.cla", dir};
}

std::size_t ModelCount(const std::string& cla_path) {
  Result<Classification> cla = ReadClassificationFile(cla_path);
  std::size_t n = 0;
  if (cla.ok()) {
    for (const ClassNode& c : cla->classes) n += c.models.size();
  }
  return n;
}

TEST(ShardManifestTest, RoundTripsAndRefusesWhatItDoesNotKnow) {
  TempDir tmp;
  const std::string dir = tmp.path().string();
  EXPECT_TRUE(mpi::ReadManifest(dir).status().IsNotFound());
  mpi::ShardManifest m;
  m.shards = 3;
  m.next_id = 42;
  m.generation = 7;
  m.built = true;
  ASSERT_TRUE(mpi::WriteManifest(dir, m).ok());
  Result<mpi::ShardManifest> back = mpi::ReadManifest(dir);
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  EXPECT_EQ(back->shards, 3u);
  EXPECT_EQ(back->next_id, 42u);
  EXPECT_EQ(back->generation, 7u);
  EXPECT_TRUE(back->built);
  EXPECT_EQ(mpi::OwnerOf(42, 3), 0u);
  EXPECT_EQ(mpi::OwnerOf(43, 3), 1u);
  const std::string good = testing::ReadFile(mpi::ManifestPath(dir));
  const auto refused = [&](std::string text, const std::string& why) {
    testing::WriteFile(mpi::ManifestPath(dir), text);
    const Status s = mpi::ReadManifest(dir).status();
    EXPECT_TRUE(s.IsCorruption()) << why << ": " << s.ToString();
  };
  const auto replaced = [&](const std::string& from, const std::string& to) {
    std::string t = good;
    const std::size_t at = t.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    if (at != std::string::npos) t.replace(at, from.size(), to);
    return t;
  };
  refused("{", "not JSON");
  refused(replaced("\"version\": 1", "\"version\": 2"), "a newer version");
  refused(replaced("id-mod-shards", "by-name"), "an unknown rule");
  refused(replaced("shapedb-shards", "something-else"), "another format");
  refused(replaced("\"shards\": 3", "\"shards\": 0"), "no shards");
  refused(replaced("\"next_id\": 42", "\"next_id\": \"x\""), "a field of the wrong type");
}

TEST(ShardedBuildTest, TwoShardsEqualOneDatabaseOnAProceduralSet) {
  TempDir data;
  const Collection c = Procedural(data, 2);
  ExpectShardsEqualSingle(c, 2, ModelCount(c.cla));
}

TEST(ShardedBuildTest, TwoShardsEqualOneDatabaseOnFsd) {
  TempDir data;
  const Collection c = Procedural(data, 1);
  ExpectShardsEqualSingle(c, 2, ModelCount(c.cla), DescriptorType::kFsd);
}

TEST(ShardedBuildTest, ThreeShardsEqualOneDatabaseOnAProceduralSet) {
  TempDir data;
  const Collection c = Procedural(data, 2);
  ExpectShardsEqualSingle(c, 3, ModelCount(c.cla));
}

TEST(ShardedBuildTest, TwoShardsEqualOneDatabaseOnTheMiniPsbSet) {
  const std::string mini = std::string(SHAPEDB_PSB_DIR) + "/mini";
  if (!std::filesystem::exists(mini + "/mini.cla")) GTEST_SKIP() << "no PSB mini set at " << mini;
  ExpectShardsEqualSingle({mini + "/mini.cla", mini}, 2, 72);
}

TEST(ShardedBuildTest, ARunWithAnotherNumberOfRanksIsRefusedAndChangesNothing) {
  TempDir tmp;
  const Collection c = Procedural(tmp, 1);
  const std::string sharded = tmp.File("sharded");
  ASSERT_EQ(RunMpi(2, "--shards " + sharded + " init"), 0);
  const StoreDump before = DumpStore(mpi::ShardPath(sharded, 0));
  std::string out;
  EXPECT_EQ(RunMpi(3, "--shards " + sharded + " import " + c.cla + " " + c.models, &out), 1);
  EXPECT_NE(out.find("mpirun -np 2"), std::string::npos) << out;
  EXPECT_EQ(DumpStore(mpi::ShardPath(sharded, 0)), before);
  EXPECT_FALSE(std::filesystem::exists(mpi::ShardPath(sharded, 2)));
  // init refuses a folder that holds a sharded database.
  EXPECT_EQ(RunMpi(2, "--shards " + sharded + " init", &out), 1);
  EXPECT_NE(out.find("already holds"), std::string::npos) << out;
}

TEST(ShardedBuildTest, CheckFindsAMeshOnTheWrongShard) {
  TempDir tmp;
  const Collection c = Procedural(tmp, 1);
  const std::string sharded = tmp.File("sharded");
  ASSERT_EQ(RunMpi(2, "--shards " + sharded + " init"), 0);
  ASSERT_EQ(RunMpi(2, "--shards " + sharded + " import " + c.cla + " " + c.models), 0);
  // A mesh inserted into shard 0 behind the manifest's back gets the shard's next id, which is
  // odd (shard 0 holds even ids only after its last, even one).
  {
    Result<std::unique_ptr<Database>> shard0 = Database::Open(mpi::ShardPath(sharded, 0));
    ASSERT_TRUE(shard0.ok());
    Result<std::vector<MeshInfo>> meshes = (*shard0)->List();
    ASSERT_TRUE(meshes.ok() && !meshes->empty());
    Result<Mesh> g = (*shard0)->GetGeometry(meshes->front().id);
    ASSERT_TRUE(g.ok());
    InsertOptions o;
    o.name = "stray";
    ASSERT_TRUE((*shard0)->Insert(*g, o).ok());
  }
  std::string out;
  EXPECT_EQ(RunMpi(2, "--shards " + sharded + " --json check", &out), 1);
  EXPECT_NE(out.find("maps to shard 1"), std::string::npos) << out;
}

// Inserts and removes through the sharded path leave the shards equal to one database that
// took the same writes through its own maintained path (which its tests hold equal to a
// rebuild), record for record; a rank killed right after preparing or right after the commit
// point leaves, after recovery, none or all of the write.
class ShardedMaintenanceTest : public ::testing::Test {
 protected:
  // One built pair (single and sharded databases of the same collection) for the suite; each
  // test works on copies of it.
  static void SetUpTestSuite() {
    suite_ = new TempDir;
    const Collection c = Procedural(*suite_, 2);
    ProceduralOptions o;
    o.models_per_class = 1;
    o.seed = 7;
    o.first_id = 1000;
    const std::string extra = suite_->File("extra");
    suite_extra_ = extra;
    Result<Classification> cla = WriteProceduralSet(extra, o);
    ASSERT_TRUE(cla.ok()) << cla.status().ToString();
    for (const ClassNode& n : cla->classes) {
      for (const std::string& m : n.models) {
        suite_files_.push_back(extra + "/db/" + std::to_string(std::stoll(m) / 100) + "/m" + m + "/m" + m + ".off");
      }
    }
    Result<std::unique_ptr<Database>> db = Database::Open(suite_->File("single.db"));
    ASSERT_TRUE(db.ok());
    ASSERT_TRUE((*db)->ImportCollection(c.cla, c.models, ImportOptions()).ok());
    ASSERT_TRUE((*db)->Build(BuildOn(DescriptorType::kHsd)).ok());
    Result<std::vector<ClassInfo>> classes = (*db)->Classes();
    ASSERT_TRUE(classes.ok());
    for (const ClassInfo& ci : *classes) suite_classes_.push_back(ci.name);
    const std::string sharded = suite_->File("sharded");
    ASSERT_EQ(RunMpi(2, "--shards " + sharded + " init"), 0);
    ASSERT_EQ(RunMpi(2, "--shards " + sharded + " import " + c.cla + " " + c.models), 0);
    ASSERT_EQ(RunMpi(2, "--shards " + sharded + BuildFlag(DescriptorType::kHsd)), 0);
  }
  static void TearDownTestSuite() {
    delete suite_;
    suite_ = nullptr;
  }

  void SetUp() override {
    ASSERT_NE(suite_, nullptr);
    files_ = suite_files_;
    extra_dir_ = suite_extra_;
    extra_cla_ = suite_extra_ + "/procedural.cla";
    classes_ = suite_classes_;
    ASSERT_FALSE(classes_.empty());
    single_ = tmp_.File("single.db");
    sharded_ = tmp_.File("sharded");
    std::filesystem::copy(suite_->File("single.db"), single_, std::filesystem::copy_options::recursive);
    std::filesystem::copy(suite_->File("sharded"), sharded_, std::filesystem::copy_options::recursive);
  }

  void ExpectEqual(const std::string& when) {
    std::string out;
    EXPECT_EQ(RunMpi(2, "--shards " + sharded_ + " --json check --deep", &out), 0) << when << ": " << out.substr(0, 2000);
    std::vector<StoreDump> shards;
    for (int r = 0; r < 2; ++r) shards.push_back(DumpStore(mpi::ShardPath(sharded_, static_cast<std::uint32_t>(r))));
    const std::vector<std::string> diff = Differences(DumpStore(single_), shards);
    EXPECT_TRUE(diff.empty()) << when << ": " << ::testing::PrintToString(diff);
  }

  // The same insert on both sides (the single database first); the mesh's id.
  MeshId InsertBoth(const std::string& file, const std::string& class_name) {
    MeshId id = 0;
    {
      Result<std::unique_ptr<Database>> db = Database::Open(single_);
      EXPECT_TRUE(db.ok());
      InsertOptions o;
      o.class_name = class_name;
      Result<MeshId> got = (*db)->InsertFile(file, o);
      EXPECT_TRUE(got.ok()) << got.status().ToString();
      id = got.ok() ? *got : 0;
    }
    std::string out;
    EXPECT_EQ(RunMpi(2, "--shards " + sharded_ + " --json insert " + file +
                            (class_name.empty() ? std::string() : " --class " + class_name), &out), 0)
        << out;
    EXPECT_NE(out.find("\"inserted\":" + std::to_string(id)), std::string::npos) << out;
    return id;
  }

  void RemoveBoth(MeshId id) {
    {
      Result<std::unique_ptr<Database>> db = Database::Open(single_);
      ASSERT_TRUE(db.ok());
      ASSERT_TRUE((*db)->Remove(id, WriteOptions()).ok());
    }
    std::string out;
    EXPECT_EQ(RunMpi(2, "--shards " + sharded_ + " --json remove " + std::to_string(id), &out), 0) << out;
  }

  static TempDir* suite_;
  static std::vector<std::string> suite_files_, suite_classes_;
  static std::string suite_extra_;
  TempDir tmp_;
  std::string single_, sharded_, extra_dir_, extra_cla_;
  std::vector<std::string> files_, classes_;
};

TempDir* ShardedMaintenanceTest::suite_ = nullptr;
std::vector<std::string> ShardedMaintenanceTest::suite_files_, ShardedMaintenanceTest::suite_classes_;
std::string ShardedMaintenanceTest::suite_extra_;

TEST_F(ShardedMaintenanceTest, RandomInsertsAndRemovesKeepTheShardsEqualToOneDatabase) {
  std::mt19937 rng(20261220);
  std::vector<MeshId> ids;
  {
    Result<std::unique_ptr<Database>> db = Database::Open(single_);
    ASSERT_TRUE(db.ok());
    Result<std::vector<MeshInfo>> meshes = (*db)->List();
    ASSERT_TRUE(meshes.ok());
    for (const MeshInfo& m : *meshes) ids.push_back(m.id);
  }
  std::size_t next_file = 0;
  for (int step = 0; step < 6; ++step) {
    const bool insert = step % 2 == 0 && next_file < files_.size();
    if (insert) {
      // Classified mostly; one unclassified.
      const std::string cls = step == 4 ? std::string() : classes_[rng() % classes_.size()];
      ids.push_back(InsertBoth(files_[next_file++], cls));
    } else {
      const std::size_t pick = rng() % ids.size();
      RemoveBoth(ids[pick]);
      ids.erase(ids.begin() + static_cast<std::ptrdiff_t>(pick));
    }
    ExpectEqual("after step " + std::to_string(step));
    if (HasFailure()) return;
  }
}

// Class changes through the sharded path (into another class, out of every class, back into
// one) keep every shard equal to one database that made the same changes; a change into the
// class a mesh has already changes nothing, an unknown class is refused.
TEST_F(ShardedMaintenanceTest, ClassChangesKeepTheShardsEqualToOneDatabase) {
  ASSERT_GE(classes_.size(), 2u);
  const auto set_both = [&](MeshId id, const std::string& cls) {
    {
      Result<std::unique_ptr<Database>> db = Database::Open(single_);
      ASSERT_TRUE(db.ok());
      ASSERT_TRUE((*db)->SetClass(id, cls, WriteOptions()).ok());
    }
    std::string out;
    EXPECT_EQ(RunMpi(2, "--shards " + sharded_ + " --json set-class " + std::to_string(id) + " '" + cls + "'", &out), 0)
        << out;
    EXPECT_NE(out.find("\"set_class\":" + std::to_string(id)), std::string::npos) << out;
  };
  std::string first_class;
  {
    Result<std::unique_ptr<Database>> db = Database::Open(single_);
    ASSERT_TRUE(db.ok());
    Result<MeshInfo> m = (*db)->Get(2);
    ASSERT_TRUE(m.ok());
    first_class = m->class_name;
    ASSERT_FALSE(first_class.empty());
  }
  const std::string other = classes_[0] == first_class ? classes_[1] : classes_[0];
  set_both(2, other);
  ExpectEqual("mesh 2 moved into " + other);
  set_both(3, "");
  ExpectEqual("mesh 3 unclassified");
  set_both(3, first_class);
  ExpectEqual("mesh 3 classified again");
  std::string out;
  EXPECT_EQ(RunMpi(2, "--shards " + sharded_ + " --json set-class 3 " + first_class, &out), 0) << out;
  EXPECT_NE(out.find("\"lists_changed\":0"), std::string::npos) << out;
  EXPECT_EQ(RunMpi(2, "--shards " + sharded_ + " --json set-class 3 no_such_class", &out), 1) << out;
  EXPECT_NE(out.find("no_such_class"), std::string::npos) << out;
  ExpectEqual("after the refusals");
}

// Importing into built shards maintains every shard's lists as one maintained database's import
// maintains its own; a .cla with a class the shards do not have is refused, nothing changed.
TEST_F(ShardedMaintenanceTest, ImportIntoABuiltShardedDatabaseEqualsOneDatabasesImport) {
  const std::string fresh = tmp_.File("new-class.cla");
  testing::WriteFile(fresh, "PSB 1\n1 1\n\nbrand_new 0 1\n1000\n");
  const StoreDump before = DumpStore(mpi::ShardPath(sharded_, 1));
  std::string out;
  EXPECT_EQ(RunMpi(2, "--shards " + sharded_ + " --json import " + fresh + " " + extra_dir_, &out), 1);
  EXPECT_NE(out.find("brand_new"), std::string::npos) << out;
  EXPECT_EQ(DumpStore(mpi::ShardPath(sharded_, 1)), before);

  Result<ImportReport> want = Status::Internal("not run");
  {
    Result<std::unique_ptr<Database>> db = Database::Open(single_);
    ASSERT_TRUE(db.ok());
    want = (*db)->ImportCollection(extra_cla_, extra_dir_, ImportOptions());
    ASSERT_TRUE(want.ok()) << want.status().ToString();
    ASSERT_GT(want->inserted, 3u);
  }
  ASSERT_EQ(RunMpi(2, "--shards " + sharded_ + " --json import " + extra_cla_ + " " + extra_dir_, &out), 0) << out;
  const nlohmann::json got = nlohmann::json::parse(out.substr(0, out.find('\n')), nullptr, false);
  ASSERT_TRUE(got.is_object()) << out;
  EXPECT_EQ(got["inserted"].get<std::uint64_t>(), want->inserted) << out;
  EXPECT_TRUE(got["failures"].empty()) << out;
  ExpectEqual("after importing into the built databases");
}

TEST_F(ShardedMaintenanceTest, TheDeepCheckFindsAListOutOfOrderThatThePlainCheckCannot) {
  {
    storage::StoreOptions o;
    o.create_if_missing = false;
    Result<std::unique_ptr<storage::Store>> store = storage::Store::Open(mpi::ShardPath(sharded_, 1), o);
    ASSERT_TRUE(store.ok()) << store.status().ToString();
    bool damaged = false;
    ASSERT_TRUE((*store)
                    ->ForEachRList(nullptr, 0,
                                   [&](MeshId id, std::uint32_t p, storage::RListRecord&& r) {
                                     if (damaged || r.list.size() < 2) return Status::OK();
                                     std::swap(r.list[0], r.list[1]);
                                     storage::Store::Batch b;
                                     b.PutRList(0, id, p, r);
                                     damaged = true;
                                     return (*store)->Write(b, true);
                                   })
                    .ok());
    ASSERT_TRUE(damaged);
  }
  std::string out;
  EXPECT_EQ(RunMpi(2, "--shards " + sharded_ + " --json check", &out), 0) << out.substr(0, 2000);
  EXPECT_EQ(RunMpi(2, "--shards " + sharded_ + " --json check --deep", &out), 1) << out.substr(0, 2000);
  EXPECT_NE(out.find("shard 1: deep: R-list of point"), std::string::npos) << out.substr(0, 2000);
}

// The pids of the ranks of a shapedb-mpi run on `dir` (from /proc).
std::vector<pid_t> RankPids(const std::string& dir) {
  std::vector<pid_t> out;
  for (const auto& e : std::filesystem::directory_iterator("/proc")) {
    const std::string name = e.path().filename().string();
    if (name.empty() || !std::all_of(name.begin(), name.end(), ::isdigit)) continue;
    std::string cmdline = testing::ReadFile(e.path().string() + "/cmdline");
    std::replace(cmdline.begin(), cmdline.end(), '\0', ' ');
    if (cmdline.find("shapedb-mpi ") != std::string::npos && cmdline.find("mpiexec") == std::string::npos &&
        cmdline.find(dir) != std::string::npos) {
      out.push_back(static_cast<pid_t>(std::stol(name)));
    }
  }
  return out;
}

TEST_F(ShardedMaintenanceTest, ARankKilledAtRandomMomentsOfInsertsNeverLeavesShardsThatDisagree) {
  std::mt19937 rng(7);
  int killed = 0;
  for (std::size_t trial = 0; trial < 4 && trial < files_.size(); ++trial) {
    const std::string file = files_[trial];
    const std::string cls = classes_[trial % classes_.size()];
    // The single database without and with the insert (its state before kept as a backup).
    const std::string before = tmp_.File("before-" + std::to_string(trial));
    {
      Result<std::unique_ptr<Database>> db = Database::Open(single_);
      ASSERT_TRUE(db.ok());
      ASSERT_TRUE((*db)->Backup(before).ok());
      InsertOptions o;
      o.class_name = cls;
      ASSERT_TRUE((*db)->InsertFile(file, o).ok());
    }
    const std::string cmd = std::string("OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 ") +
                            SHAPEDB_MPIEXEC + " --oversubscribe -np 2 " + SHAPEDB_MPI_CLI_PATH + " --shards " +
                            sharded_ + " insert " + file + " --class " + cls + " > /dev/null 2>&1";
    const pid_t child = ::fork();
    ASSERT_GE(child, 0);
    if (child == 0) {
      ::execl("/bin/sh", "sh", "-c", cmd.c_str(), static_cast<char*>(nullptr));
      ::_exit(127);
    }
    // Once the ranks run (bounded wait), a random moment of the insert (one to a few seconds here),
    // then one random rank.
    for (int i = 0; i < 300 && RankPids(sharded_).empty(); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(100));
    const int delay_ms = static_cast<int>(rng() % 2500);
    std::this_thread::sleep_for(std::chrono::milliseconds(delay_ms));
    const std::vector<pid_t> ranks = RankPids(sharded_);
    if (!ranks.empty() && ::kill(ranks[rng() % ranks.size()], SIGKILL) == 0) ++killed;
    int status = 0;
    ::waitpid(child, &status, 0);
    // After recovery the shards hold the database either with the insert or without it.
    Result<mpi::ShardManifest> m = mpi::ReadManifest(sharded_);
    ASSERT_TRUE(m.ok());
    Result<std::unique_ptr<Database>> single = Database::Open(single_);
    ASSERT_TRUE(single.ok());
    Result<std::vector<MeshInfo>> meshes = (*single)->List();
    ASSERT_TRUE(meshes.ok());
    const MeshId inserted = meshes->back().id;
    single->reset();
    if (m->next_id <= inserted) {
      // Not committed: the single database goes back to its state before.
      std::filesystem::remove_all(single_);
      std::filesystem::rename(before, single_);
    }
    std::cout << "trial " << trial << ": " << (ranks.empty() ? "no rank left to kill" : "a rank killed") << " after "
              << delay_ms << " ms, insert " << (m->next_id <= inserted ? "not committed" : "committed") << "\n";
    ExpectEqual("trial " + std::to_string(trial) + ", killed after " + std::to_string(delay_ms) + " ms" +
                (m->next_id <= inserted ? " (not committed)" : " (committed)"));
    if (HasFailure()) return;
  }
  // Not vacuous: some kills landed while the insert ran.
  EXPECT_GT(killed, 0);
}

TEST_F(ShardedMaintenanceTest, ServeAnswersQueriesAndTakesWritesAsOneDatabaseAndStopsWithItsToken) {
  const std::string log = tmp_.File("serve.log");
  const std::string cmd = std::string("OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 ") + SHAPEDB_MPIEXEC +
                          " --oversubscribe -np 2 " + SHAPEDB_MPI_CLI_PATH + " --shards " + sharded_ +
                          " serve --port 0 --token secret > " + log + " 2>&1";
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    ::execl("/bin/sh", "sh", "-c", cmd.c_str(), static_cast<char*>(nullptr));
    ::_exit(127);
  }
  // Bounded waits: for the address, then for every answer.
  int port = 0;
  for (int i = 0; i < 600 && port == 0; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    const std::string text = testing::ReadFile(log);
    const std::size_t at = text.find("\"listening\":\"127.0.0.1:");
    if (at != std::string::npos) port = std::atoi(text.c_str() + at + std::string("\"listening\":\"127.0.0.1:").size());
  }
  ASSERT_GT(port, 0) << testing::ReadFile(log);
  httplib::Client client("127.0.0.1", port);
  client.set_read_timeout(120, 0);
  Result<std::unique_ptr<Database>> db = Database::Open(single_);
  ASSERT_TRUE(db.ok());
  // Exhaustive, then with the candidate stage (its query string parsed as `shapedb serve`
  // parses it, on every rank).
  const auto expect_same = [&](const httplib::Result& got, const QueryResult& want, const std::string& what) {
    ASSERT_TRUE(got) << what;
    ASSERT_EQ(got->status, 200) << what << ": " << got->body;
    const nlohmann::json j = nlohmann::json::parse(got->body, nullptr, false);
    ASSERT_EQ(j["matches"].size(), want.matches.size()) << what;
    EXPECT_EQ(j["candidates"].get<std::uint64_t>(), want.candidates) << what;
    for (std::size_t i = 0; i < want.matches.size(); ++i) {
      EXPECT_EQ(j["matches"][i]["id"].get<MeshId>(), want.matches[i].id) << what << " rank " << i;
      EXPECT_EQ(j["matches"][i]["cost"].get<double>(), want.matches[i].cost) << what << " rank " << i;
    }
  };
  for (const bool exhaustive : {true, false}) {
    QueryOptions o;
    o.exhaustive = exhaustive;
    o.top = 5;
    o.candidates = exhaustive ? o.candidates : 4;
    const std::string params = exhaustive ? "&top=5&exhaustive=1" : "&top=5&candidates=4";
    for (MeshId id : {MeshId{1}, MeshId{2}, MeshId{5}}) {
      Result<QueryResult> want = (*db)->QueryById(id, o);
      ASSERT_TRUE(want.ok());
      if (!exhaustive) {
        EXPECT_EQ(want->candidates, 4u);
      }
      expect_same(client.Get("/api/query?id=" + std::to_string(id) + params), *want,
                  "id " + std::to_string(id) + params);
    }
    Result<QueryResult> want = (*db)->QueryFile(files_[0], o);
    ASSERT_TRUE(want.ok());
    expect_same(client.Post("/api/query?format=off" + params, testing::ReadFile(files_[0]), "application/octet-stream"),
                *want, "upload" + params);
  }
  const httplib::Result unknown = client.Get("/api/query?id=1&no_such_option=3");
  ASSERT_TRUE(unknown);
  EXPECT_EQ(unknown->status, 400) << unknown->body;
  // Scale weights are refused by a sharded query (its merge compares unweighted tallies), by
  // name, and the server answers on.
  const httplib::Result weighted = client.Get("/api/query?id=1&scale_weights=1,1,1");
  ASSERT_TRUE(weighted);
  EXPECT_EQ(weighted->status, 400) << weighted->body;
  EXPECT_NE(weighted->body.find("scale_weights"), std::string::npos) << weighted->body;
  const httplib::Result missing = client.Get("/api/query?id=999999");
  ASSERT_TRUE(missing);
  EXPECT_EQ(missing->status, 404) << missing->body;
  const httplib::Result refused = client.Post("/api/shutdown", "", "text/plain");
  ASSERT_TRUE(refused);
  EXPECT_EQ(refused->status, 403);
  // Writes: refused without the token (nothing changes), then an insert (multipart, as
  // `shapedb serve` takes it) and a remove, each as the single database takes them; queries
  // after them (the candidate index built again) still equal the single database's.
  const httplib::MultipartFormDataItems upload{{"mesh", testing::ReadFile(files_[0]), "chair.off", ""}};
  const httplib::Result anonymous = client.Post("/api/meshes?class=" + classes_[0], upload);
  ASSERT_TRUE(anonymous);
  EXPECT_EQ(anonymous->status, 403) << anonymous->body;
  const httplib::Headers bearer{{"Authorization", "Bearer secret"}};
  InsertOptions io;
  io.class_name = classes_[0];
  io.name = "chair";
  io.source_path = "upload:chair.off";  // what both servers record for an upload
  Result<MeshId> inserted = (*db)->InsertFile(files_[0], io);
  ASSERT_TRUE(inserted.ok()) << inserted.status().ToString();
  const httplib::Result added = client.Post("/api/meshes?class=" + classes_[0], bearer, upload);
  ASSERT_TRUE(added);
  ASSERT_EQ(added->status, 201) << added->body;
  EXPECT_EQ(nlohmann::json::parse(added->body)["inserted"].get<MeshId>(), *inserted) << added->body;
  ASSERT_TRUE((*db)->Remove(3, WriteOptions()).ok());
  const httplib::Result removed = client.Delete("/api/meshes/3", bearer);
  ASSERT_TRUE(removed);
  EXPECT_EQ(removed->status, 200) << removed->body;
  const httplib::Result gone = client.Delete("/api/meshes/3", bearer);
  ASSERT_TRUE(gone);
  EXPECT_EQ(gone->status, 404) << gone->body;
  Result<MeshInfo> two = (*db)->Get(2);
  ASSERT_TRUE(two.ok());
  const std::string into = two->class_name == classes_.back() ? classes_.front() : classes_.back();
  ASSERT_NE(into, two->class_name);
  ASSERT_TRUE((*db)->SetClass(2, into, WriteOptions()).ok());
  const httplib::Result moved = client.Put("/api/meshes/2/class?class=" + into, bearer, "", "text/plain");
  ASSERT_TRUE(moved);
  EXPECT_EQ(moved->status, 200) << moved->body;
  EXPECT_NE(nlohmann::json::parse(moved->body, nullptr, false)["lists_changed"].get<std::uint64_t>(), 0u) << moved->body;
  {
    QueryOptions o;
    o.top = 5;
    o.candidates = 4;
    for (MeshId id : {MeshId{1}, *inserted}) {
      Result<QueryResult> want = (*db)->QueryById(id, o);
      ASSERT_TRUE(want.ok());
      expect_same(client.Get("/api/query?id=" + std::to_string(id) + "&top=5&candidates=4"), *want,
                  "after the writes, id " + std::to_string(id));
    }
  }
  const httplib::Result stopped =
      client.Post("/api/shutdown", httplib::Headers{{"X-Shapedb-Token", "secret"}}, "", "text/plain");
  ASSERT_TRUE(stopped);
  EXPECT_EQ(stopped->status, 200);
  int status = -1;
  for (int i = 0; i < 600; ++i) {
    if (::waitpid(child, &status, WNOHANG) == child) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  ASSERT_TRUE(WIFEXITED(status)) << "the server did not stop";
  EXPECT_EQ(WEXITSTATUS(status), 0) << testing::ReadFile(log);
  db->reset();
  ExpectEqual("after an insert, a remove and a class change through serve");
}

TEST_F(ShardedMaintenanceTest, ARankKilledDuringAnInsertLeavesAllOrNothingOnEveryShard) {
  // Killed after preparing, before the commit point: after recovery, nothing of it.
  for (const char* rank : {"0", "1"}) {
    std::string out;
    ::setenv("SHAPEDB_MPI_KILL_AT", "prepared", 1);
    ::setenv("SHAPEDB_MPI_KILL_RANK", rank, 1);
    EXPECT_NE(RunMpi(2, "--shards " + sharded_ + " insert " + files_[0] + " --class " + classes_[0], &out), 0);
    ::unsetenv("SHAPEDB_MPI_KILL_AT");
    ExpectEqual(std::string("killed after preparing, rank ") + rank);
  }
  // Killed after the commit point: after recovery, all of it (the single database takes the
  // same insert).
  {
    Result<std::unique_ptr<Database>> db = Database::Open(single_);
    ASSERT_TRUE(db.ok());
    InsertOptions o;
    o.class_name = classes_[0];
    ASSERT_TRUE((*db)->InsertFile(files_[0], o).ok());
  }
  ::setenv("SHAPEDB_MPI_KILL_AT", "committed", 1);
  ::setenv("SHAPEDB_MPI_KILL_RANK", "1", 1);
  std::string out;
  EXPECT_NE(RunMpi(2, "--shards " + sharded_ + " insert " + files_[0] + " --class " + classes_[0], &out), 0);
  ::unsetenv("SHAPEDB_MPI_KILL_AT");
  ::unsetenv("SHAPEDB_MPI_KILL_RANK");
  ExpectEqual("killed after the commit point");
}

}  // namespace
}  // namespace shapedb
