// Option structs as words, for the front ends that take them as text (the server's request
// parameters; the command line's flags take the same values, cli/flags.h): one syntax for
// every value type and the fields' own names and bounds (shapedb/fields.h), so that every
// front end takes every option the same way. And the server's tokens.
//
// Syntax: a bool is true, false, 1, 0 or nothing (true); a number as C++ reads it (finite); an
// enum its name; a list comma-separated; an optional value the value (absent: empty).
#pragma once

#include <charconv>
#include <cmath>
#include <cstdint>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <type_traits>
#include <vector>

#include <nlohmann/json.hpp>

#include "shapedb/fields.h"
#include "shapedb/shapedb.h"

namespace shapedb::frontend {

// The value `text` names, for the parameter or flag `name` (in the error).
template <class T>
[[nodiscard]] Status ParseText(std::string_view name, const std::string& text, T* out);
// The text ParseText reads back as `value`.
template <class T>
[[nodiscard]] std::string FormatText(const T& value);

namespace params_internal {

[[nodiscard]] Status Bad(std::string_view name, const std::string& text, const std::string& expected);

}  // namespace params_internal

template <class T>
Status ParseText(std::string_view name, const std::string& text, T* out) {
  using fields::internal::IsOptional;
  using fields::internal::IsVector;
  if constexpr (std::is_same_v<T, bool>) {
    if (text == "true" || text == "1" || text.empty()) {
      *out = true;
    } else if (text == "false" || text == "0") {
      *out = false;
    } else {
      return params_internal::Bad(name, text, "true, false, 1 or 0");
    }
  } else if constexpr (std::is_integral_v<T>) {
    const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), *out);
    if (ec != std::errc() || end != text.data() + text.size()) {
      return params_internal::Bad(name, text,
                                  std::is_unsigned_v<T> ? "a non-negative integer in range" : "an integer in range");
    }
  } else if constexpr (std::is_floating_point_v<T>) {
    // from_chars takes "inf" and "nan": a parameter is a finite number.
    const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), *out);
    if (ec != std::errc() || end != text.data() + text.size() || !std::isfinite(*out)) {
      return params_internal::Bad(name, text, "a finite number");
    }
  } else if constexpr (fields::NamedEnum<T>) {
    const std::optional<T> e = fields::ParseEnum<T>(text);
    if (!e) return params_internal::Bad(name, text, fields::JoinNames(fields::NamesOf<T>()));
    *out = *e;
  } else if constexpr (std::is_same_v<T, std::string>) {
    *out = text;
  } else if constexpr (IsOptional<T>::value) {
    typename T::value_type v{};
    SHAPEDB_RETURN_IF_ERROR(ParseText(name, text, &v));
    *out = std::move(v);
  } else if constexpr (IsVector<T>::value) {
    out->clear();
    if (text.empty()) return Status::OK();
    std::stringstream in(text);
    for (std::string item; std::getline(in, item, ',');) {
      typename T::value_type v{};
      SHAPEDB_RETURN_IF_ERROR(ParseText(name, item, &v));
      out->push_back(std::move(v));
    }
  } else {
    static_assert(sizeof(T) == 0, "no text form for this type");
  }
  return Status::OK();
}

template <class T>
std::string FormatText(const T& value) {
  using fields::internal::IsOptional;
  using fields::internal::IsVector;
  if constexpr (std::is_same_v<T, bool>) {
    return value ? "true" : "false";
  } else if constexpr (std::is_integral_v<T>) {
    return std::to_string(value);
  } else if constexpr (std::is_floating_point_v<T>) {
    return fields::NumberText(static_cast<double>(value));
  } else if constexpr (fields::NamedEnum<T>) {
    return std::string(fields::NameOf(value));
  } else if constexpr (std::is_same_v<T, std::string>) {
    return value;
  } else if constexpr (IsOptional<T>::value) {
    return value ? FormatText(*value) : std::string();
  } else if constexpr (IsVector<T>::value) {
    std::string out;
    for (std::size_t i = 0; i < value.size(); ++i) out += (i ? "," : "") + FormatText(value[i]);
    return out;
  } else {
    static_assert(sizeof(T) == 0, "no text form for this type");
  }
}

// Whether a field is a request parameter (every field of an option struct but those a program
// or the server sets).
[[nodiscard]] constexpr bool IsParameter(unsigned presentation) {
  return (presentation & (fields::kProgramOnly | fields::kNoParameter)) == 0;
}

