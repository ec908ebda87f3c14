// What the front ends print and read as JSON (the command line, the server, the sharded
// database's messages): every public record and option struct, written and read from its one
// description (shapedb/fields.h), and the rule that names a stored mesh by id or by name.
//
// A struct is an object keyed by its fields' names; a nested struct an object; a list an
// array; an enum its name; an optional value null when empty; a number that is not finite null;
// an Eigen vector an array of numbers and a matrix an array of rows; a Status {"code",
// "message"}. Fields a program sets (callbacks) are left out, fields marked so are left out
// while empty (QueryMatch::pairs) or null while empty (a class that is none).
#pragma once

#include <cmath>
#include <limits>
#include <string>
#include <type_traits>

#include <nlohmann/json.hpp>

#include "shapedb/fields.h"
#include "shapedb/shapedb.h"

namespace shapedb::frontend {

// The Status whose code is named `code` (Status::CodeName), with `message`; an unknown name is
// Internal.
[[nodiscard]] Status StatusOf(const std::string& code, const std::string& message);

namespace json_internal {

using fields::internal::EigenDense;
using fields::internal::IsStdArray;

template <class T>
nlohmann::json Write(const T& v);

template <class T>
bool IsEmpty(const T& v) {
  if constexpr (requires { v.empty(); }) {
    return v.empty();
  } else {
    return false;
  }
}

template <class T>
nlohmann::json Write(const T& v) {
  using fields::internal::IsOptional;
  using fields::internal::IsVector;
  if constexpr (std::is_same_v<T, bool> || std::is_integral_v<T>) {
    return v;
  } else if constexpr (std::is_floating_point_v<T>) {
    return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr);
  } else if constexpr (fields::NamedEnum<T>) {
    return std::string(fields::NameOf(v));
  } else if constexpr (std::is_same_v<T, std::string>) {
    return v;
  } else if constexpr (std::is_same_v<T, Status>) {
    return v.ok() ? nlohmann::json(nullptr)
                  : nlohmann::json{{"code", Status::CodeName(v.code())}, {"message", v.message()}};
  } else if constexpr (IsOptional<T>::value) {
    return v ? Write(*v) : nlohmann::json(nullptr);
  } else if constexpr (IsVector<T>::value || IsStdArray<T>::value) {
    nlohmann::json a = nlohmann::json::array();
    for (const auto& e : v) a.push_back(Write(e));
    return a;
  } else if constexpr (EigenDense<T>) {
    nlohmann::json a = nlohmann::json::array();
    if constexpr (T::RowsAtCompileTime == 1 || T::ColsAtCompileTime == 1) {
      for (Eigen::Index i = 0; i < v.size(); ++i) a.push_back(Write(v(i)));
    } else {
      for (Eigen::Index r = 0; r < v.rows(); ++r) {
        nlohmann::json row = nlohmann::json::array();
        for (Eigen::Index c = 0; c < v.cols(); ++c) row.push_back(Write(v(r, c)));
        a.push_back(std::move(row));
      }
    }
    return a;
  } else if constexpr (fields::Described<T>) {
    nlohmann::json j = nlohmann::json::object();
    fields::Description<T>::Fields([&](const auto& f) {
      using M = typename std::decay_t<decltype(f)>::Member;
      if constexpr (!fields::internal::IsCallback<M>::value) {
      if (f.Has(fields::kProgramOnly)) return;
      const auto& value = v.*f.member;
      if (f.Has(fields::kOmittedWhenEmpty) && IsEmpty(value)) return;
      if (f.Has(fields::kNullWhenEmpty) && IsEmpty(value)) {
        j[std::string(f.name)] = nullptr;
        return;
      }
      j[std::string(f.name)] = Write(value);
      }
    });
    return j;
  } else {
    static_assert(sizeof(T) == 0, "no JSON form for this type");
  }
}

[[nodiscard]] Status JsonTypeError(const std::string& where, const char* expected);

template <class T>
Status Read(const nlohmann::json& j, const std::string& where, T* out);

template <class T>
Status Read(const nlohmann::json& j, const std::string& where, T* out) {
  using fields::internal::IsOptional;
  using fields::internal::IsVector;
  if constexpr (std::is_same_v<T, bool>) {
    if (!j.is_boolean()) return JsonTypeError(where, "true or false");
    *out = j.get<bool>();
  } else if constexpr (std::is_integral_v<T>) {
    if (!j.is_number_integer()) return JsonTypeError(where, "an integer");
    if constexpr (std::is_unsigned_v<T>) {
      if (!j.is_number_unsigned()) return JsonTypeError(where, "a non-negative integer");
      const auto v = j.get<std::uint64_t>();
      if (v > std::numeric_limits<T>::max()) return JsonTypeError(where, "an integer in range");
      *out = static_cast<T>(v);
    } else {
      const auto v = j.get<std::int64_t>();
      if (v < std::numeric_limits<T>::min() || v > std::numeric_limits<T>::max()) {
        return JsonTypeError(where, "an integer in range");
      }
      *out = static_cast<T>(v);
    }
  } else if constexpr (std::is_floating_point_v<T>) {
    if (j.is_null()) {
      *out = std::numeric_limits<T>::quiet_NaN();  // what Write makes of a number that is not finite
    } else if (j.is_number()) {
      *out = j.get<T>();
    } else {
      return JsonTypeError(where, "a number");
    }
  } else if constexpr (fields::NamedEnum<T>) {
    if (!j.is_string()) return JsonTypeError(where, "a name");
    const std::optional<T> e = fields::ParseEnum<T>(j.get<std::string>());
    if (!e) {
      return Status::InvalidArgument(where + ": '" + j.get<std::string>() + "' is not " +
                                     fields::JoinNames(fields::NamesOf<T>()));
    }
    *out = *e;
  } else if constexpr (std::is_same_v<T, std::string>) {
    if (j.is_null()) {
      out->clear();
    } else if (j.is_string()) {
      *out = j.get<std::string>();
    } else {
      return JsonTypeError(where, "a string");
    }
  } else if constexpr (std::is_same_v<T, Status>) {
    if (j.is_null()) {
      *out = Status::OK();
    } else {
      if (!j.is_object() || !j.contains("code") || !j.contains("message") || !j["code"].is_string() ||
          !j["message"].is_string()) {
        return JsonTypeError(where, "an error {\"code\", \"message\"}");
      }
      *out = StatusOf(j["code"].get<std::string>(), j["message"].get<std::string>());
    }
  } else if constexpr (IsOptional<T>::value) {
    if (j.is_null()) {
      out->reset();
    } else {
      typename T::value_type v{};
      SHAPEDB_RETURN_IF_ERROR(Read(j, where, &v));
      *out = std::move(v);
    }
  } else if constexpr (IsVector<T>::value) {
    if (!j.is_array()) return JsonTypeError(where, "an array");
    out->clear();
    out->resize(j.size());
    for (std::size_t i = 0; i < j.size(); ++i) {
      SHAPEDB_RETURN_IF_ERROR(Read(j[i], where + "[" + std::to_string(i) + "]", &(*out)[i]));
    }
  } else if constexpr (IsStdArray<T>::value) {
    if (!j.is_array() || j.size() != out->size()) return JsonTypeError(where, "an array of the right size");
    for (std::size_t i = 0; i < j.size(); ++i) {
      SHAPEDB_RETURN_IF_ERROR(Read(j[i], where + "[" + std::to_string(i) + "]", &(*out)[i]));
    }
  } else if constexpr (EigenDense<T>) {
    using Scalar = typename T::Scalar;
    if (!j.is_array()) return JsonTypeError(where, "an array");
    if constexpr (T::RowsAtCompileTime == 1 || T::ColsAtCompileTime == 1) {
      const auto n = static_cast<Eigen::Index>(j.size());
      if ((T::SizeAtCompileTime != Eigen::Dynamic && n != T::SizeAtCompileTime)) {
        return JsonTypeError(where, "an array of the right size");
      }
      out->resize(n);
      for (Eigen::Index i = 0; i < n; ++i) {
        Scalar s{};
        SHAPEDB_RETURN_IF_ERROR(Read(j[static_cast<std::size_t>(i)], where, &s));
        (*out)(i) = s;
      }
    } else {
      const auto rows = static_cast<Eigen::Index>(j.size());
      const Eigen::Index cols = rows == 0 ? (T::ColsAtCompileTime == Eigen::Dynamic ? 0 : T::ColsAtCompileTime)
                                          : static_cast<Eigen::Index>(j[0].is_array() ? j[0].size() : 0);
      if ((T::RowsAtCompileTime != Eigen::Dynamic && rows != T::RowsAtCompileTime) ||
          (T::ColsAtCompileTime != Eigen::Dynamic && cols != T::ColsAtCompileTime)) {
        return JsonTypeError(where, "a matrix of the right shape");
      }
      out->resize(rows, cols);
      for (Eigen::Index r = 0; r < rows; ++r) {
        const nlohmann::json& row = j[static_cast<std::size_t>(r)];
        if (!row.is_array() || static_cast<Eigen::Index>(row.size()) != cols) {
          return JsonTypeError(where, "a matrix whose rows have one length");
        }
        for (Eigen::Index c = 0; c < cols; ++c) {
          Scalar s{};
          SHAPEDB_RETURN_IF_ERROR(Read(row[static_cast<std::size_t>(c)], where, &s));
          (*out)(r, c) = s;
        }
      }
    }
  } else if constexpr (fields::Described<T>) {
    if (!j.is_object()) return JsonTypeError(where, "an object");
    Status st;
    std::size_t known = 0;
    fields::Description<T>::Fields([&](const auto& f) {
      using M = typename std::decay_t<decltype(f)>::Member;
      if constexpr (!fields::internal::IsCallback<M>::value) {
        if (!st.ok() || f.Has(fields::kProgramOnly)) return;
        const auto it = j.find(std::string(f.name));
        if (it == j.end()) return;  // absent: the default
        ++known;
        st = Read(*it, where.empty() ? std::string(f.name) : where + "." + std::string(f.name), &(out->*f.member));
      }
    });
    SHAPEDB_RETURN_IF_ERROR(st);
    if (known != j.size()) {
      for (const auto& item : j.items()) {
        const std::string key = item.key();
        bool named = false;
        fields::Description<T>::Fields([&](const auto& f) { named = named || f.name == key; });
        if (!named) {
          return Status::InvalidArgument((where.empty() ? std::string() : where + ": ") + "unknown field '" + key +
                                         "' of " + std::string(fields::Description<T>::kName));
        }
      }
    }
  } else {
    static_assert(sizeof(T) == 0, "no JSON form for this type");
  }
  return Status::OK();
}

}  // namespace json_internal

