// Simplification and icons through the public API (shapedb/applications.h) on a small built
// database: stored and predicted distinction, the whole-object view, and the errors.
#include <algorithm>

#include <gtest/gtest.h>

#include "engine/eval/image.h"
#include "tests/test_util.h"

namespace shapedb {
namespace {

const std::vector<std::string> kClasses = {"chair", "table", "airplane", "mug"};

class ApplicationsTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new testing::TempDir();
    db_ = Database::Open(dir_->File("db"), testing::FastOptions()).value().release();
    for (int i = 0; i < 9; ++i) {
      const std::string& cls = kClasses[static_cast<std::size_t>(i) % 4];
      ASSERT_OK(db_->Insert(GenerateShape(cls, static_cast<std::uint64_t>(i)).value(),
                            {.name = "m" + std::to_string(i), .class_name = i == 8 ? "" : cls, .create_class = true})
                    .status());
    }
    // Before the build: nothing to weight with.
    const Status s = Simplify(*db_, 1, {.faces = 100, .scale = 0.5}).status();
    EXPECT_TRUE(s.IsFailedPrecondition()) << s.ToString();
    EXPECT_NE(s.message().find("run build"), std::string::npos) << s.ToString();
    EXPECT_TRUE(WriteIcon(*db_, 1, dir_->File("early.png"), {.scale = 0.5}).IsFailedPrecondition());
    EXPECT_OK(WriteIcon(*db_, 1, dir_->File("whole.png"), {.whole = true}));
    // Without predicted classes, the unclassified mesh 9 is unscored: the applications then use
    // its predicted distinction (with a prediction it would be scored as a classified mesh).
    BuildOptions build;
    build.predict_classes = false;
    ASSERT_OK(db_->Build(build).status());
  }
  static void TearDownTestSuite() {
    delete db_;
    delete dir_;
  }
  static testing::TempDir* dir_;
  static Database* db_;
  testing::TempDir local_;
};
testing::TempDir* ApplicationsTest::dir_ = nullptr;
Database* ApplicationsTest::db_ = nullptr;

// The front ends' one default scale: 0.25 where the database has it, else its nearest scale
// (the smaller of two equally near).
TEST(DefaultDisplayScaleTest, IsTheDatabasesScaleNearestAQuarter) {
  EXPECT_EQ(DefaultDisplayScale({0.25, 0.5, 1, 2}), 0.25);
  EXPECT_EQ(DefaultDisplayScale({2, 1, 0.5}), 0.5);
  EXPECT_EQ(DefaultDisplayScale({1, 2}), 1.0);
  EXPECT_EQ(DefaultDisplayScale({0.125, 0.375}), 0.125);
  EXPECT_EQ(DefaultDisplayScale({0.375, 0.125}), 0.125);
  EXPECT_EQ(DefaultDisplayScale({}), 0.0);
}

TEST_F(ApplicationsTest, SurfaceDistinctionMapsTheStoredScoresOntoEveryVertex) {
  const Mesh mesh = db_->GetGeometry(1).value();
  const SurfaceDistinction d = db_->GetSurfaceDistinction(1, 0.5).value();
  EXPECT_FALSE(d.predicted);
  EXPECT_EQ(d.scale, 0.5);
  EXPECT_EQ(d.points.rows(), 16);
  EXPECT_EQ(d.point_scores.size(), 16u);
  ASSERT_EQ(d.vertex_scores.size(), static_cast<std::size_t>(mesh.V.rows()));
  const auto [lo, hi] = std::minmax_element(d.point_scores.begin(), d.point_scores.end());
  for (double v : d.vertex_scores) {
    EXPECT_GE(v, *lo - 1e-6);
    EXPECT_LE(v, *hi + 1e-6);
  }
  EXPECT_EQ(d.point_scores, db_->GetDistinction(1).value().scales[0].scores);
  // The unclassified mesh has predicted scores only.
  EXPECT_TRUE(db_->GetSurfaceDistinction(9, 0.5).value().predicted);
  // A mesh that is not stored: predicted, on its own points.
  const SurfaceDistinction p = db_->PredictSurfaceDistinction(GenerateShape("mug", 77).value(), 1.0).value();
  EXPECT_TRUE(p.predicted);
  EXPECT_EQ(p.points.rows(), 16);
  const Status bad = db_->GetSurfaceDistinction(1, 0.3).status();
  EXPECT_TRUE(bad.IsInvalidArgument());
  EXPECT_NE(bad.message().find("no scale 0.3: the database's scales are 0.5, 1, 2"), std::string::npos)
      << bad.ToString();
  EXPECT_TRUE(db_->GetSurfaceDistinction(999, 0.5).status().IsNotFound());
}

