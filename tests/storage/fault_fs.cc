#include "tests/storage/fault_fs.h"

#include <filesystem>

namespace shapedb::testing {
namespace {

using rocksdb::IODebugContext;
using rocksdb::IOOptions;
using rocksdb::IOStatus;
using rocksdb::Slice;

IOStatus Injected(FaultKind kind) {
  return IOStatus::IOError(std::string("injected ") + FaultKindName(kind) + " fault");
}

class FaultWritable final : public rocksdb::FSWritableFileOwnerWrapper {
 public:
  FaultWritable(FaultFs* fs, std::string name, std::unique_ptr<rocksdb::FSWritableFile> t)
      : FSWritableFileOwnerWrapper(std::move(t)), fs_(fs), name_(std::move(name)) {}

  IOStatus Append(const Slice& data, const IOOptions& o, IODebugContext* dbg) override {
    if (fs_->Fail(FaultKind::kWrite)) return Injected(FaultKind::kWrite);
    if (!fs_->TakeSpace(data.size())) return IOStatus::NoSpace("injected: no space left on device");
    IOStatus s = FSWritableFileOwnerWrapper::Append(data, o, dbg);
    if (s.ok()) fs_->Appended(name_, data.size());
    return s;
  }
  IOStatus Append(const Slice& data, const IOOptions& o, const rocksdb::DataVerificationInfo& /*info*/,
                  IODebugContext* dbg) override {
    return Append(data, o, dbg);
  }
  IOStatus PositionedAppend(const Slice& data, std::uint64_t offset, const IOOptions& o, IODebugContext* dbg) override {
    if (fs_->Fail(FaultKind::kWrite)) return Injected(FaultKind::kWrite);
    if (!fs_->TakeSpace(data.size())) return IOStatus::NoSpace("injected: no space left on device");
    IOStatus s = FSWritableFileOwnerWrapper::PositionedAppend(data, offset, o, dbg);
    if (s.ok()) fs_->Appended(name_, data.size());
    return s;
  }
  IOStatus PositionedAppend(const Slice& data, std::uint64_t offset, const IOOptions& o,
                            const rocksdb::DataVerificationInfo& /*info*/, IODebugContext* dbg) override {
    return PositionedAppend(data, offset, o, dbg);
  }
  IOStatus Sync(const IOOptions& o, IODebugContext* dbg) override {
    if (fs_->Fail(FaultKind::kSync)) return Injected(FaultKind::kSync);
    IOStatus s = FSWritableFileOwnerWrapper::Sync(o, dbg);
    if (s.ok()) fs_->Synced(name_);
    return s;
  }
  IOStatus Fsync(const IOOptions& o, IODebugContext* dbg) override {
    if (fs_->Fail(FaultKind::kSync)) return Injected(FaultKind::kSync);
    IOStatus s = FSWritableFileOwnerWrapper::Fsync(o, dbg);
    if (s.ok()) fs_->Synced(name_);
    return s;
  }
  // RocksDB syncs every file it must keep before it relies on it, so a file closed unsynced
  // stays unsynced here, as on a real disk.
  bool IsSyncThreadSafe() const override { return true; }

 private:
  FaultFs* fs_;
  std::string name_;
};

class FaultSequential final : public rocksdb::FSSequentialFileOwnerWrapper {
 public:
  FaultSequential(FaultFs* fs, std::unique_ptr<rocksdb::FSSequentialFile> t)
      : FSSequentialFileOwnerWrapper(std::move(t)), fs_(fs) {}
  IOStatus Read(std::size_t n, const IOOptions& o, Slice* result, char* scratch, IODebugContext* dbg) override {
    if (fs_->Fail(FaultKind::kRead)) return Injected(FaultKind::kRead);
    return FSSequentialFileOwnerWrapper::Read(n, o, result, scratch, dbg);
  }
  IOStatus PositionedRead(std::uint64_t offset, std::size_t n, const IOOptions& o, Slice* result, char* scratch,
                          IODebugContext* dbg) override {
    if (fs_->Fail(FaultKind::kRead)) return Injected(FaultKind::kRead);
    return FSSequentialFileOwnerWrapper::PositionedRead(offset, n, o, result, scratch, dbg);
  }

