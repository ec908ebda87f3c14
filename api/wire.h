// The bytes the shards of a database exchange through the seam (api/shards.h): plain values,
// vectors, strings, statuses and dense matrices in the machine's byte order (every shard runs
// the same build). A reader checks every length against what is left, so that a malformed
// message is Corruption, never a crash. Part of the seam: mpi/ frames its messages with it.
#pragma once

#include <cstdint>
#include <cstring>
#include <string>
#include <type_traits>
#include <vector>

#include <Eigen/Core>

#include "shapedb/status.h"

namespace shapedb {

class ByteWriter {
 public:
  template <typename T>
  void Put(const T& v) {
    static_assert(std::is_trivially_copyable_v<T>);
    out_.append(reinterpret_cast<const char*>(&v), sizeof(T));
  }
  template <typename T>
  void PutVector(const std::vector<T>& v) {
    static_assert(std::is_trivially_copyable_v<T>);
    Put<std::uint64_t>(v.size());
    out_.append(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(T));
  }
  void PutString(const std::string& s) {
    Put<std::uint64_t>(s.size());
    out_.append(s);
  }
  [[nodiscard]] std::string Take() { return std::move(out_); }

 private:
  std::string out_;
};

class ByteReader {
 public:
  explicit ByteReader(const std::string& bytes) : bytes_(bytes) {}
  template <typename T>
  [[nodiscard]] Status Get(T* v) {
    static_assert(std::is_trivially_copyable_v<T>);
    if (bytes_.size() - at_ < sizeof(T)) return Truncated();
    std::memcpy(v, bytes_.data() + at_, sizeof(T));
    at_ += sizeof(T);
    return Status::OK();
  }
  template <typename T>
  [[nodiscard]] Status GetVector(std::vector<T>* v) {
    std::uint64_t n = 0;
    SHAPEDB_RETURN_IF_ERROR(Get(&n));
    if (n > (bytes_.size() - at_) / sizeof(T)) return Truncated();
    v->resize(n);
    if (n > 0) std::memcpy(v->data(), bytes_.data() + at_, n * sizeof(T));
    at_ += n * sizeof(T);
    return Status::OK();
  }
  [[nodiscard]] Status GetString(std::string* s) {
    std::uint64_t n = 0;
    SHAPEDB_RETURN_IF_ERROR(Get(&n));
    if (n > bytes_.size() - at_) return Truncated();
    *s = bytes_.substr(at_, n);
    at_ += n;
    return Status::OK();
  }
  [[nodiscard]] bool done() const { return at_ == bytes_.size(); }

 private:
  static Status Truncated() { return Status::Corruption("a message from another shard is truncated"); }
  const std::string& bytes_;
  std::size_t at_ = 0;
};

// A dense matrix (its shape, then its values row by row) into bytes and back.
template <typename Matrix>
void PutMatrix(ByteWriter* w, const Matrix& m) {
  w->Put<std::uint64_t>(static_cast<std::uint64_t>(m.rows()));
  w->Put<std::uint64_t>(static_cast<std::uint64_t>(m.cols()));
  using T = typename Matrix::Scalar;
  std::vector<T> v(static_cast<std::size_t>(m.size()));
  Eigen::Map<Eigen::Matrix<T, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(v.data(), m.rows(), m.cols()) = m;
  w->PutVector(v);
}

template <typename Matrix>
[[nodiscard]] Status GetMatrix(ByteReader* r, Matrix* m) {
  std::uint64_t rows = 0, cols = 0;
  using T = typename Matrix::Scalar;
  std::vector<T> v;
  SHAPEDB_RETURN_IF_ERROR(r->Get(&rows));
  SHAPEDB_RETURN_IF_ERROR(r->Get(&cols));
  SHAPEDB_RETURN_IF_ERROR(r->GetVector(&v));
  if (v.size() != rows * cols) return Status::Corruption("a matrix from another shard is malformed");
  *m = Eigen::Map<const Eigen::Matrix<T, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
      v.data(), static_cast<Eigen::Index>(rows), static_cast<Eigen::Index>(cols));
  return Status::OK();
}

// A status as its code and message.
inline void PutStatus(ByteWriter* w, const Status& s) {
  w->Put(static_cast<std::uint8_t>(s.code()));
  w->PutString(s.message());
}
[[nodiscard]] inline Status GetStatus(ByteReader* r, Status* out) {
  std::uint8_t code = 0;
  std::string message;
  SHAPEDB_RETURN_IF_ERROR(r->Get(&code));
  SHAPEDB_RETURN_IF_ERROR(r->GetString(&message));
  if (code > static_cast<std::uint8_t>(Status::Code::kUnauthenticated)) {  // the last code
    return Status::Corruption("a status of no known code");
  }
  *out = Status::FromCode(static_cast<Status::Code>(code), message);
  return Status::OK();
}

// Every shard's part of a message decoded in shard order: read(shard, reader) per part, each
// of which must be read to its end.
template <class Read>
[[nodiscard]] Status ForEachPart(const std::vector<std::string>& parts, Read&& read) {
  for (std::size_t s = 0; s < parts.size(); ++s) {
    ByteReader r(parts[s]);
    SHAPEDB_RETURN_IF_ERROR(read(s, r));
    if (!r.done()) return Status::Corruption("a message from shard " + std::to_string(s) + " is too long");
  }
  return Status::OK();
}

}  // namespace shapedb
