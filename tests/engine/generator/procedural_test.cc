#include <set>

#include <gtest/gtest.h>

#include "tests/test_util.h"

namespace shapedb {
namespace {

TEST(ProceduralTest, HasAtLeastSixClassesAndAHierarchy) {
  EXPECT_GE(ProceduralClasses().size(), 6u);
  const ProceduralSet set = GenerateProceduralSet({.seed = 1, .models_per_class = 2});
  EXPECT_TRUE(ValidateClassification(set.classification).ok());
  std::size_t with_parent = 0;
  for (const ClassNode& c : set.classification.classes) with_parent += c.parent.empty() ? 0 : 1;
  EXPECT_GT(with_parent, 0u);
  EXPECT_EQ(set.models.size(), 2 * ProceduralClasses().size());
}

TEST(ProceduralTest, DeterministicBySeedAndVariedAcrossSeeds) {
  const ProceduralSet a = GenerateProceduralSet({.seed = 9, .models_per_class = 3});
  const ProceduralSet b = GenerateProceduralSet({.seed = 9, .models_per_class = 3});
  const ProceduralSet c = GenerateProceduralSet({.seed = 10, .models_per_class = 3});
  ASSERT_EQ(a.models.size(), b.models.size());
  for (std::size_t i = 0; i < a.models.size(); ++i) {
    EXPECT_EQ(a.models[i].mesh.V, b.models[i].mesh.V);
    EXPECT_EQ(a.models[i].mesh.F, b.models[i].mesh.F);
    EXPECT_NE(a.models[i].mesh.V, c.models[i].mesh.V);
  }
  // Models of one class differ from each other.
  EXPECT_NE(a.models[0].mesh.V, a.models[1].mesh.V);
}

TEST(ProceduralTest, EveryShapeIsAValidMeshWithPositiveArea) {
  for (const std::string& cls : ProceduralClasses()) {
    for (std::uint64_t seed = 0; seed < 20; ++seed) {
      Mesh m = GenerateShape(cls, seed).value();
      Result<std::uint64_t> dropped = ValidateMesh(m, cls);
      ASSERT_TRUE(dropped.ok()) << cls << " " << dropped.status().ToString();
      EXPECT_EQ(*dropped, 0u) << cls;
      EXPECT_GT(ComputeMeshStats(m).value().area, 0.0);
    }
  }
  EXPECT_TRUE(GenerateShape("spaceship", 1).status().IsNotFound());
}

TEST(ProceduralTest, WritesTheBenchmarkLayoutAndAClaFile) {
  testing::TempDir dir;
  Result<Classification> cla =
      WriteProceduralSet(dir.path().string(), {.seed = 3, .models_per_class = 2, .first_id = 99});
  ASSERT_TRUE(cla.ok()) << cla.status().ToString();
  Result<Classification> back = ReadClassificationFile(dir.File("procedural.cla"));
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  EXPECT_EQ(back->ModelOrder(), cla->ModelOrder());
  EXPECT_EQ(back->ModelOrder().front(), "99");
  const ProceduralSet set = GenerateProceduralSet({.seed = 3, .models_per_class = 2, .first_id = 99});
  for (const ProceduralModel& m : set.models) {
    const std::string path =
        dir.File("db/" + std::to_string(std::stoi(m.id) / 100) + "/m" + m.id + "/m" + m.id + ".off");
    Result<ImportedMesh> read = ReadMeshFile(path);
    ASSERT_TRUE(read.ok()) << read.status().ToString();
    EXPECT_EQ(read->mesh.V, m.mesh.V);
    EXPECT_EQ(read->mesh.F, m.mesh.F);
  }
}

}  // namespace
}  // namespace shapedb
