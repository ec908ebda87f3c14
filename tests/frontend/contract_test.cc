// The one contract (issue 35): every record and option struct, set field by field to values
// other than its defaults (frontend/samples.h), comes back unchanged through every form a front
// end gives it: the JSON the command line and the server print and read, the request parameters
// the server takes, and the command line's flags. Each description covering its struct's every
// member is checked at compile time (api/fields.cc); the Python module's round trip is
// tests/python/test_contract.py.
#include <gtest/gtest.h>

#include <set>
#include <string>
#include <vector>

#include "cli/flags.h"
#include "frontend/json.h"
#include "frontend/params.h"
#include "frontend/samples.h"

namespace shapedb::frontend {
namespace {

template <class S>
void ExpectJsonRoundTrip() {
  const S sample = NonDefaultOf<S>();
  EXPECT_FALSE(SameValue(sample, S{})) << fields::Description<S>::kName << ": the sample is the default";
  const nlohmann::json j = ToJson(sample);
  // Every field is there, under its own name.
  fields::Description<S>::Fields([&](const auto& f) {
    if (!f.Has(fields::kProgramOnly)) {
      EXPECT_TRUE(j.contains(std::string(f.name))) << fields::Description<S>::kName << "." << f.name;
    }
  });
  S back{};
  const Status read = FromJson(nlohmann::json::parse(Dump(j, -1)), &back);
  ASSERT_TRUE(read.ok()) << fields::Description<S>::kName << ": " << read.ToString();
  EXPECT_TRUE(SameValue(sample, back)) << fields::Description<S>::kName << ": " << Dump(j, -1) << "\nread back as "
                                       << Dump(ToJson(back), -1);
}

TEST(ContractTest, EveryStructComesBackFromItsJsonFieldForField) {
  fields::ForEachDescribed([]<class S>(std::type_identity<S>) { ExpectJsonRoundTrip<S>(); });
}

TEST(ContractTest, JsonRefusesUnknownFieldsAndWrongTypesByName) {
  QueryOptions o;
  Status s = FromJson(nlohmann::json{{"top", 3}, {"topp", 4}}, &o);
  EXPECT_TRUE(s.IsInvalidArgument());
  EXPECT_NE(s.message().find("topp"), std::string::npos) << s.ToString();
  s = FromJson(nlohmann::json{{"top", "three"}}, &o);
  EXPECT_TRUE(s.IsInvalidArgument());
  EXPECT_NE(s.message().find("top"), std::string::npos) << s.ToString();
  MeshInfo m;
  s = FromJson(nlohmann::json{{"stats", {{"center", {1, 2}}}}}, &m);
  EXPECT_TRUE(s.IsInvalidArgument()) << "a 3-vector of two numbers";
}

// The option structs as words: every request parameter and every flag, formatted from the
// sample and parsed back.
template <class S>
std::multimap<std::string, std::string> ParamsOf(S* sample) {
  std::multimap<std::string, std::string> params;
  fields::ForEachLeaf(sample, [&](const auto& f, const auto& get, unsigned presentation) {
    using M = typename std::decay_t<decltype(f)>::Member;
    if constexpr (!std::is_same_v<M, ProgressCallback>) {
      if (IsParameter(presentation)) params.emplace(std::string(f.name), FormatText(get()));
    }
  });
  return params;
}

template <class S>
void ExpectParamsRoundTrip() {
  S sample = NonDefaultOf<S>();
  const std::multimap<std::string, std::string> params = ParamsOf(&sample);
  S back{};
  const Status parsed = ParseParams(params, {}, &back);
  ASSERT_TRUE(parsed.ok()) << fields::Description<S>::kName << ": " << parsed.ToString();
  // What the server sets itself is not a parameter.
  fields::ForEachLeaf(&back, [&](const auto& f, const auto& get, unsigned presentation) {
    using M = typename std::decay_t<decltype(f)>::Member;
    if constexpr (!std::is_same_v<M, ProgressCallback>) {
      if (!IsParameter(presentation)) {
        M copy{};
        fields::ForEachLeaf(&sample, [&](const auto& g, const auto& get_sample, unsigned) {
          if constexpr (std::is_same_v<typename std::decay_t<decltype(g)>::Member, M>) {
            if (g.name == f.name) copy = get_sample();
          }
        });
        get() = copy;
      }
    }
  });
  EXPECT_TRUE(SameValue(sample, back)) << fields::Description<S>::kName;
}

template <class S>
void ExpectFlagsRoundTrip() {
  S sample = NonDefaultOf<S>();
  S back{};
  CLI::App app;
  cli::AddFlags(&app, &back);
  std::vector<std::string> args;
  fields::ForEachLeaf(&sample, [&](const auto& f, const auto& get, unsigned presentation) {
    using M = typename std::decay_t<decltype(f)>::Member;
    if ((presentation & (fields::kProgramOnly | fields::kNoFlag)) != 0) return;
    if constexpr (std::is_same_v<M, bool>) {
      const bool def = !get();  // the sample flips every bool
      args.push_back(get() ? cli::FlagOf(f.name) : "--no-" + cli::FlagOf(f.name).substr(2));
      (void)def;
    } else if constexpr (!std::is_same_v<M, ProgressCallback>) {
      args.push_back(cli::FlagOf(f.name));
      args.push_back(FormatText(get()));
    }
  });
  std::vector<const char*> argv{"test"};
  for (const std::string& a : args) argv.push_back(a.c_str());
  ASSERT_NO_THROW(app.parse(static_cast<int>(argv.size()), argv.data())) << fields::Description<S>::kName;
  EXPECT_TRUE(SameValue(sample, back)) << fields::Description<S>::kName;
}

TEST(ContractTest, EveryOptionComesBackFromItsRequestParameterAndItsFlag) {
  fields::ForEachOptions([]<class S>(std::type_identity<S>) {
    ExpectParamsRoundTrip<S>();
    ExpectFlagsRoundTrip<S>();
  });
}

TEST(ContractTest, ParametersAndFlagsAreTheFieldsOwnNames) {
  const std::vector<std::string> names = ParamNames<InsertOptions>();
  EXPECT_EQ(names, (std::vector<std::string>{"name", "class", "create_class", "sync"}));
  EXPECT_EQ(cli::FlagOf("max_target_features"), "--max-target-features");
  EXPECT_EQ(ParamNames<QueryOptions>().size(), fields::FieldCount<QueryOptions>());
}

}  // namespace
}  // namespace shapedb::frontend
