// Model-based randomized test: random inserts, removes, reclassifications and reopens,
// compared after every step with a plain in-memory model of what the database must hold.
#include <map>

#include <gtest/gtest.h>

#include "engine/common/random.h"
#include "tests/test_util.h"

namespace shapedb {
namespace {

struct ModelMesh {
  std::string name, class_name;
  Mesh mesh;
};

class DatabaseModelTest : public ::testing::TestWithParam<std::uint64_t> {};

TEST_P(DatabaseModelTest, MatchesAnInMemoryModelAfterEveryStep) {
  testing::TempDir dir;
  const std::string path = dir.File("db");
  engine::Rng rng(GetParam());
  std::map<MeshId, ModelMesh> model;
  MeshId next_id = 1;
  std::unique_ptr<Database> db = Database::Open(path, testing::FastOptions()).value();
  const std::vector<std::string> classes = ProceduralClasses();
  const std::vector<std::string> labels = {"", "alpha", "beta", "gamma"};

  for (int step = 0; step < 120; ++step) {
    const double op = rng.Uniform();
    if (op < 0.45) {  // insert, sometimes with a name already taken
      const bool reuse = !model.empty() && rng.Uniform() < 0.15;
      const std::string name = reuse ? model.begin()->second.name : "n" + std::to_string(rng.UniformInt(0, 1000000));
      bool taken = false;
      for (const auto& [id, m] : model) taken |= m.name == name;
      const std::string cls = labels[static_cast<std::size_t>(rng.UniformInt(0, 3))];
      Mesh mesh = GenerateShape(classes[static_cast<std::size_t>(rng.UniformInt(0, 7))], rng.NextU64()).value();
      Result<MeshId> id = db->Insert(mesh, {.name = name, .class_name = cls, .create_class = true});
      if (taken) {
        ASSERT_TRUE(id.status().IsAlreadyExists()) << id.status().ToString();
      } else {
        ASSERT_TRUE(id.ok()) << id.status().ToString();
        ASSERT_EQ(*id, next_id);
        model[next_id++] = ModelMesh{name, cls, mesh};
      }
    } else if (op < 0.7) {  // remove, sometimes an id that does not exist
      if (!model.empty() && rng.Uniform() < 0.8) {
        auto it = model.begin();
        std::advance(it, rng.UniformInt(0, static_cast<std::int64_t>(model.size()) - 1));
        ASSERT_OK(db->Remove(it->first));
        model.erase(it);
      } else {
        EXPECT_TRUE(db->Remove(next_id + 5).IsNotFound());
      }
    } else if (op < 0.85) {  // reclassify
      if (model.empty()) continue;
      auto it = model.begin();
      std::advance(it, rng.UniformInt(0, static_cast<std::int64_t>(model.size()) - 1));
      const std::string cls = labels[static_cast<std::size_t>(rng.UniformInt(0, 3))];
      ASSERT_OK(db->SetClass(it->first, cls, {.create_class = true}));
      it->second.class_name = cls;
    } else {  // reopen
      db.reset();
      db = Database::Open(path, testing::FastOptions()).value();
    }

    // Compare the whole database with the model.
    const std::vector<MeshInfo> listed = db->List().value();
    ASSERT_EQ(listed.size(), model.size()) << "step " << step;
    auto it = model.begin();
    std::map<std::string, std::uint64_t> members;
    for (const MeshInfo& m : listed) {
      ASSERT_EQ(m.id, it->first);
      EXPECT_EQ(m.name, it->second.name);
      EXPECT_EQ(m.class_name, it->second.class_name);
      EXPECT_EQ(m.vertex_count, static_cast<std::uint64_t>(it->second.mesh.V.rows()));
      if (!m.class_name.empty()) ++members[m.class_name];
      ++it;
    }
    for (const ClassInfo& c : db->Classes().value()) {
      EXPECT_EQ(c.member_count, members[c.name]) << c.name;
    }
    if (!model.empty()) {
      auto pick = model.begin();
      std::advance(pick, rng.UniformInt(0, static_cast<std::int64_t>(model.size()) - 1));
      const Mesh g = db->GetGeometry(pick->first).value();
      ASSERT_EQ(g.V.rows(), pick->second.mesh.V.rows()) << "mesh " << pick->first << " step " << step;
      ASSERT_EQ(g.F.rows(), pick->second.mesh.F.rows());
      EXPECT_EQ(g.V, pick->second.mesh.V);
      EXPECT_EQ(g.F, pick->second.mesh.F);
      EXPECT_EQ(db->FindByName(pick->second.name).value(), pick->first);
    }
    CheckReport report;
    ASSERT_OK(db->Check(&report));
    EXPECT_EQ(report.meshes, model.size());
  }
}

INSTANTIATE_TEST_SUITE_P(Seeds, DatabaseModelTest, ::testing::Values(1, 2, 3));

}  // namespace
}  // namespace shapedb