// Every parameter of S (its leaf fields, fields::ForEachLeaf) by its own name from `params`; a
// name in `others` belongs to the request and is skipped, any other name is InvalidArgument;
// then every bound is checked (fields::Validate).
template <fields::Described S>
[[nodiscard]] Status ParseParams(const std::multimap<std::string, std::string>& params,
                                 const std::set<std::string>& others, S* out) {
  for (const auto& param : params) {
    // Named, not bound: a lambda may not capture a structured binding before C++20 (clang 14).
    const std::string& name = param.first;
    const std::string& value = param.second;
    if (others.count(name) > 0) continue;
    bool known = false;
    Status st;
    fields::ForEachLeaf(out, [&](const auto& f, const auto& get, unsigned presentation) {
      using M = typename std::decay_t<decltype(f)>::Member;
      if constexpr (!fields::internal::IsCallback<M>::value) {
        if (known || f.name != name || !IsParameter(presentation)) return;
        known = true;
        st = ParseText(name, value, &get());
      }
    });
    SHAPEDB_RETURN_IF_ERROR(st);
    if (!known) {
      return Status::InvalidArgument("unknown parameter '" + name + "' (" +
                                     std::string(fields::Description<S>::kWhat) + "s and the request's own)");
    }
  }
  return fields::Validate(*out);
}

// The parameters ParseParams takes for S, in order.
template <fields::Described S>
[[nodiscard]] std::vector<std::string> ParamNames() {
  S s{};
  std::vector<std::string> out;
  fields::ForEachLeaf(&s, [&](const auto& f, const auto&, unsigned presentation) {
    if (IsParameter(presentation)) out.emplace_back(f.name);
  });
  return out;
}

// The JSON schema (OpenAPI 3.0) of a parameter's text, by the type ParseText reads.
template <class T>
[[nodiscard]] nlohmann::json TextSchema() {
  using fields::internal::IsOptional;
  using fields::internal::IsVector;
  if constexpr (std::is_same_v<T, bool>) {
    return {{"type", "boolean"}};
  } else if constexpr (std::is_integral_v<T>) {
    return {{"type", "integer"}};
  } else if constexpr (std::is_floating_point_v<T>) {
    return {{"type", "number"}};
  } else if constexpr (fields::NamedEnum<T>) {
    nlohmann::json names = nlohmann::json::array();
    for (const auto& [value, name] : fields::EnumNames<T>::kNames) names.push_back(std::string(name));
    return {{"type", "string"}, {"enum", names}};
  } else if constexpr (std::is_same_v<T, std::string>) {
    return {{"type", "string"}};
  } else if constexpr (IsOptional<T>::value) {
    return TextSchema<typename T::value_type>();
  } else if constexpr (IsVector<T>::value) {
    return {{"type", "array"}, {"items", TextSchema<typename T::value_type>()}};
  } else {
    static_assert(sizeof(T) == 0, "no schema for this type");
  }
}

// The parameters ParseParams takes for S as OpenAPI query parameters: name, the field's help,
// its type, bounds, choices and default (the struct's own initializer), from the one
// description (fields.h), so that the published API cannot drift from what the server parses.
template <fields::Described S>
[[nodiscard]] nlohmann::json ParamSchemas() {
  S s{};
  nlohmann::json out = nlohmann::json::array();
  fields::ForEachLeaf(&s, [&](const auto& f, const auto& get, unsigned presentation) {
    using M = typename std::decay_t<decltype(f)>::Member;
    if constexpr (!fields::internal::IsCallback<M>::value) {
      if (!IsParameter(presentation)) return;
      nlohmann::json schema = TextSchema<M>();
      nlohmann::json& number = schema.contains("items") ? schema["items"] : schema;
      if (f.min != -fields::kUnbounded && f.min != -fields::kFinite) number["minimum"] = f.min;
      if (f.max != fields::kUnbounded && f.max != fields::kFinite) number["maximum"] = f.max;
      if (f.choices != nullptr) number["enum"] = f.choices();
      const auto& initial = get();
      if constexpr (std::is_arithmetic_v<M>) {
        schema["default"] = initial;
      } else if constexpr (fields::internal::IsVector<M>::value) {
        if (!initial.empty()) schema["default"] = nlohmann::json::parse("[" + FormatText(initial) + "]", nullptr, false);
        if (schema["default"].is_discarded()) schema.erase("default");
      } else {
        const std::string text = FormatText(initial);
        if (!text.empty()) schema["default"] = text;
      }
      nlohmann::json p = {{"name", std::string(f.name)}, {"in", "query"},
                          {"description", std::string(f.help)}, {"schema", schema}};
      if (schema["type"] == "array") {
        p["style"] = "form";
        p["explode"] = false;  // a comma-separated list
      }
      out.push_back(std::move(p));
    }
  });
  return out;
}

// Whether two tokens are equal, compared in fixed time (so that the time a refusal takes tells
// nothing about the token).
[[nodiscard]] bool SameToken(const std::string& a, const std::string& b);
// Whether an Authorization header's value is "Bearer <token>" with the server's token (never
// for an empty token): how the servers authorize writes.
[[nodiscard]] bool BearerTokenMatches(const std::string& authorization, const std::string& token);

}  // namespace shapedb::frontend