 private:
  FaultFs* fs_;
};

class FaultRandomAccess final : public rocksdb::FSRandomAccessFileOwnerWrapper {
 public:
  FaultRandomAccess(FaultFs* fs, std::unique_ptr<rocksdb::FSRandomAccessFile> t)
      : FSRandomAccessFileOwnerWrapper(std::move(t)), fs_(fs) {}
  IOStatus Read(std::uint64_t offset, std::size_t n, const IOOptions& o, Slice* result, char* scratch,
                IODebugContext* dbg) const override {
    if (fs_->Fail(FaultKind::kRead)) return Injected(FaultKind::kRead);
    return FSRandomAccessFileOwnerWrapper::Read(offset, n, o, result, scratch, dbg);
  }
  IOStatus MultiRead(rocksdb::FSReadRequest* reqs, std::size_t num, const IOOptions& o, IODebugContext* dbg) override {
    if (fs_->Fail(FaultKind::kRead)) {
      for (std::size_t i = 0; i < num; ++i) reqs[i].status = Injected(FaultKind::kRead);
      return Injected(FaultKind::kRead);
    }
    return FSRandomAccessFileOwnerWrapper::MultiRead(reqs, num, o, dbg);
  }

 private:
  FaultFs* fs_;
};

class FaultDirectory final : public rocksdb::FSDirectoryWrapper {
 public:
  FaultDirectory(FaultFs* fs, std::unique_ptr<rocksdb::FSDirectory> t) : FSDirectoryWrapper(std::move(t)), fs_(fs) {}
  IOStatus Fsync(const IOOptions& o, IODebugContext* dbg) override {
    if (fs_->Fail(FaultKind::kSync)) return Injected(FaultKind::kSync);
    return FSDirectoryWrapper::Fsync(o, dbg);
  }
  IOStatus FsyncWithDirOptions(const IOOptions& o, IODebugContext* dbg, const rocksdb::DirFsyncOptions& d) override {
    if (fs_->Fail(FaultKind::kSync)) return Injected(FaultKind::kSync);
    return FSDirectoryWrapper::FsyncWithDirOptions(o, dbg, d);
  }

