// Status and Result<T>: how every shapedb call reports success or failure.
// No exception ever crosses the public API; errors travel as values.
#pragma once

#include <cassert>
#include <memory>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <variant>

#include "shapedb/export.h"

SHAPEDB_API_BEGIN
namespace shapedb {

// A value-type outcome of an operation: OK, or a code with a message.
// An OK Status holds no allocation, so returning one is as cheap as returning a pointer.
class [[nodiscard]] Status {
 public:
  enum class Code : unsigned char {
    kOk = 0,
    kNotFound,            // the thing asked for does not exist
    kCorruption,          // stored bytes are damaged or inconsistent
    kInvalidArgument,     // the caller's input is wrong (bad mesh file, bad option)
    kIOError,             // the operating system or RocksDB failed to read or write
    kAlreadyExists,       // a unique name or path is taken
    kCancelled,           // a progress callback asked to stop
    kFailedPrecondition,  // the database is not in a state that allows the operation
    kNotSupported,        // e.g. a database written by a newer schema version
    kInternal,            // a bug in shapedb
    kUnauthenticated,     // the caller did not prove who it is (a server's missing or wrong token)
  };

  // Constructs an OK status.
  Status() noexcept = default;
  Status(const Status& other);
  Status& operator=(const Status& other);
  Status(Status&&) noexcept = default;
  Status& operator=(Status&&) noexcept = default;

  static Status OK() { return Status(); }
  static Status NotFound(std::string_view msg) { return Status(Code::kNotFound, msg); }
  static Status Corruption(std::string_view msg) { return Status(Code::kCorruption, msg); }
  static Status InvalidArgument(std::string_view msg) { return Status(Code::kInvalidArgument, msg); }
  static Status IOError(std::string_view msg) { return Status(Code::kIOError, msg); }
  static Status AlreadyExists(std::string_view msg) { return Status(Code::kAlreadyExists, msg); }
  static Status Cancelled(std::string_view msg) { return Status(Code::kCancelled, msg); }
  static Status FailedPrecondition(std::string_view msg) { return Status(Code::kFailedPrecondition, msg); }
  static Status NotSupported(std::string_view msg) { return Status(Code::kNotSupported, msg); }
  static Status Internal(std::string_view msg) { return Status(Code::kInternal, msg); }
  static Status Unauthenticated(std::string_view msg) { return Status(Code::kUnauthenticated, msg); }
  // A status of any code (OK for kOk), as a message from another process carries it.
  static Status FromCode(Code code, std::string_view msg) { return code == Code::kOk ? Status() : Status(code, msg); }

  // True exactly when the operation succeeded.
  [[nodiscard]] bool ok() const noexcept { return state_ == nullptr; }
  [[nodiscard]] Code code() const noexcept { return state_ ? state_->code : Code::kOk; }
  // The message without the code name; empty for OK.
  [[nodiscard]] const std::string& message() const noexcept;
  // "OK" or "<Code name>: <message>", for logs and the command line.
  [[nodiscard]] std::string ToString() const;
  // The name of a code as ToString writes it: "OK", "NotFound", "InvalidArgument", ...
  [[nodiscard]] static const char* CodeName(Code code) noexcept;

  [[nodiscard]] bool IsNotFound() const noexcept { return code() == Code::kNotFound; }
  [[nodiscard]] bool IsCorruption() const noexcept { return code() == Code::kCorruption; }
  [[nodiscard]] bool IsInvalidArgument() const noexcept { return code() == Code::kInvalidArgument; }
  [[nodiscard]] bool IsAlreadyExists() const noexcept { return code() == Code::kAlreadyExists; }
  [[nodiscard]] bool IsCancelled() const noexcept { return code() == Code::kCancelled; }
  [[nodiscard]] bool IsFailedPrecondition() const noexcept { return code() == Code::kFailedPrecondition; }
  [[nodiscard]] bool IsNotSupported() const noexcept { return code() == Code::kNotSupported; }
  [[nodiscard]] bool IsIOError() const noexcept { return code() == Code::kIOError; }
  [[nodiscard]] bool IsUnauthenticated() const noexcept { return code() == Code::kUnauthenticated; }

