#include "api/shards.h"

#include <filesystem>
#include <mutex>

#include "api/wire.h"

namespace shapedb {
namespace {

// The whole database on one shard: nothing to exchange, every commit one atomic write.
class LocalShardsImpl final : public Shards {
 public:
  std::uint32_t index() const override { return 0; }
  std::uint32_t count() const override { return 1; }
  Status Agree(const Status& local) override { return local; }
  std::string Broadcast(const std::string& bytes, std::uint32_t) override { return bytes; }
  std::vector<std::string> AllGather(const std::string& bytes) override { return {bytes}; }
  std::vector<std::string> Gather(const std::string& bytes, std::uint32_t) override { return {bytes}; }
  std::string RingShift(const std::string& bytes) override { return bytes; }
  Status Commit(ShardWrite& write, bool sync) override { return write.Direct(sync); }
  Result<Committed> LastCommit() const override { return Committed{}; }
};

std::mutex& OpenerMutex() {
  static std::mutex mu;
  return mu;
}

ShardedOpener& Opener() {
  static ShardedOpener opener;
  return opener;
}

}  // namespace

std::uint64_t Shards::Sum(std::uint64_t value) {
  if (single()) return value;
  ByteWriter w;
  w.Put(value);
  std::uint64_t sum = 0;
  for (const std::string& part : AllGather(w.Take())) {
    ByteReader r(part);
    std::uint64_t v = 0;
    if (r.Get(&v).ok()) sum += v;
  }
  return sum;
}

std::shared_ptr<Shards> LocalShards() {
  static const std::shared_ptr<Shards> local = std::make_shared<LocalShardsImpl>();
  return local;
}

void SetShardedOpener(ShardedOpener opener) {
  std::lock_guard<std::mutex> lock(OpenerMutex());
  Opener() = std::move(opener);
}

bool IsShardedDatabase(const std::string& path) {
  std::error_code ec;
  return std::filesystem::is_regular_file(std::filesystem::path(path) / kShardManifestName, ec);
}

ShardedOpener CurrentShardedOpener() {
  std::lock_guard<std::mutex> lock(OpenerMutex());
  return Opener();
}

Status ShardedDatabaseNeedsOpener(const std::string& path) {
  return Status::NotSupported(path +
                              " is a sharded database: open it with shapedb-mpi under mpirun, one rank per shard");
}

}  // namespace shapedb
