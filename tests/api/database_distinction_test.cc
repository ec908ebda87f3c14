// Distinction in the store: what Build computes for every mesh and scale, and how changes
// make it stale.
#include <cmath>

#include <gtest/gtest.h>

#include "engine/distinction/batch_distinction.h"
#include "tests/test_util.h"

namespace shapedb {
namespace {

class DatabaseDistinctionTest : public ::testing::Test {
 protected:
  void SetUp() override {
    db_ = Database::Open(dir_.File("db"), testing::FastOptions()).value();
    const std::vector<std::string> classes = ProceduralClasses();
    for (int i = 0; i < 16; ++i) {
      const std::string cls = classes[static_cast<std::size_t>(i) % 4];
      ASSERT_TRUE(db_->Insert(GenerateShape(cls, static_cast<std::uint64_t>(i)).value(),
                              {.name = "m" + std::to_string(i), .class_name = i == 15 ? "" : cls, .create_class = true})
                      .ok());
    }
  }
  testing::TempDir dir_;
  std::unique_ptr<Database> db_;
};

// These tests are about exact batch distinction: their builds ask for it.
// Exact distinction on HSD: the independent computations below read the stored compressed HSDs.
BuildOptions Exact() {
  BuildOptions o;
  o.mode = BuildMode::kExact;
  o.descriptor = DescriptorType::kHsd;
  return o;
}

TEST_F(DatabaseDistinctionTest, BuildComputesExactDistinctionForEveryClassifiedDescriptor) {
  Result<BuildReport> r = db_->Build(Exact());
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->classified_meshes, 15u);
  EXPECT_EQ(r->distinction_generation, 1u);
  const DistinctionInfo info = db_->GetDistinctionInfo().value();
  EXPECT_TRUE(info.complete);
  EXPECT_EQ(info.metric, "dcg");
  EXPECT_EQ(info.truncation, 0);
  // An independent computation over the stored compressed HSDs gives the same scores.
  const std::vector<MeshInfo> meshes = db_->List().value();
  for (std::size_t k = 0; k < 3; ++k) {
    engine::DescriptorSet set;
    set.first_row.push_back(0);
    std::map<std::string, int> cls;
    for (const MeshInfo& m : meshes) {
      const StoredDescriptors stored = db_->GetDescriptors(m.id).value();
      const DescriptorMatrix& c = stored.compressed[1][k];
      const Eigen::Index at = set.features.rows();
      set.features.conservativeResize(at + c.rows(), c.cols());
      set.features.middleRows(at, c.rows()) = c;
      set.first_row.push_back(static_cast<int>(set.features.rows()));
      set.class_of_mesh.push_back(
          m.class_name.empty() ? -1 : cls.emplace(m.class_name, static_cast<int>(cls.size())).first->second);
    }
    // Every mesh is in the lists, the unclassified one too (unscored).
    set.unclassified_listed = true;
    const engine::BatchDistinction expected = engine::ComputeBatchDistinction(set, {}).value();
    for (std::size_t i = 0; i < meshes.size(); ++i) {
      const MeshDistinction d = db_->GetDistinction(meshes[i].id).value();
      const ScaleDistinction& s = d.scales[k];
      ASSERT_EQ(s.scores.size(), 16u);
      for (int p = 0; p < 16; ++p) {
        const float want = expected.score[i * 16 + static_cast<std::size_t>(p)];
        if (std::isnan(want)) {
          EXPECT_TRUE(std::isnan(s.scores[static_cast<std::size_t>(p)]));
        } else {
          EXPECT_FLOAT_EQ(s.scores[static_cast<std::size_t>(p)], want);
          EXPECT_GE(want, 0.0f);
          EXPECT_LE(want, 1.0f);
        }
        EXPECT_GE(s.predicted[static_cast<std::size_t>(p)], 0.0f);
        EXPECT_LE(s.predicted[static_cast<std::size_t>(p)], 1.0f);
      }
      EXPECT_EQ(s.rtd_ranks, (std::vector<int>{1, 2, 4, 8, 15}));  // over the 15 other meshes
      {
        ASSERT_EQ(s.rtd.rows(), 16);
        for (int p = 0; p < 16; ++p) {
          for (Eigen::Index c = 1; c < s.rtd.cols(); ++c) EXPECT_GE(s.rtd(p, c), s.rtd(p, c - 1));
        }
      }
      EXPECT_EQ(s.selected_by_prediction, meshes[i].class_name.empty());
      ASSERT_FALSE(s.selected.empty());
      EXPECT_LE(s.selected.size(), static_cast<std::size_t>(BuildOptions{}.max_features));
      const StoredDescriptors sd = db_->GetDescriptors(meshes[i].id).value();
      for (std::size_t a = 0; a < s.selected.size(); ++a) {
        for (std::size_t b = a + 1; b < s.selected.size(); ++b) {
          EXPECT_GE((sd.positions.row(s.selected[a]) - sd.positions.row(s.selected[b])).norm(),
                    0.3 * sd.mean_distance - 1e-9);
        }
      }
    }
  }
  EXPECT_OK(db_->Check());
}

TEST_F(DatabaseDistinctionTest, ChangesMakeItStaleAndARebuildRefreshesIt) {
  ASSERT_TRUE(db_->Build(Exact()).ok());
  ASSERT_OK(db_->SetClass(1, "table", {.create_class = true}));
  EXPECT_FALSE(db_->GetDistinctionInfo().value().complete);
  EXPECT_OK(db_->Check());
  ASSERT_TRUE(db_->Build(Exact()).ok());
  EXPECT_TRUE(db_->GetDistinctionInfo().value().complete);
  EXPECT_EQ(db_->GetDistinctionInfo().value().generation, 2u);
  ASSERT_OK(db_->Remove(2));
  EXPECT_FALSE(db_->GetDistinctionInfo().value().complete);
  EXPECT_TRUE(db_->GetDistinction(2).status().IsNotFound());
  const MeshId fresh = db_->Insert(GenerateShape("mug", 99).value(), {.name = "late", .class_name = "mug", .create_class = true}).value();
  EXPECT_TRUE(db_->GetDistinction(fresh).status().IsNotFound());
  EXPECT_OK(db_->Check());
  ASSERT_TRUE(db_->Build(Exact()).ok());
  EXPECT_TRUE(db_->GetDistinction(fresh).ok());
  EXPECT_OK(db_->Check());
}

TEST_F(DatabaseDistinctionTest, TruncatedScoresNeverExceedExactOnes) {
  ASSERT_TRUE(db_->Build(Exact()).ok());
  const MeshDistinction exact = db_->GetDistinction(3).value();
  BuildOptions o;
  o.truncation = 4;
  ASSERT_TRUE(db_->Build(o).ok());
  EXPECT_EQ(db_->GetDistinctionInfo().value().truncation, 4);
  const MeshDistinction truncated = db_->GetDistinction(3).value();
  for (std::size_t k = 0; k < 3; ++k) {
    for (std::size_t p = 0; p < 16; ++p) EXPECT_LE(truncated.scales[k].scores[p], exact.scales[k].scores[p] + 1e-6f);
  }
  o.distinction_metric = "bogus";
  EXPECT_TRUE(db_->Build(o).status().IsInvalidArgument());
}

TEST_F(DatabaseDistinctionTest, HeatmapExportsAColouredPly) {
  ASSERT_TRUE(db_->Build().ok());
  const std::string path = dir_.File("heat.ply");
  ASSERT_OK(db_->ExportHeatmap(5, 1.0, path));
  Result<ImportedMesh> back = ReadMeshFile(path);
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  EXPECT_EQ(back->mesh.V.rows(), db_->GetGeometry(5).value().V.rows());
  EXPECT_NE(testing::ReadFile(path).find("property uchar red"), std::string::npos);
  EXPECT_TRUE(db_->ExportHeatmap(5, 0.7, path).IsInvalidArgument());  // not a scale of the database
  ASSERT_OK(db_->ExportHeatmap(16, 0.5, dir_.File("unlabelled.ply")));  // predicted distinction
}

}  // namespace
}  // namespace shapedb
