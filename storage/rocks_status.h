// Translation of RocksDB statuses into shapedb's.
#pragma once

#include <string>

#include <rocksdb/status.h>

#include "shapedb/status.h"

namespace shapedb::storage {

[[nodiscard]] inline Status FromRocks(const rocksdb::Status& s, const std::string& context) {
  if (s.ok()) return Status::OK();
  const std::string msg = context + ": " + s.ToString();
  if (s.IsNotFound()) return Status::NotFound(msg);
  if (s.IsCorruption()) return Status::Corruption(msg);
  if (s.IsInvalidArgument()) return Status::InvalidArgument(msg);
  if (s.IsNotSupported()) return Status::NotSupported(msg);
  if (s.IsIOError()) {
    // RocksDB reports a database held by another process as an IO error on its LOCK file.
    if (s.ToString().find("LOCK") != std::string::npos) {
      return Status::FailedPrecondition(context + ": the database is in use by another process (" + s.ToString() + ")");
    }
    return Status::IOError(msg);
  }
  return Status::IOError(msg);
}

}  // namespace shapedb::storage