 private:
  FaultFs* fs_;
};

}  // namespace

const char* FaultKindName(FaultKind kind) {
  switch (kind) {
    case FaultKind::kWrite: return "write";
    case FaultKind::kSync: return "sync";
    case FaultKind::kRename: return "rename";
    case FaultKind::kRead: return "read";
    case FaultKind::kCount: break;
  }
  return "?";
}

FaultFs::FaultFs() : FileSystemWrapper(rocksdb::FileSystem::Default()) {}

void FaultFs::Arm(FaultKind kind, std::uint64_t nth, bool forever) {
  std::lock_guard lock(mu_);
  triggers_[static_cast<int>(kind)] = Trigger{nth, forever, false};
}

void FaultFs::SetSpaceLeft(std::int64_t bytes) {
  std::lock_guard lock(mu_);
  space_left_ = bytes;
}

void FaultFs::CutPower() {
  std::lock_guard lock(mu_);
  power_cut_ = true;
}

void FaultFs::Heal() {
  std::lock_guard lock(mu_);
  triggers_ = {};
  space_left_ = -1;
  power_cut_ = false;
}

bool FaultFs::Fail(FaultKind kind) {
  std::lock_guard lock(mu_);
  if (power_cut_) return true;
  Trigger& t = triggers_[static_cast<int>(kind)];
  bool fail = false;
  if (t.fired) {
    fail = t.forever;
  } else if (t.countdown > 0 && --t.countdown == 0) {
    t.fired = true;
    fail = true;
  }
  if (fail) ++injected_[static_cast<int>(kind)];
  return fail;
}

bool FaultFs::TakeSpace(std::size_t bytes) {
  std::lock_guard lock(mu_);
  if (space_left_ < 0) return true;
  if (static_cast<std::int64_t>(bytes) > space_left_) {
    ++no_space_;
    return false;
  }
  space_left_ -= static_cast<std::int64_t>(bytes);
  return true;
}

void FaultFs::Appended(const std::string& file, std::uint64_t size) {
  std::lock_guard lock(mu_);
  files_[file].size += size;
}

void FaultFs::Synced(const std::string& file) {
  std::lock_guard lock(mu_);
  FileState& f = files_[file];
  f.synced = f.size;
}

void FaultFs::DropUnsyncedData() {
  std::lock_guard lock(mu_);
  for (const auto& [name, state] : files_) {
    std::error_code ec;
    if (!std::filesystem::exists(name, ec)) continue;
    if (std::filesystem::file_size(name, ec) > state.synced) std::filesystem::resize_file(name, state.synced, ec);
  }
  files_.clear();
}

IOStatus FaultFs::WrapWritable(const std::string& f, IOStatus s, std::unique_ptr<rocksdb::FSWritableFile>* r,
                               bool truncated) {
  if (!s.ok()) return s;
  {
    std::lock_guard lock(mu_);
    FileState& state = files_[f];
    if (truncated) state = FileState{};
  }
  *r = std::make_unique<FaultWritable>(this, f, std::move(*r));
  return s;
}

IOStatus FaultFs::NewSequentialFile(const std::string& f, const rocksdb::FileOptions& o,
                                    std::unique_ptr<rocksdb::FSSequentialFile>* r, IODebugContext* dbg) {
  if (Fail(FaultKind::kRead)) return Injected(FaultKind::kRead);
  IOStatus s = target()->NewSequentialFile(f, o, r, dbg);
  if (s.ok()) *r = std::make_unique<FaultSequential>(this, std::move(*r));
  return s;
}

IOStatus FaultFs::NewRandomAccessFile(const std::string& f, const rocksdb::FileOptions& o,
                                      std::unique_ptr<rocksdb::FSRandomAccessFile>* r, IODebugContext* dbg) {
  if (Fail(FaultKind::kRead)) return Injected(FaultKind::kRead);
  IOStatus s = target()->NewRandomAccessFile(f, o, r, dbg);
  if (s.ok()) *r = std::make_unique<FaultRandomAccess>(this, std::move(*r));
  return s;
}

IOStatus FaultFs::NewWritableFile(const std::string& f, const rocksdb::FileOptions& o,
                                  std::unique_ptr<rocksdb::FSWritableFile>* r, IODebugContext* dbg) {
  if (Fail(FaultKind::kWrite)) return Injected(FaultKind::kWrite);
  return WrapWritable(f, target()->NewWritableFile(f, o, r, dbg), r, true);
}

IOStatus FaultFs::ReopenWritableFile(const std::string& f, const rocksdb::FileOptions& o,
                                     std::unique_ptr<rocksdb::FSWritableFile>* r, IODebugContext* dbg) {
  if (Fail(FaultKind::kWrite)) return Injected(FaultKind::kWrite);
  // An existing file's present contents count as synced: they were there before we looked.
  std::error_code ec;
  const std::uint64_t existing = std::filesystem::exists(f, ec) ? std::filesystem::file_size(f, ec) : 0;
  IOStatus s = target()->ReopenWritableFile(f, o, r, dbg);
  if (s.ok()) {
    std::lock_guard lock(mu_);
    files_[f] = FileState{existing, existing};
  }
  return WrapWritable(f, s, r, false);
}

IOStatus FaultFs::ReuseWritableFile(const std::string& f, const std::string& old, const rocksdb::FileOptions& o,
                                    std::unique_ptr<rocksdb::FSWritableFile>* r, IODebugContext* dbg) {
  if (Fail(FaultKind::kWrite)) return Injected(FaultKind::kWrite);
  return WrapWritable(f, target()->ReuseWritableFile(f, old, o, r, dbg), r, true);
}

IOStatus FaultFs::RenameFile(const std::string& src, const std::string& dst, const IOOptions& o, IODebugContext* dbg) {
  if (Fail(FaultKind::kRename)) return Injected(FaultKind::kRename);
  IOStatus s = target()->RenameFile(src, dst, o, dbg);
  if (s.ok()) {
    std::lock_guard lock(mu_);
    auto it = files_.find(src);
    if (it != files_.end()) {
      files_[dst] = it->second;
      files_.erase(it);
    } else {
      files_.erase(dst);
    }
  }
  return s;
}

IOStatus FaultFs::NewDirectory(const std::string& name, const IOOptions& o, std::unique_ptr<rocksdb::FSDirectory>* r,
                               IODebugContext* dbg) {
  IOStatus s = target()->NewDirectory(name, o, r, dbg);
  if (s.ok()) *r = std::make_unique<FaultDirectory>(this, std::move(*r));
  return s;
}

std::shared_ptr<rocksdb::Env> EnvOver(const std::shared_ptr<FaultFs>& fs) {
  return std::shared_ptr<rocksdb::Env>(rocksdb::NewCompositeEnv(fs));
}

}  // namespace shapedb::testing
