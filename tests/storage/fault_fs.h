// A RocksDB file system that fails on command, for the fault-injection tests: the Nth write
// (Append), sync, rename or read from now fails once or forever, a byte budget makes appends
// fail with "no space", and a power cut fails everything and then forgets what was written
// but not synced.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <string>

#include <rocksdb/env.h>
#include <rocksdb/file_system.h>

namespace shapedb::testing {

enum class FaultKind { kWrite = 0, kSync, kRename, kRead, kCount };
const char* FaultKindName(FaultKind kind);

class FaultFs final : public rocksdb::FileSystemWrapper {
 public:
  FaultFs();
  const char* Name() const override { return "ShapedbFaultFs"; }

  // The `nth` operation of `kind` from now (1 = the next one) fails, and with `forever` every
  // one after it too; replaces an earlier arming of that kind.
  void Arm(FaultKind kind, std::uint64_t nth, bool forever);
  // Appends fail with a no-space error once `bytes` more have been written; < 0 disarms.
  void SetSpaceLeft(std::int64_t bytes);
  // Every operation fails from now on, as if the machine lost power.
  void CutPower();
  // Disarms every fault (power included).
  void Heal();
  // Truncates each file written through this file system to the length it had when last
  // synced (what survives a power loss); call with the database closed.
  void DropUnsyncedData();
  // Faults injected so far, by kind (index FaultKind), and no-space refusals.
  [[nodiscard]] std::uint64_t injected(FaultKind kind) const { return injected_[static_cast<int>(kind)]; }
  [[nodiscard]] std::uint64_t no_space_refusals() const { return no_space_; }

  // Called by the wrapped files: whether this operation fails.
  [[nodiscard]] bool Fail(FaultKind kind);
  [[nodiscard]] bool TakeSpace(std::size_t bytes);
  void Appended(const std::string& file, std::uint64_t size);
  void Synced(const std::string& file);

  rocksdb::IOStatus NewSequentialFile(const std::string& f, const rocksdb::FileOptions& o,
                                      std::unique_ptr<rocksdb::FSSequentialFile>* r,
                                      rocksdb::IODebugContext* dbg) override;
  rocksdb::IOStatus NewRandomAccessFile(const std::string& f, const rocksdb::FileOptions& o,
                                        std::unique_ptr<rocksdb::FSRandomAccessFile>* r,
                                        rocksdb::IODebugContext* dbg) override;
  rocksdb::IOStatus NewWritableFile(const std::string& f, const rocksdb::FileOptions& o,
                                    std::unique_ptr<rocksdb::FSWritableFile>* r, rocksdb::IODebugContext* dbg) override;
  rocksdb::IOStatus ReopenWritableFile(const std::string& f, const rocksdb::FileOptions& o,
                                       std::unique_ptr<rocksdb::FSWritableFile>* r,
                                       rocksdb::IODebugContext* dbg) override;
  rocksdb::IOStatus ReuseWritableFile(const std::string& f, const std::string& old, const rocksdb::FileOptions& o,
                                      std::unique_ptr<rocksdb::FSWritableFile>* r,
                                      rocksdb::IODebugContext* dbg) override;
  rocksdb::IOStatus RenameFile(const std::string& src, const std::string& target, const rocksdb::IOOptions& o,
                               rocksdb::IODebugContext* dbg) override;
  rocksdb::IOStatus NewDirectory(const std::string& name, const rocksdb::IOOptions& o,
                                 std::unique_ptr<rocksdb::FSDirectory>* r, rocksdb::IODebugContext* dbg) override;

 private:
  struct Trigger {
    std::uint64_t countdown = 0;  // 0: disarmed
    bool forever = false;
    bool fired = false;
  };
  struct FileState {
    std::uint64_t size = 0, synced = 0;
  };
  rocksdb::IOStatus WrapWritable(const std::string& f, rocksdb::IOStatus s, std::unique_ptr<rocksdb::FSWritableFile>* r,
                                 bool truncated);

  std::mutex mu_;
  std::array<Trigger, static_cast<int>(FaultKind::kCount)> triggers_{};
  std::array<std::atomic<std::uint64_t>, static_cast<int>(FaultKind::kCount)> injected_{};
  std::atomic<std::uint64_t> no_space_{0};
  std::int64_t space_left_ = -1;
  bool power_cut_ = false;
  std::map<std::string, FileState> files_;
};

// An Env over `fs` for RocksDB's options (threads and clock are the operating system's).
[[nodiscard]] std::shared_ptr<rocksdb::Env> EnvOver(const std::shared_ptr<FaultFs>& fs);

}  // namespace shapedb::testing