// The JSON of any public record or option struct (or of a value of a field's type).
template <class T>
[[nodiscard]] nlohmann::json ToJson(const T& value) {
  return json_internal::Write(value);
}

// The value `j` holds, as ToJson writes it: absent fields keep their defaults, an unknown field
// or a value of the wrong type is InvalidArgument naming it. Bounds are not checked here
// (fields::Validate does that).
template <class T>
[[nodiscard]] Status FromJson(const nlohmann::json& j, T* out) {
  return json_internal::Read(j, "", out);
}

// A mesh named by its numeric id (all digits) or else by its name.
[[nodiscard]] Result<MeshId> ResolveMesh(const Database& db, const std::string& id_or_name);

// id, name and class only (listings, and what a query was).
[[nodiscard]] nlohmann::json MeshSummaryJson(const MeshInfo& info);
// Per scale: the mean stored (or predicted) distinction over the mesh's points and its
// selected features, {"generation", "scales": [{"scale", "mean_distinction", "mean_predicted",
// "selected", "selected_by_prediction"}]}: the summary `shapedb show` prints.
[[nodiscard]] nlohmann::json MeshDistinctionSummaryJson(const MeshDistinction& distinction);
// Bytes of the regular files under path (a database directory), 0 where none can be read.
[[nodiscard]] std::uint64_t DirectoryBytes(const std::string& path);
// The state of a database: version, path, counts of meshes, classified meshes and classes,
// the descriptor configuration, PCA and distinction state, bytes on disk (what shapedb info
// and the server's /api/status print).
[[nodiscard]] Result<nlohmann::json> DatabaseInfoJson(const Database& db);
// {"ok", and the CheckReport's fields}.
[[nodiscard]] nlohmann::json CheckJson(const Status& status, const CheckReport& report);
// {"error": {"code": "<Status code name>", "message": "..."}}: every error the front ends report
// as JSON has this shape.
[[nodiscard]] nlohmann::json ErrorJson(const Status& status);

// j as text; bytes that are not UTF-8 (a name may hold any non-space bytes) become U+FFFD
// rather than making the writer throw. indent < 0: one line.
[[nodiscard]] std::string Dump(const nlohmann::json& j, int indent = 2);

}  // namespace shapedb::frontend
