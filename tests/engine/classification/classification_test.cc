#include <gtest/gtest.h>

#include "tests/test_util.h"

namespace shapedb {
namespace {

const char* kSample =
    "PSB 1\n5 4\n\nvehicle 0 0\n\nairplane vehicle 0\n\nbiplane airplane 2\n11\n12\n\n"
    "car vehicle 1\n20\n\nchair 0 1\n30\n";

TEST(ClassificationTest, ParsesTheHierarchyInFileOrder) {
  Result<Classification> c = ParseClassification(kSample, "s.cla");
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  ASSERT_EQ(c->classes.size(), 5u);
  EXPECT_EQ(c->classes[0].name, "vehicle");
  EXPECT_EQ(c->classes[0].parent, "");
  EXPECT_EQ(c->classes[2].name, "biplane");
  EXPECT_EQ(c->classes[2].parent, "airplane");
  EXPECT_EQ(c->classes[2].models, (std::vector<std::string>{"11", "12"}));
  EXPECT_EQ(c->ModelOrder(), (std::vector<std::string>{"11", "12", "20", "30"}));
  EXPECT_EQ(c->model_count(), 4u);
  EXPECT_EQ(c->ClassOfModel().at("20"), 3u);
  EXPECT_EQ(c->Find("car"), 3u);
  EXPECT_EQ(c->Find("boat"), Classification::npos);
}

TEST(ClassificationTest, FormatRoundTrips) {
  const Classification c = ParseClassification(kSample, "s.cla").value();
  const std::string text = FormatClassification(c);
  const Classification back = ParseClassification(text, "t.cla").value();
  ASSERT_EQ(back.classes.size(), c.classes.size());
  for (std::size_t i = 0; i < c.classes.size(); ++i) {
    EXPECT_EQ(back.classes[i].name, c.classes[i].name);
    EXPECT_EQ(back.classes[i].parent, c.classes[i].parent);
    EXPECT_EQ(back.classes[i].models, c.classes[i].models);
  }
  EXPECT_EQ(FormatClassification(back), text);
}

struct BadCla {
  const char* name;
  const char* text;
  const char* expected;
};

void PrintTo(const BadCla& b, std::ostream* os) { *os << b.name; }

class BadClassificationTest : public ::testing::TestWithParam<BadCla> {};

TEST_P(BadClassificationTest, IsRefusedWithFileAndLine) {
  Result<Classification> c = ParseClassification(GetParam().text, "bad.cla");
  ASSERT_FALSE(c.ok());
  EXPECT_TRUE(c.status().IsInvalidArgument());
  EXPECT_NE(c.status().message().find(GetParam().expected), std::string::npos) << c.status().message();
}

INSTANTIATE_TEST_SUITE_P(
    Cases, BadClassificationTest,
    ::testing::Values(
        BadCla{"magic", "PSX 1\n0 0\n", "bad.cla:1: not a .cla file"},
        BadCla{"version", "PSB 2\n0 0\n", "bad.cla:1: format version is 2"},
        BadCla{"unknown_parent", "PSB 1\n1 1\nbiplane airplane 1\n5\n",
               "bad.cla:3: class 'biplane' has parent 'airplane', which is not defined before it"},
        BadCla{"duplicate_class", "PSB 1\n2 0\na 0 0\na 0 0\n", "bad.cla:4: duplicate class 'a'"},
        BadCla{"duplicate_model", "PSB 1\n2 2\na 0 1\n5\nb 0 1\n5\n",
               "bad.cla:6: model 5 is listed in more than one class"},
        BadCla{"model_count_too_big", "PSB 1\n1 1\na 0 2\n5\n6\n",
               "bad.cla:3: model count of class 'a' is 2, out of range [0, 1]"},
        BadCla{"too_few_models", "PSB 1\n1 3\na 0 2\n5\n6\n", "declares 3 models but the classes list 2"},
        BadCla{"truncated", "PSB 1\n2 1\nalpha 0 1\n5\n\n", "bad.cla:6: unexpected end of file: expected class 2 of 2"},
        BadCla{"trailing", "PSB 1\n1 1\na 0 1\n5\nextra\n", "bad.cla:5: unexpected data after the 1 classes"},
        BadCla{"two_ids_on_a_line", "PSB 1\n1 2\na 0 2\n5 6\n", "bad.cla:4: expected one model id per line"},
        BadCla{"zero_name", "PSB 1\n1 0\n0 0 0\n", "'0' cannot be a class name"},
        BadCla{"absurd", "PSB 1\n99999999 99999999\n", "more than the file can hold"},
        // Regressions found by the .cla fuzzer: ids with control characters (a NUL there made
        // format-then-parse differ) are refused.
        BadCla{"control_in_model_id",
               "PSB 1\n1 1\na 0 1\n\x01"
               "1\n",
               "bad.cla:4: model id in class 'a' contains a control character"},
        BadCla{"control_in_class", "PSB 1\n1 0\na\x7f 0 0\n", "class name contains a control character"}),
    [](const auto& param_info) { return std::string(param_info.param.name); });

TEST(ClassificationTest, ValidateCatchesWhatTheParserWouldRefuse) {
  Classification c;
  c.classes.push_back({"a", "", {"1"}});
  c.classes.push_back({"b", "a", {"1"}});
  EXPECT_FALSE(ValidateClassification(c).ok());
  c.classes[1].models = {"2"};
  EXPECT_TRUE(ValidateClassification(c).ok());
  c.classes[1].parent = "z";
  EXPECT_FALSE(ValidateClassification(c).ok());
  c.classes[1].parent = "";
  c.classes[1].name = "b c";
  EXPECT_FALSE(ValidateClassification(c).ok());
}

TEST(ClassificationTest, ReadsEveryTrainingClassification) {
  SHAPEDB_SKIP_WITHOUT_PSB(psb);
  for (const char* name : {"train.cla", "coarse1Train.cla", "coarse2Train.cla", "coarse3Train.cla"}) {
    Result<Classification> c = ReadClassificationFile(psb + "/cla/" + name);
    ASSERT_TRUE(c.ok()) << c.status().ToString();
    EXPECT_EQ(c->model_count(), 904u) << name;
  }
  const Classification base = ReadClassificationFile(psb + "/cla/train.cla").value();
  std::size_t leaves = 0;
  for (const ClassNode& n : base.classes) leaves += n.models.empty() ? 0 : 1;
  EXPECT_EQ(leaves, 90u);
}

}  // namespace
}  // namespace shapedb
