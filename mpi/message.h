// The messages that carry a sharded database's calls between its ranks: every argument and
// result is a described struct (shapedb/fields.h) or a plain value, written field by field in
// the descriptions' order with the seam's byte codec (api/wire.h). A field added to a struct's
// description travels with no change here.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <type_traits>
#include <vector>

#include <Eigen/Core>

#include "api/wire.h"
#include "shapedb/fields.h"

namespace shapedb::mpi {

template <class T>
void Write(ByteWriter* w, const T& v) {
  using fields::internal::IsOptional;
  using fields::internal::IsVector;
  if constexpr (std::is_arithmetic_v<T> || std::is_enum_v<T>) {
    w->Put(v);
  } else if constexpr (std::is_same_v<T, std::string>) {
    w->PutString(v);
  } else if constexpr (std::is_same_v<T, Status>) {
    PutStatus(w, v);
  } else if constexpr (IsOptional<T>::value) {
    w->Put<std::uint8_t>(v ? 1 : 0);
    if (v) Write(w, *v);
  } else if constexpr (IsVector<T>::value || fields::internal::IsStdArray<T>::value) {
    w->Put<std::uint64_t>(v.size());
    for (const auto& x : v) Write(w, x);
  } else if constexpr (fields::internal::EigenDense<T>) {
    PutMatrix(w, v);
  } else if constexpr (fields::Described<T>) {
    fields::Description<T>::Fields([&](const auto& f) {
      using M = typename std::decay_t<decltype(f)>::Member;
      if constexpr (!fields::internal::IsCallback<M>::value) Write(w, v.*(f.member));
    });
  } else {
    static_assert(sizeof(T) == 0, "no message form for this type");
  }
}

template <class T>
[[nodiscard]] Status Read(ByteReader* r, T* v) {
  using fields::internal::IsOptional;
  using fields::internal::IsVector;
  if constexpr (std::is_arithmetic_v<T> || std::is_enum_v<T>) {
    return r->Get(v);
  } else if constexpr (std::is_same_v<T, std::string>) {
    return r->GetString(v);
  } else if constexpr (std::is_same_v<T, Status>) {
    return GetStatus(r, v);
  } else if constexpr (IsOptional<T>::value) {
    std::uint8_t has = 0;
    SHAPEDB_RETURN_IF_ERROR(r->Get(&has));
    if (!has) {
      v->reset();
      return Status::OK();
    }
    v->emplace();
    return Read(r, &**v);
  } else if constexpr (IsVector<T>::value) {
    std::uint64_t n = 0;
    SHAPEDB_RETURN_IF_ERROR(r->Get(&n));
    if (n > (std::uint64_t{1} << 32)) return Status::Corruption("a message's list is too long");
    v->clear();
    for (std::uint64_t i = 0; i < n; ++i) {
      v->emplace_back();
      SHAPEDB_RETURN_IF_ERROR(Read(r, &v->back()));
    }
    return Status::OK();
  } else if constexpr (fields::internal::IsStdArray<T>::value) {
    std::uint64_t n = 0;
    SHAPEDB_RETURN_IF_ERROR(r->Get(&n));
    if (n != v->size()) return Status::Corruption("a message's array has another length");
    for (auto& x : *v) SHAPEDB_RETURN_IF_ERROR(Read(r, &x));
    return Status::OK();
  } else if constexpr (fields::internal::EigenDense<T>) {
    Eigen::Matrix<typename T::Scalar, Eigen::Dynamic, Eigen::Dynamic> m;
    SHAPEDB_RETURN_IF_ERROR(GetMatrix(r, &m));
    if ((T::RowsAtCompileTime != Eigen::Dynamic && m.rows() != T::RowsAtCompileTime) ||
        (T::ColsAtCompileTime != Eigen::Dynamic && m.cols() != T::ColsAtCompileTime)) {
      return Status::Corruption("a message's matrix has another shape");
    }
    *v = m;
    return Status::OK();
  } else if constexpr (fields::Described<T>) {
    Status s = Status::OK();
    fields::Description<T>::Fields([&](const auto& f) {
      using M = typename std::decay_t<decltype(f)>::Member;
      if constexpr (!fields::internal::IsCallback<M>::value) {
        if (s.ok()) s = Read(r, &(v->*(f.member)));
      }
    });
    return s;
  } else {
    static_assert(sizeof(T) == 0, "no message form for this type");
  }
}

// A call's arguments (or a result's value) in one message.
template <class... T>
[[nodiscard]] std::string Pack(const T&... v) {
  ByteWriter w;
  (Write(&w, v), ...);
  return w.Take();
}

template <class... T>
[[nodiscard]] Status Unpack(const std::string& bytes, T*... v) {
  ByteReader r(bytes);
  Status s = Status::OK();
  ((s = s.ok() ? Read(&r, v) : s), ...);
  if (s.ok() && !r.done()) return Status::Corruption("a message is longer than its fields");
  return s;
}

// A result as one message: its status, then its value when OK.
template <class T>
[[nodiscard]] std::string PackResult(const Result<T>& result) {
  ByteWriter w;
  PutStatus(&w, result.status());
  if (result.ok()) Write(&w, *result);
  return w.Take();
}

[[nodiscard]] inline std::string PackStatus(const Status& status) {
  ByteWriter w;
  PutStatus(&w, status);
  return w.Take();
}

template <class T>
[[nodiscard]] Result<T> UnpackResult(const std::string& bytes) {
  ByteReader r(bytes);
  Status s;
  SHAPEDB_RETURN_IF_ERROR(GetStatus(&r, &s));
  SHAPEDB_RETURN_IF_ERROR(s);
  T v{};
  SHAPEDB_RETURN_IF_ERROR(Read(&r, &v));
  if (!r.done()) return Status::Corruption("a result is longer than its fields");
  return v;
}

[[nodiscard]] inline Status UnpackStatus(const std::string& bytes) {
  ByteReader r(bytes);
  Status s;
  SHAPEDB_RETURN_IF_ERROR(GetStatus(&r, &s));
  return s;
}

}  // namespace shapedb::mpi
