// The request parameters both servers parse (frontend/params.h): every query option by its own
// name, the request's own names skipped, anything else refused with the name in the message;
// and the bearer token check.
#include "frontend/params.h"

#include <gtest/gtest.h>

namespace shapedb::frontend {
namespace {

TEST(ParamsTest, QueryParametersSetTheirOptionsAndOthersAreSkipped) {
  QueryOptions o;
  const std::multimap<std::string, std::string> params{
      {"id", "17"},          {"top", "7"},           {"exhaustive", "1"},     {"candidates", "12"},
      {"max_rank", "32.5"},  {"scales", "0.5,1"},    {"within_ids", "3,4"},   {"fast", ""},
      {"scale_weights", "1,0.5,0,2"}, {"format", "off"}};
  ASSERT_TRUE(ParseParams(params, {"id", "format"}, &o).ok());
  EXPECT_EQ(o.top, 7);
  EXPECT_TRUE(o.exhaustive);
  EXPECT_EQ(o.candidates, 12);
  EXPECT_EQ(o.max_rank, 32.5);
  EXPECT_EQ(o.scales, (std::vector<double>{0.5, 1.0}));
  EXPECT_EQ(o.scale_weights, (std::vector<double>{1, 0.5, 0, 2}));
  EXPECT_EQ(o.within_ids, (std::vector<MeshId>{3, 4}));
  EXPECT_TRUE(o.fast);
}

TEST(ParamsTest, UnknownNamesAndBadValuesAreRefusedByName) {
  QueryOptions o;
  Status s = ParseParams({{"format", "off"}}, {"id"}, &o);
  EXPECT_TRUE(s.IsInvalidArgument());
  EXPECT_NE(s.ToString().find("format"), std::string::npos) << s.ToString();
  s = ParseParams({{"top", "ten"}}, {}, &o);
  EXPECT_TRUE(s.IsInvalidArgument());
  EXPECT_NE(s.ToString().find("top"), std::string::npos) << s.ToString();
  EXPECT_TRUE(ParseParams({{"top", "0"}}, {}, &o).IsInvalidArgument());
  EXPECT_TRUE(ParseParams({{"exhaustive", "maybe"}}, {}, &o).IsInvalidArgument());
  EXPECT_TRUE(ParseParams({{"max_rank", "nan"}}, {}, &o).IsInvalidArgument());
  EXPECT_TRUE(ParseParams({{"within_ids", "1,-2"}}, {}, &o).IsInvalidArgument());
  EXPECT_TRUE(ParseParams({{"scale_weights", "1,x"}}, {}, &o).IsInvalidArgument());
  // Every option's documented range holds on the server's path too (the report's
  // alpha_rank=1e308 once returned a ranking of null costs).
  EXPECT_TRUE(ParseParams({{"alpha_rank", "1e308"}}, {}, &o).IsInvalidArgument());
  EXPECT_TRUE(ParseParams({{"alpha_rank", "-1"}}, {}, &o).IsInvalidArgument());
}

TEST(ParamsTest, OnlyTheServersBearerTokenMatches) {
  EXPECT_TRUE(BearerTokenMatches("Bearer secret", "secret"));
  EXPECT_FALSE(BearerTokenMatches("Bearer secre", "secret"));
  EXPECT_FALSE(BearerTokenMatches("Bearer secrets", "secret"));
  EXPECT_FALSE(BearerTokenMatches("secret", "secret"));
  EXPECT_FALSE(BearerTokenMatches("Basic secret", "secret"));
  EXPECT_FALSE(BearerTokenMatches("Bearer ", ""));  // no token: nothing matches
  EXPECT_TRUE(SameToken("abc", "abc"));
  EXPECT_FALSE(SameToken("abc", "abd"));
  EXPECT_FALSE(SameToken("abc", "ab"));
}

}  // namespace
}  // namespace shapedb::frontend
