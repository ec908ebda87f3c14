#include "shapedb/status.h"

#include "shapedb/version.h"

namespace shapedb {

Status::Status(Code code, std::string_view msg)
    : state_(code == Code::kOk ? nullptr : std::make_unique<State>(State{code, std::string(msg)})) {}

Status::Status(const Status& other) : state_(other.state_ ? std::make_unique<State>(*other.state_) : nullptr) {}

Status& Status::operator=(const Status& other) {
  if (this != &other) state_ = other.state_ ? std::make_unique<State>(*other.state_) : nullptr;
  return *this;
}

const std::string& Status::message() const noexcept {
  static const std::string kEmpty;
  return state_ ? state_->message : kEmpty;
}

const char* Status::CodeName(Code code) noexcept {
  switch (code) {
    case Code::kOk: return "OK";
    case Code::kNotFound: return "NotFound";
    case Code::kCorruption: return "Corruption";
    case Code::kInvalidArgument: return "InvalidArgument";
    case Code::kIOError: return "IOError";
    case Code::kAlreadyExists: return "AlreadyExists";
    case Code::kCancelled: return "Cancelled";
    case Code::kFailedPrecondition: return "FailedPrecondition";
    case Code::kNotSupported: return "NotSupported";
    case Code::kInternal: return "Internal";
    case Code::kUnauthenticated: return "Unauthenticated";
  }
  return "Unknown";
}

std::string Status::ToString() const {
  if (ok()) return "OK";
  return std::string(CodeName(state_->code)) + ": " + state_->message;
}

Status Status::WithContext(std::string_view prefix) const {
  if (ok()) return Status();
  std::string message = std::string(prefix) + ": ";
  if (std::string_view(state_->message).starts_with(message)) return *this;
  message += state_->message;
  return Status(state_->code, std::move(message));
}

const char* Version() { return SHAPEDB_VERSION_STRING; }

}  // namespace shapedb
