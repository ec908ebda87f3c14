#include <map>
#include <set>

#include <gtest/gtest.h>

#include "engine/descriptors/sampling.h"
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

// The geometry and classification of a set, folded into one number (FNV-1a over every mesh's
// GeometryHash and the .cla text).
std::uint64_t SetHash(const ProceduralSet& set) {
  std::uint64_t h = 1469598103934665603ull;
  for (const ProceduralModel& m : set.models) h = (h ^ engine::GeometryHash(m.mesh)) * 1099511628211ull;
  for (char c : FormatClassification(set.classification)) h = (h ^ static_cast<unsigned char>(c)) * 1099511628211ull;
  return h;
}

// The default set (the tests' and the demo's) is bit-identical to the one generated before
// the generator learnt more classes: the hashes were computed with that generator (60f8929).
TEST(ProceduralTest, TheDefaultSetIsBitIdenticalToTheEightClassGenerator) {
  EXPECT_EQ(SetHash(GenerateProceduralSet({.models_per_class = 8})), 0x6754423369b8ce07ull);
  EXPECT_EQ(SetHash(GenerateProceduralSet({.models_per_class = 2})), 0x0fe33ee9f8ce5514ull);
  EXPECT_EQ(ProceduralClasses().size(), 8u);
}

// Larger collections take more classes: at least 32, each valid and deterministic, and the
// first `classes` of the list are always the same.
TEST(ProceduralTest, UpToFortyTwoClassesEachWithItsOwnStructure) {
  ASSERT_GE(ProceduralClassCount(), 32);
  const ProceduralSet set =
      GenerateProceduralSet({.seed = 3, .models_per_class = 2, .classes = ProceduralClassCount()});
  EXPECT_TRUE(ValidateClassification(set.classification).ok());
  EXPECT_EQ(set.models.size(), 2u * static_cast<std::size_t>(ProceduralClassCount()));
  const std::vector<std::string> names = ProceduralClasses(ProceduralClassCount());
  EXPECT_EQ(std::set<std::string>(names.begin(), names.end()).size(), names.size());
  std::set<std::string> seen;
  for (const ProceduralModel& m : set.models) {
    EXPECT_TRUE(ComputeMeshStats(m.mesh).ok()) << m.class_name;
    EXPECT_GT(ComputeMeshStats(m.mesh).value().area, 0) << m.class_name;
    seen.insert(m.class_name);
    EXPECT_EQ(GenerateShape(m.class_name, 77).value().V, GenerateShape(m.class_name, 77).value().V);
  }
  EXPECT_EQ(seen.size(), names.size());
  // The first `classes` of a larger set are the smaller set's classes.
  const ProceduralSet small = GenerateProceduralSet({.seed = 3, .models_per_class = 2, .classes = 32});
  EXPECT_EQ(small.models.size(), 64u);
  for (std::size_t i = 0; i < small.models.size(); ++i) EXPECT_EQ(small.models[i].class_name, set.models[i].class_name);
}

}  // namespace
}  // namespace shapedb
