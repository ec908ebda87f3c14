#include "engine/mesh/text_scanner.h"

#include <cmath>

#include <gtest/gtest.h>

namespace shapedb::engine {
namespace {

TEST(TextScannerTest, TokensCarryTheirLineNumbers) {
  TextScanner in("a b # comment\n\n  c\r\nd", "f.txt");
  EXPECT_EQ(in.Next(), "a");
  EXPECT_EQ(in.line(), 1u);
  EXPECT_EQ(in.Next(), "b");
  EXPECT_EQ(in.Next(), "c");
  EXPECT_EQ(in.line(), 3u);
  EXPECT_EQ(in.Next(), "d");
  EXPECT_EQ(in.line(), 4u);
  EXPECT_EQ(in.Next(), "");
  EXPECT_TRUE(in.AtEnd());
}

TEST(TextScannerTest, SameLineStopsAtNewline) {
  TextScanner in("1 2\n3", "f");
  EXPECT_EQ(in.Next(true), "1");
  EXPECT_EQ(in.Next(true), "2");
  EXPECT_EQ(in.Next(true), "");
  EXPECT_TRUE(in.AtEndOfLine());
  in.SkipLine();
  EXPECT_EQ(in.Next(true), "3");
}

TEST(TextScannerTest, CommentCharacterCanBeDisabled) {
  TextScanner in("#a b", "f", '\0');
  EXPECT_EQ(in.Next(), "#a");
}

TEST(TextScannerTest, ErrorsNameSourceAndLine) {
  TextScanner in("1\n2\nx", "model.off");
  double v = 0;
  EXPECT_TRUE(in.ReadDouble(&v, "first").ok());
  EXPECT_TRUE(in.ReadDouble(&v, "second").ok());
  const Status s = in.ReadDouble(&v, "third");
  EXPECT_TRUE(s.IsInvalidArgument());
  EXPECT_EQ(s.message(), "model.off:3: third is not a number: 'x'");
  const Status end = in.ReadDouble(&v, "fourth");
  EXPECT_NE(end.message().find("model.off:3: unexpected end of file: expected fourth"), std::string::npos)
      << end.message();
}

TEST(TextScannerTest, RefusesNonFiniteNumbers) {
  for (const char* text : {"nan", "inf", "-inf", "1e999", "NaN"}) {
    TextScanner in(text, "f");
    double v = 0;
    const Status s = in.ReadDouble(&v, "x");
    EXPECT_TRUE(s.IsInvalidArgument()) << text;
    EXPECT_NE(s.message().find("not finite"), std::string::npos) << s.message();
  }
}

TEST(TextScannerTest, IntegerRangeIsEnforced) {
  TextScanner in("5 -1 99999999999999999999", "f");
  std::int64_t v = 0;
  EXPECT_TRUE(in.ReadInt(&v, 0, 10, "a").ok());
  EXPECT_EQ(v, 5);
  EXPECT_NE(in.ReadInt(&v, 0, 10, "b").message().find("b is -1, out of range [0, 10]"), std::string::npos);
  EXPECT_NE(in.ReadInt(&v, 0, 10, "c").message().find("not an integer"), std::string::npos);
}

TEST(ParseNumberTest, AcceptsLeadingPlusAndExponents) {
  double d = 0;
  EXPECT_TRUE(ParseDouble("+1.5e+2", &d));
  EXPECT_EQ(d, 150.0);
  EXPECT_TRUE(ParseDouble("-0.25", &d));
  EXPECT_EQ(d, -0.25);
  EXPECT_FALSE(ParseDouble("1.5x", &d));
  EXPECT_FALSE(ParseDouble("", &d));
  EXPECT_FALSE(ParseDouble("+", &d));
  std::int64_t i = 0;
  EXPECT_TRUE(ParseInt("+42", &i));
  EXPECT_EQ(i, 42);
  EXPECT_FALSE(ParseInt("4.2", &i));
}

}  // namespace
}  // namespace shapedb::engine
