// The command line's flags of an option struct, made from its description (shapedb/fields.h):
// every field that holds a value is --name with '_' turned to '-', taking the text syntax of
// request parameters (frontend/params.h: a list comma-separated, an enum by name) and checked
// against the field's bounds as it is parsed; a bool that is true by default is turned off
// with --no-name. Help texts and defaults are the description's and the struct's.
#pragma once

#include <map>
#include <set>
#include <string>
#include <string_view>
#include <vector>

#include <CLI/CLI.hpp>

#include "frontend/params.h"
#include "shapedb/fields.h"

namespace shapedb::cli {

// The flag of a field name: "max_rank" -> "--max-rank".
[[nodiscard]] inline std::string FlagOf(std::string_view field) {
  std::string flag = "--" + std::string(field);
  for (std::size_t i = 2; i < flag.size(); ++i) flag[i] = flag[i] == '_' ? '-' : flag[i];
  return flag;
}

namespace flags_internal {

template <class T>
std::string TypeName() {
  using fields::internal::IsOptional;
  using fields::internal::IsVector;
  if constexpr (std::is_same_v<T, bool>) {
    return "";
  } else if constexpr (std::is_integral_v<T>) {
    return std::is_unsigned_v<T> ? "UINT" : "INT";
  } else if constexpr (std::is_floating_point_v<T>) {
    return "FLOAT";
  } else if constexpr (fields::NamedEnum<T>) {
    std::string out;
    for (const std::string& n : fields::NamesOf<T>()) out += (out.empty() ? "" : "|") + n;
    return out;
  } else if constexpr (IsOptional<T>::value) {
    return TypeName<typename T::value_type>();
  } else if constexpr (IsVector<T>::value) {
    return TypeName<typename T::value_type>() + ",...";
  } else {
    return "TEXT";
  }
}

}  // namespace flags_internal

// Adds a flag to `app` for every leaf field of *options (fields::ForEachLeaf) that is a flag and
// not named in `skip`, each setting its member of *options when given; in option group `group`
// when one is named. Returns them, by field name.
template <fields::Described S>
std::vector<std::pair<std::string, CLI::Option*>> AddFlags(CLI::App* app, S* options,
                                                           const std::set<std::string_view>& skip = {},
                                                           const std::string& group = "") {
  std::vector<std::pair<std::string, CLI::Option*>> added;
  // What help shows as each default: the values *options holds, read from a copy (reading a
  // nested optional struct's field engages it, which the options themselves must not).
  S copy = *options;
  std::map<std::string, std::string> shown;
  fields::ForEachLeaf(&copy, [&](const auto& f, const auto& get, unsigned) {
    using M = typename std::decay_t<decltype(f)>::Member;
    if constexpr (!std::is_same_v<M, bool> && !std::is_same_v<M, ProgressCallback>) {
      shown[std::string(f.name)] = frontend::FormatText(get());
    }
  });
  fields::ForEachLeaf(options, [&](const auto& f, const auto& get, unsigned presentation) {
    if ((presentation & (fields::kProgramOnly | fields::kNoFlag)) != 0 || skip.count(f.name) > 0) return;
    using M = typename std::decay_t<decltype(f)>::Member;
    const std::string name(f.name);
    const std::string help(f.help);
    CLI::Option* o = nullptr;
    if constexpr (std::is_same_v<M, ProgressCallback>) {
      return;  // a program's (kProgramOnly; never reached)
    } else if constexpr (std::is_same_v<M, bool>) {
      bool current = false;
      fields::ForEachLeaf(&copy, [&](const auto& g, const auto& get_copy, unsigned) {
        if constexpr (std::is_same_v<typename std::decay_t<decltype(g)>::Member, bool>) {
          if (g.name == f.name) current = get_copy();
        }
      });
      const std::string spec = current ? FlagOf(name) + ",!" + "--no-" + FlagOf(name).substr(2) : FlagOf(name);
      o = app->add_flag_function(spec, [get](std::int64_t count) { get() = count > 0; }, help);
    } else if constexpr (fields::internal::IsVector<M>::value) {
      o = app->add_option_function<std::vector<std::string>>(
          FlagOf(name),
          [get, f, name](const std::vector<std::string>& texts) {
            M value;
            for (const std::string& text : texts) {
              M part;
              const Status s = frontend::ParseText(name, text, &part);
              if (!s.ok()) throw CLI::ValidationError(FlagOf(name), s.message());
              value.insert(value.end(), part.begin(), part.end());
            }
            const Status bounds = fields::internal::CheckValue("option", f, value);
            if (!bounds.ok()) throw CLI::ValidationError(FlagOf(name), bounds.message());
            get() = std::move(value);
          },
          help);
      o->delimiter(',');
      o->allow_extra_args(false);
      o->type_name(flags_internal::TypeName<M>());
    } else {
      o = app->add_option_function<std::string>(
          FlagOf(name),
          [get, f, name](const std::string& text) {
            M value{};
            const Status s = frontend::ParseText(name, text, &value);
            if (!s.ok()) throw CLI::ValidationError(FlagOf(name), s.message());
            const Status bounds = fields::internal::CheckValue("option", f, value);
            if (!bounds.ok()) throw CLI::ValidationError(FlagOf(name), bounds.message());
            get() = std::move(value);
          },
          help);
      o->type_name(flags_internal::TypeName<M>());
    }
    if constexpr (!std::is_same_v<M, bool>) {
      if (!shown[name].empty()) o->default_str(shown[name]);
    }
    if (!group.empty()) o->group(group);
    added.emplace_back(name, o);
  });
  return added;
}

// Whether any of the flags was given on the command line.
[[nodiscard]] inline bool AnyGiven(const std::vector<std::pair<std::string, CLI::Option*>>& flags) {
  for (const auto& f : flags) {
    if (f.second->count() > 0) return true;
  }
  return false;
}

}  // namespace shapedb::cli
