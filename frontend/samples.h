// Values of the public records and option structs for the contract's round-trip tests: a sample
// with every field set to something other than its default (and within its bounds), made
// from the struct's description (shapedb/fields.h), and the equality of two values field by
// field. A field added to a struct is then set, carried through every front end and compared
// without a test naming it.
#pragma once

#include <algorithm>
#include <cmath>
#include <string>
#include <type_traits>

#include "shapedb/fields.h"

namespace shapedb::frontend {

template <fields::Described S>
[[nodiscard]] S NonDefaultOf(int salt = 0);

namespace samples_internal {

using fields::internal::EigenDense;
using fields::internal::IsStdArray;

// A number within [min, max] other than `avoid`.
inline double NumberIn(double min, double max, double avoid) {
  double lo = std::isfinite(min) ? min : -1000, hi = std::isfinite(max) && max < 1e300 ? max : lo + 1000;
  if (hi < lo) hi = lo;
  for (double f : {0.5, 0.25, 0.75, 0.125, 0.875}) {
    const double v = lo + f * (hi - lo);
    if (v != avoid) return v;
  }
  return lo == avoid ? hi : lo;
}

template <class T, class F>
T Sample(const F& f, const T& def, int salt);

template <class E, class F>
E SampleOf(const F& f, const E& def, int salt) {
  return Sample(f, def, salt);
}

template <class T, class F>
T Sample(const F& f, const T& def, int salt) {
  using fields::internal::IsOptional;
  using fields::internal::IsVector;
  if constexpr (std::is_same_v<T, bool>) {
    return !def;
  } else if constexpr (std::is_integral_v<T>) {
    const double v = NumberIn(std::is_unsigned_v<T> ? std::max(0.0, f.min) : f.min, f.max, static_cast<double>(def));
    T out = static_cast<T>(std::llround(v));
    if (out == def) out = static_cast<T>(def + 1);
    return out;
  } else if constexpr (std::is_floating_point_v<T>) {
    return static_cast<T>(NumberIn(f.min, f.max, static_cast<double>(def)) + 0.001 * salt);
  } else if constexpr (fields::NamedEnum<T>) {
    for (const auto& [v, name] : fields::EnumNames<T>::kNames) {
      if (v != def) return v;
    }
    return def;
  } else if constexpr (std::is_same_v<T, std::string>) {
    if (f.choices != nullptr) {
      for (const std::string& c : f.choices()) {
        if (c != def) return c;
      }
    }
    return def + "s" + std::to_string(salt) + std::string(f.name);
  } else if constexpr (std::is_same_v<T, Status>) {
    return Status::NotFound("sample " + std::string(f.name));
  } else if constexpr (IsOptional<T>::value) {
    using V = typename T::value_type;
    if constexpr (fields::Described<V>) {
      return NonDefaultOf<V>(salt);
    } else {
      return Sample(f, def ? *def : V{}, salt);
    }
  } else if constexpr (IsVector<T>::value) {
    using V = typename T::value_type;
    T out;
    for (int i = 0; i < 2; ++i) {
      if constexpr (fields::Described<V>) {
        out.push_back(NonDefaultOf<V>(salt + i));
      } else if constexpr (EigenDense<V>) {
        V m;
        const Eigen::Index rows = V::RowsAtCompileTime == Eigen::Dynamic ? 2 : V::RowsAtCompileTime;
        const Eigen::Index cols = V::ColsAtCompileTime == Eigen::Dynamic ? 3 : V::ColsAtCompileTime;
        m.resize(rows, cols);
        for (Eigen::Index k = 0; k < m.size(); ++k) m.data()[k] = static_cast<typename V::Scalar>(k + i + 1);
        out.push_back(m);
      } else {
        out.push_back(Sample(f, V{}, salt + i));
      }
    }
    return out;
  } else if constexpr (IsStdArray<T>::value) {
    T out;
    for (std::size_t i = 0; i < out.size(); ++i) out[i] = Sample(f, def[i], salt + static_cast<int>(i));
    return out;
  } else if constexpr (EigenDense<T>) {
    T m;
    const Eigen::Index rows = T::RowsAtCompileTime == Eigen::Dynamic ? 2 : T::RowsAtCompileTime;
    const Eigen::Index cols = T::ColsAtCompileTime == Eigen::Dynamic ? 3 : T::ColsAtCompileTime;
    m.resize(rows, cols);
    for (Eigen::Index k = 0; k < m.size(); ++k) m.data()[k] = static_cast<typename T::Scalar>(0.5 * static_cast<double>(k) + salt + 1);
    return m;
  } else if constexpr (fields::Described<T>) {
    return NonDefaultOf<T>(salt);
  } else {
    return def;  // a program's (callbacks): never presented
  }
}

}  // namespace samples_internal

// S with every field other than its default and within its bounds (lists of two, matrices of
// small shapes, nested structs sampled too); `salt` varies the values.
template <fields::Described S>
S NonDefaultOf(int salt) {
  S out{};
  const S def{};
  int i = salt;
  fields::Description<S>::Fields([&](const auto& f) {
    if (f.Has(fields::kProgramOnly)) return;
    out.*f.member = samples_internal::Sample(f, def.*f.member, ++i);
  });
  return out;
}

// Whether a and b hold equal values in every presented field (numbers exactly, NaN equal to
// NaN, matrices by shape and values, statuses by code and message).
template <class T>
[[nodiscard]] bool SameValue(const T& a, const T& b) {
  using fields::internal::IsOptional;
  using fields::internal::IsVector;
  using samples_internal::EigenDense;
  using samples_internal::IsStdArray;
  if constexpr (std::is_floating_point_v<T>) {
    return a == b || (std::isnan(a) && std::isnan(b));
  } else if constexpr (std::is_same_v<T, Status>) {
    return a.code() == b.code() && a.message() == b.message();
  } else if constexpr (IsOptional<T>::value) {
    return a.has_value() == b.has_value() && (!a || SameValue(*a, *b));
  } else if constexpr (IsVector<T>::value || IsStdArray<T>::value) {
    if (a.size() != b.size()) return false;
    for (std::size_t i = 0; i < a.size(); ++i) {
      if (!SameValue(a[i], b[i])) return false;
    }
    return true;
  } else if constexpr (EigenDense<T>) {
    if (a.rows() != b.rows() || a.cols() != b.cols()) return false;
    for (Eigen::Index k = 0; k < a.size(); ++k) {
      if (!SameValue(a.data()[k], b.data()[k])) return false;
    }
    return true;
  } else if constexpr (fields::Described<T>) {
    bool same = true;
    fields::Description<T>::Fields([&](const auto& f) {
      if (!f.Has(fields::kProgramOnly)) same = same && SameValue(a.*f.member, b.*f.member);
    });
    return same;
  } else if constexpr (requires { a == b; }) {
    return a == b;
  } else {
    return true;  // a program's (callbacks): never presented
  }
}

}  // namespace shapedb::frontend