  // Returns a copy whose message is "<prefix>: <message>"; OK stays OK, and a message that
  // already begins with "<prefix>: " is kept as it is (a file's reader names the file, and the
  // caller that adds the same name again would print it twice).
  [[nodiscard]] Status WithContext(std::string_view prefix) const;

 private:
  struct State {
    Code code;
    std::string message;
  };
  Status(Code code, std::string_view msg);
  std::unique_ptr<State> state_;
};

// Either a value of type T or a non-OK Status explaining why there is none.
template <typename T>
class [[nodiscard]] Result {
 public:
  // A successful result holding value.
  Result(T value) : v_(std::move(value)) {}  // NOLINT(google-explicit-constructor)
  // A failed result; status must not be OK.
  Result(Status status) : v_(std::move(status)) {  // NOLINT(google-explicit-constructor)
    assert(!std::get<Status>(v_).ok() && "Result constructed from an OK Status without a value");
    if (std::get<Status>(v_).ok()) v_ = Status::Internal("Result built from OK status without a value");
  }

  [[nodiscard]] bool ok() const noexcept { return std::holds_alternative<T>(v_); }
  // OK when a value is present, otherwise the failure.
  [[nodiscard]] Status status() const { return ok() ? Status::OK() : std::get<Status>(v_); }

  // The value; calling these on a failed result is a programming error: it asserts, and where
  // assertions are off it throws std::logic_error naming the failure (rather than the variant's
  // bare "wrong index"), so a test or a crash report says what failed.
  [[nodiscard]] T& value() & {
    CheckValue();
    return std::get<T>(v_);
  }
  [[nodiscard]] const T& value() const& {
    CheckValue();
    return std::get<T>(v_);
  }
  // Taken by value from a temporary, so `for (auto& x : db->List().value())` cannot dangle.
  [[nodiscard]] T value() && {
    CheckValue();
    return std::get<T>(std::move(v_));
  }
  T& operator*() & { return value(); }
  const T& operator*() const& { return value(); }
  T* operator->() { return &value(); }
  const T* operator->() const { return &value(); }

 private:
  void CheckValue() const {
    assert(ok());
    if (!ok()) throw std::logic_error("Result::value() on a failed result: " + std::get<Status>(v_).ToString());
  }
  std::variant<T, Status> v_;
};

}  // namespace shapedb
SHAPEDB_API_END

#define SHAPEDB_CONCAT_INNER_(a, b) a##b
#define SHAPEDB_CONCAT_(a, b) SHAPEDB_CONCAT_INNER_(a, b)

// Propagates a non-OK Status from an expression to the caller.
#define SHAPEDB_RETURN_IF_ERROR(expr) SHAPEDB_RETURN_IF_ERROR_IMPL_(SHAPEDB_CONCAT_(_shapedb_st, __COUNTER__), expr)
#define SHAPEDB_RETURN_IF_ERROR_IMPL_(tmp, expr) \
  do {                                           \
    ::shapedb::Status tmp = (expr);              \
    if (!tmp.ok()) return tmp;                   \
  } while (0)

// Declares or assigns `lhs` from a Result expression, or returns its Status on failure.
#define SHAPEDB_ASSIGN_OR_RETURN(lhs, expr) \
  SHAPEDB_ASSIGN_OR_RETURN_IMPL_(SHAPEDB_CONCAT_(_shapedb_r, __COUNTER__), lhs, expr)
#define SHAPEDB_ASSIGN_OR_RETURN_IMPL_(tmp, lhs, expr) \
  auto tmp = (expr);                                   \
  if (!tmp.ok()) return tmp.status();                  \
  lhs = std::move(tmp).value()
