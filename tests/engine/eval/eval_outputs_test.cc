// The evaluation writers: .matrix round trip, precision-recall on known lists, tier and
// distance images and the SVG plot against golden files, thumbnails and best-match pages.
#include <filesystem>

#include <gtest/gtest.h>

#include "engine/eval/image.h"
#include "engine/eval/render.h"
#include "shapedb/eval.h"
#include "tests/test_util.h"

namespace shapedb {
namespace {

Classification SmallCla() {
  Classification c;
  c.classes.push_back({"a", "", {"1", "2", "3"}});
  c.classes.push_back({"b", "", {"4", "5", "6", "7"}});
  return c;
}

// A fixed, imperfect matrix: model 3 of class a sits nearer class b.
std::vector<float> SmallMatrix() {
  const int n = 7;
  std::vector<float> m(n * n);
  const int cls[7] = {0, 0, 0, 1, 1, 1, 1};
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) {
      float d = cls[i] == cls[j] ? 1.0f + 0.1f * static_cast<float>(std::abs(i - j))
                                 : 3.0f + 0.05f * static_cast<float>(i + j);
      if ((i == 2 && j >= 3) || (j == 2 && i >= 3)) d = 0.5f + 0.01f * static_cast<float>(i + j);
      m[static_cast<std::size_t>(i * n + j)] = i == j ? 0.0f : d;
    }
  }
  return m;
}

std::string GoldenDir() { return std::string(SHAPEDB_SOURCE_DIR) + "/tests/golden"; }

TEST(MatrixFileTest, RoundTripsAndRefusesTheWrongSize) {
  testing::TempDir dir;
  const std::vector<float> m = SmallMatrix();
  ASSERT_OK(WriteDistanceMatrix(dir.File("m.matrix"), m));
  EXPECT_EQ(std::filesystem::file_size(dir.File("m.matrix")), 49u * 4u);
  EXPECT_EQ(ReadDistanceMatrix(dir.File("m.matrix"), 7).value(), m);
  EXPECT_TRUE(ReadDistanceMatrix(dir.File("m.matrix"), 8).status().IsInvalidArgument());
}

TEST(PrecisionRecallTest, PerfectAndKnownCurves) {
  const Classification cla = SmallCla();
  std::vector<float> perfect(49, 5.0f);
  const int cls[7] = {0, 0, 0, 1, 1, 1, 1};
  for (int i = 0; i < 7; ++i) {
    for (int j = 0; j < 7; ++j) {
      if (cls[i] == cls[j]) perfect[static_cast<std::size_t>(i * 7 + j)] = 1.0f;
    }
  }
  const PrCurve p = PrecisionRecall(perfect, cla, "perfect").value();
  ASSERT_EQ(p.recall.size(), 20u);
  for (double v : p.precision) EXPECT_DOUBLE_EQ(v, 1.0);
  // One query, by hand: class b of 4, model 4's list holds 3 (miss) then 5, 6, 7.
  std::vector<float> m(49, 9.0f);
  for (int j : {2, 4, 5, 6}) m[static_cast<std::size_t>(3 * 7 + j)] = static_cast<float>(j);
  Classification one;
  one.classes.push_back({"a", "", {"1", "2"}});  // too small to query
  one.classes.push_back({"b", "", {"3", "4", "5", "6", "7"}});
  const PrCurve c = PrecisionRecall(m, one, "c", false, 4).value();
  // Queries of class b: "4" (index 3) finds its 4 relevant models at ranks 1-4; the others
  // see only ties, broken by index, so their hits are at ranks 3, 4, 5, 6.
  EXPECT_EQ(c.recall, (std::vector<double>{0.25, 0.5, 0.75, 1.0}));
  const double others[4] = {1.0 / 3, 2.0 / 4, 3.0 / 5, 4.0 / 6};
  for (int l = 0; l < 4; ++l)
    EXPECT_NEAR(c.precision[static_cast<std::size_t>(l)], (4 * others[l] + 1) / 5, 1e-12) << l;
  const PrCurve c2 = PrecisionRecall(m, one, "c2", true, 4).value();  // one class: macro = micro
  EXPECT_EQ(c2.precision, c.precision);
  EXPECT_EQ(PrCurvesCsv({c, c2}).substr(0, 36), "recall,c,c2\n0.2500,0.466667,0.466667");
}

