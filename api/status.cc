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

std::string Status::ToString() const {
  if (ok()) return "OK";
  const char* name = "Unknown";
  switch (state_->code) {
    case Code::kOk: name = "OK"; break;
    case Code::kNotFound: name = "NotFound"; break;
    case Code::kCorruption: name = "Corruption"; break;
    case Code::kInvalidArgument: name = "InvalidArgument"; break;
    case Code::kIOError: name = "IOError"; break;
    case Code::kAlreadyExists: name = "AlreadyExists"; break;
    case Code::kCancelled: name = "Cancelled"; break;
    case Code::kFailedPrecondition: name = "FailedPrecondition"; break;
    case Code::kNotSupported: name = "NotSupported"; break;
    case Code::kInternal: name = "Internal"; break;
  }
  return std::string(name) + ": " + state_->message;
}

Status Status::WithContext(std::string_view prefix) const {
  if (ok()) return Status();
  return Status(state_->code, std::string(prefix) + ": " + state_->message);
}

const char* Version() { return SHAPEDB_VERSION_STRING; }

}  // namespace shapedb
