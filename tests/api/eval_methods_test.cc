// The grammar of the evaluation's method names (api/eval_methods.h): every documented name
// parses into the settings it stands for, and every bad one is a clear InvalidArgument that
// names it, never an exception (regression: "pds-f99999999999" used to abort the CLI with an
// uncaught std::out_of_range from std::stoi).
#include "api/eval_methods.h"

#include <string>

#include <gtest/gtest.h>

namespace shapedb {
namespace {

MatchingMethod Parse(const std::string& name) {
  Result<MatchingMethod> m = ParseMatchingMethod(name);
  EXPECT_TRUE(m.ok()) << name << ": " << m.status().ToString();
  return m.ok() ? *m : MatchingMethod{};
}

TEST(EvalMethodsTest, GlobalAndLocalMethods) {
  for (const char* g : {"ghsd", "d2", "shells"}) {
    const MatchingMethod m = Parse(g);
    EXPECT_EQ(m.kind, MatchingMethod::Kind::kGlobal);
    EXPECT_EQ(m.global, g);
  }
  MatchingMethod m = Parse("local-l2");
  EXPECT_EQ(m.kind, MatchingMethod::Kind::kLocalL2);
  EXPECT_EQ(m.targets, "all");
  EXPECT_EQ(m.scale, 1.0);
  m = Parse("local-l2-distinct@0.5");
  EXPECT_EQ(m.targets, "distinct");
  EXPECT_EQ(m.scale, 0.5);
  EXPECT_EQ(Parse("local-l2-random").targets, "random");
  EXPECT_EQ(Parse("local-l2-likely@2").scale, 2.0);
}

TEST(EvalMethodsTest, PdsSuffixesSetTheQueryOptionsTheyName) {
  const QueryOptions defaults;
  MatchingMethod m = Parse("pds");
  EXPECT_EQ(m.kind, MatchingMethod::Kind::kPds);
  EXPECT_TRUE(m.pds.distinct);
  EXPECT_TRUE(m.pds.use_rank);
  EXPECT_FALSE(m.pds.fast);
  EXPECT_TRUE(m.pds.scales.empty());
  EXPECT_EQ(m.pds.max_target_features, -1);
  EXPECT_EQ(m.pds.max_rank, defaults.max_rank);

  m = Parse("pds-nodistinct-l2-scale1");
  EXPECT_FALSE(m.pds.distinct);
  EXPECT_FALSE(m.pds.use_rank);
  EXPECT_EQ(m.pds.scales, std::vector<double>{1.0});

  EXPECT_FALSE(m.descriptor.has_value()) << "the evaluation's descriptor";
  EXPECT_EQ(Parse("pds-hsd").descriptor, DescriptorType::kHsd);
  m = Parse("pds-fsd-f10");
  EXPECT_EQ(m.descriptor, DescriptorType::kFsd);
  EXPECT_EQ(m.pds.max_target_features, 10) << "-fsd is not -f<N>";
  m = Parse("pds-gamma1-hsd-miss0.5");
  EXPECT_EQ(m.descriptor, DescriptorType::kHsd);
  EXPECT_EQ(m.pds.gamma_rank, 1.0);
  EXPECT_EQ(m.pds.missing_cost, 0.5);

  m = Parse("pds-rtd64-c32");
  EXPECT_EQ(m.pds.rtd_sample, 64);
  EXPECT_EQ(m.pds.rtd_sample_from, 0) << "-rtd<N> always samples";
  EXPECT_EQ(m.pds.candidates, 32);
  EXPECT_EQ(Parse("pds").pds.rtd_sample_from, defaults.rtd_sample_from);

  m = Parse("pds-fast");
  EXPECT_TRUE(m.pds.fast);
  EXPECT_EQ(m.pds.fast_features, defaults.fast_features);  // the one default, not a literal
  m = Parse("pds-fast64-f10");
  EXPECT_TRUE(m.pds.fast);
  EXPECT_EQ(m.pds.fast_features, 64);
  EXPECT_EQ(m.pds.max_target_features, 10);
  m = Parse("pds-f0-maxrank128");
  EXPECT_EQ(m.pds.max_target_features, 0);
  EXPECT_EQ(m.pds.max_rank, 128);
  m = Parse("pds-maxrank64.5-l2");
  EXPECT_EQ(m.pds.max_rank, 64.5);
  EXPECT_FALSE(m.pds.use_rank);
  // The candidate stage.
  EXPECT_FALSE(Parse("pds").pds.exhaustive);
  EXPECT_TRUE(Parse("pds-exhaustive").pds.exhaustive);
  m = Parse("pds-c64-cn16-cp0");
  EXPECT_EQ(m.pds.candidates, 64);
  EXPECT_EQ(m.pds.candidate_neighbors, 16);
  EXPECT_EQ(m.pds.candidate_probes, 0);
  EXPECT_EQ(Parse("pds-cp3").pds.candidates, defaults.candidates);
  m = Parse("pds-k2-maxrank64");
  EXPECT_EQ(m.pds.k, 2);
  EXPECT_EQ(m.pds.max_rank, 64);
  EXPECT_EQ(Parse("pds").pds.k, defaults.k);
  // The rank cost's weight and exponent, and the distinction weight.
  m = Parse("pds-alpha0.001-gamma2-dw0.5");
  EXPECT_EQ(m.pds.alpha_rank, 0.001);
  EXPECT_EQ(m.pds.gamma_rank, 2);
  EXPECT_EQ(m.pds.distinction_weight, 0.5);
  EXPECT_EQ(m.pds.max_rank, defaults.max_rank);
  m = Parse("pds-dw1-k2");
  EXPECT_EQ(m.pds.distinction_weight, 1);
  EXPECT_EQ(m.pds.k, 2);
  EXPECT_EQ(Parse("pds").pds.distinction_weight, defaults.distinction_weight);
  EXPECT_EQ(defaults.distinction_weight, 0);
  m = Parse("pds-radius0.3-normal0.2-length0.35-orient0.5-spacing0.25-l2");
  EXPECT_EQ(m.pds.max_radius, 0.3);
  EXPECT_EQ(m.pds.max_normal, 0.2);
  EXPECT_EQ(m.pds.max_length, 0.35);
  EXPECT_EQ(m.pds.max_orientation, 0.5);
  EXPECT_EQ(m.pds.min_length, 0.25);
  EXPECT_FALSE(m.pds.use_rank);
  m = Parse("pds-gamma1-miss0.7");
  EXPECT_EQ(m.pds.missing_cost, 0.7);
  EXPECT_EQ(m.pds.gamma_rank, 1);
  EXPECT_EQ(Parse("pds").pds.missing_cost, defaults.missing_cost);
  // -sw: one weight per scale, colon-separated, to the next suffix.
  m = Parse("pds-sw0.5:1:1:2-fsd");
  EXPECT_EQ(m.pds.scale_weights, (std::vector<double>{0.5, 1, 1, 2}));
  EXPECT_EQ(m.descriptor, DescriptorType::kFsd);
  EXPECT_EQ(Parse("pds-sw0").pds.scale_weights, (std::vector<double>{0}));
  EXPECT_TRUE(Parse("pds").pds.scale_weights.empty());
}

TEST(EvalMethodsTest, BadNamesAreInvalidArgumentNamingTheMethod) {
  for (const char* name : {"pds-f99999999999",
                           "pds-fast99999999999999999999",
                           "pds-fast0",
                           "pds-f-1",
                           "pds-maxrank",
                           "pds-maxrankx",
                           "pds-maxrank1e999",
                           "pds-dw1.5",
                           "pds-dw",
                           "pds-gammax",
                           "pds-alpha-k2",
                           "pds-bogus",
                           "pds-c0",
                           "pds-k0",
                           "pds-k17",
                           "pds-k",
                           "pds-cn0",
                           "pds-c",
                           "pds-cx",
                           "pds-c99999999999",
                           "pds-l2-",
                           "pdsx",
                           "pds-fastx",
                           "pds-hsd-fsd",
                           "pds-both-both",
                           "pds-joint-both",
                           "pds-fsd-joint",
                           "pds-joint-sdx",
                           "pds-joint0",
                           "pds-joint0.5x",
                           "pds-jointx",
                           "pds-fsdx",
                           "pds-sw",
                           "pds-sw1:",
                           "pds-sw1::2",
                           "pds-sw1:x",
                           "pds-sw:1",
                           "local-l2@",
                           "local-l2@abc",
                           "local-l2@-1",
                           "ghsd@1",
                           "nonsense",
                           ""}) {
    const Result<MatchingMethod> m = ParseMatchingMethod(name);
    ASSERT_FALSE(m.ok()) << name;
    EXPECT_TRUE(m.status().IsInvalidArgument()) << name << ": " << m.status().ToString();
    EXPECT_NE(m.status().message().find("'" + std::string(name)), std::string::npos) << m.status().ToString();
  }
  const Result<MatchingMethod> big = ParseMatchingMethod("pds-f99999999999");
  EXPECT_NE(big.status().message().find("out of range"), std::string::npos) << big.status().ToString();
}

}  // namespace
}  // namespace shapedb
