// Every model of the 72-model mini set of the Princeton Shape Benchmark imports.
#include <filesystem>

#include <gtest/gtest.h>

#include "tests/test_util.h"

namespace shapedb {
namespace {

TEST(PsbMiniTest, EveryMiniModelImportsWithPositiveArea) {
  SHAPEDB_SKIP_WITHOUT_PSB(psb);
  Result<Classification> cla = ReadClassificationFile(psb + "/mini/mini.cla");
  ASSERT_TRUE(cla.ok()) << cla.status().ToString();
  ASSERT_EQ(cla->model_count(), 72u);
  for (const std::string& id : cla->ModelOrder()) {
    const std::string path = psb + "/mini/db/" + std::to_string(std::stoi(id) / 100) + "/m" + id + "/m" + id + ".off";
    Result<ImportedMesh> m = ReadMeshFile(path);
    ASSERT_TRUE(m.ok()) << m.status().ToString();
    EXPECT_EQ(m->info.format, MeshFormat::kOff);
    EXPECT_GT(m->mesh.F.rows(), 0);
    Result<MeshStats> s = ComputeMeshStats(m->mesh);
    ASSERT_TRUE(s.ok());
    EXPECT_GT(s->area, 0.0);
    EXPECT_GT(s->radius, 0.0);
  }
}

}  // namespace
}  // namespace shapedb