TEST(GoldenTest, TierAndDistanceImagesMatchTheGoldenFiles) {
  testing::TempDir dir;
  ASSERT_OK(WriteTierImage(dir.File("tier.png"), SmallMatrix(), SmallCla()));
  ASSERT_OK(WriteDistanceImage(dir.File("distance.png"), SmallMatrix(), SmallCla()));
  for (const char* name : {"tier.png", "distance.png"}) {
    Result<engine::RgbImage> got = engine::ReadPng(dir.File(name));
    Result<engine::RgbImage> want = engine::ReadPng(GoldenDir() + "/" + name);
    ASSERT_TRUE(got.ok()) << got.status().ToString();
    ASSERT_TRUE(want.ok()) << want.status().ToString() << " (regenerate with SHAPEDB_WRITE_GOLDEN=1)";
    EXPECT_EQ(got->width, 8);  // 7 models and one class separator
    EXPECT_TRUE(*got == *want) << name;
  }
  // Pixels by hand: row of model 1 (y 0): itself black, nearest (model 2, x 1) black, first
  // tier (C - 1 = 2) red at model 3 (x 2), second tier blue.
  const engine::RgbImage tier = engine::TierImage(SmallMatrix(), SmallCla()).value();
  const auto px = [&](int x, int y) {
    const std::uint8_t* p = &tier.rgb[static_cast<std::size_t>((y * tier.width + x) * 3)];
    return std::array<int, 3>{p[0], p[1], p[2]};
  };
  EXPECT_EQ(px(0, 0), (std::array<int, 3>{0, 0, 0}));
  EXPECT_EQ(px(1, 0), (std::array<int, 3>{0, 0, 0}));
  EXPECT_EQ(px(2, 0), (std::array<int, 3>{220, 0, 0}));
  EXPECT_EQ(px(3, 3), (std::array<int, 3>{160, 160, 160}));  // the separator
}

TEST(GoldenTest, PrecisionRecallPlotMatchesTheGoldenFile) {
  PrCurve a{"method A", {0.5, 1.0}, {0.9, 0.4}}, b{"method <B>", {0.5, 1.0}, {0.7, 0.6}};
  const std::string svg = PrCurvesSvg({a, b}, "Precision-recall");
  EXPECT_NE(svg.find("method &lt;B&gt;"), std::string::npos);
  EXPECT_EQ(svg, testing::ReadFile(GoldenDir() + "/pr.svg")) << "regenerate with SHAPEDB_WRITE_GOLDEN=1";
}

TEST(ThumbnailTest, RendersTheMeshInTheMiddleOnWhite) {
  const engine::RgbImage img = engine::RenderThumbnail(testing::UnitCube(), 64);
  ASSERT_EQ(img.width, 64);
  const auto at = [&](int x, int y) { return img.rgb[static_cast<std::size_t>((y * 64 + x) * 3)]; };
  EXPECT_EQ(at(0, 0), 255);    // background corner
  EXPECT_LT(at(32, 32), 255);  // the cube covers the centre
  testing::TempDir dir;
  ASSERT_OK(WriteThumbnail(dir.File("t.png"), GenerateShape("chair", 1).value()));
  EXPECT_EQ(engine::ReadPng(dir.File("t.png")).value().width, 128);
}

TEST(BestMatchPagesTest, FramesHitsBlueAndMissesRed) {
  testing::TempDir dir;
  std::vector<std::string> thumbs;
  for (int i = 1; i <= 7; ++i) thumbs.push_back("thumbs/" + std::to_string(i) + ".png");
  ASSERT_OK(WriteBestMatchPages(dir.path().string(), "test", SmallMatrix(), SmallCla(), thumbs, 4));
  const std::string index = testing::ReadFile(dir.File("index.html"));
  EXPECT_NE(index.find("matches/3.html"), std::string::npos);
  const std::string page = testing::ReadFile(dir.File("matches/3.html"));
  EXPECT_NE(page.find("class=\"query\" src=\"../thumbs/3.png\""), std::string::npos);
  // Model 3's best match is model 4 (class b): a miss, framed red.
  const std::size_t first = page.find("1. ");
  ASSERT_NE(first, std::string::npos);
  EXPECT_NE(page.rfind("class=\"miss\"", first), std::string::npos);
  EXPECT_TRUE(
      WriteBestMatchPages(dir.path().string(), "x", SmallMatrix(), SmallCla(), {"only-one"}).IsInvalidArgument());
}

// Writes the golden files when asked, so that an intended change of the writers is one run.
TEST(GoldenTest, WriteGoldenFilesWhenAsked) {
  if (std::getenv("SHAPEDB_WRITE_GOLDEN") == nullptr)
    GTEST_SKIP() << "set SHAPEDB_WRITE_GOLDEN=1 to regenerate tests/golden";
  std::filesystem::create_directories(GoldenDir());
  ASSERT_OK(WriteTierImage(GoldenDir() + "/tier.png", SmallMatrix(), SmallCla()));
  ASSERT_OK(WriteDistanceImage(GoldenDir() + "/distance.png", SmallMatrix(), SmallCla()));
  PrCurve a{"method A", {0.5, 1.0}, {0.9, 0.4}}, b{"method <B>", {0.5, 1.0}, {0.7, 0.6}};
  testing::WriteFile(GoldenDir() + "/pr.svg", PrCurvesSvg({a, b}, "Precision-recall"));
}

}  // namespace
}  // namespace shapedb