TEST_F(ApplicationsTest, SimplifiesStoredAndUnstoredMeshesWithAndWithoutWeighting) {
  // The classified mesh with the most faces.
  MeshId id = 1;
  for (MeshId i = 2; i <= 8; ++i) {
    if (db_->GetGeometry(i).value().F.rows() > db_->GetGeometry(id).value().F.rows()) id = i;
  }
  const auto faces = static_cast<std::uint64_t>(db_->GetGeometry(id).value().F.rows());
  ASSERT_GT(faces, 100u);
  const std::uint64_t target = faces / 4;
  const SimplifyResult w = Simplify(*db_, id, {.faces = target, .scale = 0.5}).value();
  EXPECT_LE(static_cast<std::uint64_t>(w.mesh.F.rows()), target);
  EXPECT_EQ(w.report.input_faces, faces);
  EXPECT_EQ(w.report.target_faces, target);
  EXPECT_EQ(w.report.output_faces, static_cast<std::uint64_t>(w.mesh.F.rows()));
  EXPECT_FALSE(w.report.predicted);
  EXPECT_EQ(w.vertex_distinction.size(), static_cast<std::size_t>(w.mesh.V.rows()));
  const SimplifyResult plain = Simplify(*db_, id, {.faces = target, .weighting = SimplifyWeighting::kNone}).value();
  EXPECT_TRUE(plain.vertex_distinction.empty());
  EXPECT_LE(static_cast<std::uint64_t>(plain.mesh.F.rows()), target);
  // The same call twice gives the same mesh.
  EXPECT_EQ(Simplify(*db_, id, {.faces = target, .scale = 0.5}).value().mesh.F, w.mesh.F);
  // By ratio; an unclassified mesh and an unstored one by predicted distinction.
  const SimplifyResult half = Simplify(*db_, 9, {.ratio = 0.5, .scale = 0.5}).value();
  EXPECT_TRUE(half.report.predicted);
  EXPECT_EQ(half.report.target_faces, static_cast<std::uint64_t>(db_->GetGeometry(9).value().F.rows() / 2));
  const SimplifyResult file = Simplify(*db_, GenerateShape("chair", 50).value(), {.ratio = 0.5, .scale = 1.0}).value();
  EXPECT_TRUE(file.report.predicted);
  EXPECT_GT(file.mesh.F.rows(), 0);
}

TEST_F(ApplicationsTest, SimplifyRefusesBadTargetsAndScales) {
  const auto faces = static_cast<std::uint64_t>(db_->GetGeometry(2).value().F.rows());
  EXPECT_TRUE(Simplify(*db_, 2, {.scale = 0.5}).status().IsInvalidArgument());
  EXPECT_TRUE(Simplify(*db_, 2, {.faces = 10, .ratio = 0.5, .scale = 0.5}).status().IsInvalidArgument());
  EXPECT_TRUE(Simplify(*db_, 2, {.ratio = 1.5, .scale = 0.5}).status().IsInvalidArgument());
  EXPECT_TRUE(Simplify(*db_, 2, {.faces = 3, .scale = 0.5}).status().IsInvalidArgument());
  const Status big = Simplify(*db_, 2, {.faces = faces + 1, .scale = 0.5}).status();
  EXPECT_TRUE(big.IsInvalidArgument());
  EXPECT_NE(big.message().find("not below the mesh's"), std::string::npos) << big.ToString();
  const Status scale = Simplify(*db_, 2, {.faces = 50}).status();  // 0.25 is not among them
  EXPECT_TRUE(scale.IsInvalidArgument());
  EXPECT_NE(scale.message().find("scales are 0.5, 1, 2"), std::string::npos) << scale.ToString();
  EXPECT_TRUE(Simplify(*db_, 999, {.faces = 50, .scale = 0.5}).status().IsNotFound());
  // Without a database: the weights must match the vertices.
  const Mesh cube = testing::UnitCube();
  EXPECT_TRUE(SimplifyMesh(cube, {1.0, 2.0}, {.faces = 4}).status().IsInvalidArgument());
  EXPECT_OK(SimplifyMesh(cube, {}, {.faces = 8, .weighting = SimplifyWeighting::kNone}).status());
}

TEST_F(ApplicationsTest, IconsShowTheMostDistinctiveRegion) {
  const std::string path = local_.File("icon.png");
  IconReport report;
  ASSERT_OK(WriteIcon(*db_, 3, path, {.size = 96, .scale = 0.5}, &report));
  const engine::RgbImage img = engine::ReadPng(path).value();
  EXPECT_EQ(img.width, 96);
  EXPECT_EQ(img.height, 96);
  EXPECT_NE(std::count(img.rgb.begin(), img.rgb.end(), 255), static_cast<long>(img.rgb.size())) << "blank icon";
  // The region is the best-scored point's, with the radius of its descriptor.
  const SurfaceDistinction d = db_->GetSurfaceDistinction(3, 0.5).value();
  const auto best = std::max_element(d.point_scores.begin(), d.point_scores.end()) - d.point_scores.begin();
  EXPECT_EQ(report.region_center, d.points.row(best).transpose());
  EXPECT_EQ(report.region_rank, 0);  // the best region is in view
  EXPECT_DOUBLE_EQ(report.region_radius, 0.5 * d.radius);
  EXPECT_GT(report.visible_fraction, 0.0);
  EXPECT_NEAR(report.view_direction.norm(), 1.0, 1e-9);
  // Heat-map colours and the whole view; an unstored mesh by prediction; deterministic.
  ASSERT_OK(WriteIcon(*db_, 3, local_.File("heat.png"), {.size = 96, .heatmap = true, .scale = 0.5}));
  const engine::RgbImage heat = engine::ReadPng(local_.File("heat.png")).value();
  EXPECT_NE(heat, img);
  ASSERT_OK(WriteIcon(*db_, 3, local_.File("whole.png"), {.size = 96, .whole = true}));
  EXPECT_NE(engine::ReadPng(local_.File("whole.png")).value(), img);
  IconReport predicted;
  ASSERT_OK(WriteIcon(*db_, GenerateShape("table", 40).value(), local_.File("file.png"), {.scale = 1.0}, &predicted));
  EXPECT_TRUE(predicted.predicted);
  ASSERT_OK(WriteIcon(*db_, 3, local_.File("again.png"), {.size = 96, .scale = 0.5}));
  EXPECT_EQ(engine::ReadPng(local_.File("again.png")).value(), img);
  EXPECT_TRUE(WriteIcon(*db_, 3, local_.File("x.png"), {.size = 8, .scale = 0.5}).IsInvalidArgument());
  EXPECT_TRUE(WriteIcon(*db_, 3, local_.File("x.png"), {.scale = 0.3}).IsInvalidArgument());
}

}  // namespace
}  // namespace shapedb
