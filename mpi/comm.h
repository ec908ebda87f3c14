// The transport and the on-disk layout of a sharded database under MPI (SPEC 7): what mpi/
// adds to the database's shard seam (api/shards.h), which holds every rule of sharding.
//
// A sharded database is P ordinary shapedb databases, one per MPI rank, in one folder:
//   DIR/manifest.json           the manifest (ShardManifest), written by rank 0 only
//   DIR/shard-000 .. shard-P-1  the shards; rank r opens shard r
// Every operation runs on every rank at once, each rank on its own shard; a rank's failure is
// every rank's (Comm::Agree), so that no rank waits for another that gave up. The manifest's
// generation is the commit point of every write (MpiShards).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "api/shards.h"
#include "shapedb/status.h"
#include "shapedb/types.h"

namespace shapedb::mpi {

inline constexpr const char* kManifestFormat = "shapedb-shards";
inline constexpr int kManifestVersion = 1;
inline constexpr const char* kIdModShards = "id-mod-shards";  // Shards::OwnerOf, the one rule

struct ShardManifest {
  int version = kManifestVersion;
  std::uint32_t shards = 1;         // P: the ranks that open it, one shard each
  std::string rule = kIdModShards;  // which shard owns a mesh id
  MeshId next_id = 1;               // the least id the next insert may take (the shards keep
                                    // their own counter; databases sharded by round 2 kept
                                    // theirs here)
  std::uint64_t generation = 1;     // of the last commit: every shard holds its writes
  bool built = false;               // kept for the readers of round 2; not read
};

// The manifest's path and shard r's folder inside DIR.
[[nodiscard]] std::string ManifestPath(const std::string& dir);
[[nodiscard]] std::string ShardPath(const std::string& dir, std::uint32_t shard);

// Reads DIR's manifest: NotFound when there is none, Corruption when it does not parse or
// names a format, version or rule this build does not know.
[[nodiscard]] Result<ShardManifest> ReadManifest(const std::string& dir);
// Writes it atomically (a temporary file, synced, renamed over the old one).
[[nodiscard]] Status WriteManifest(const std::string& dir, const ShardManifest& manifest);

// The transport: MPI_COMM_WORLD, byte strings in and out. Requires an MpiSession alive; one
// thread at a time (the sharded database serializes its calls).
class Comm {
 public:
  Comm();
  [[nodiscard]] int rank() const { return rank_; }
  [[nodiscard]] int size() const { return size_; }

  // Combines every rank's status: OK on every rank when all are OK, otherwise the status of the
  // lowest failing rank on every rank (its message prefixed by "rank r: ").
  [[nodiscard]] Status Agree(const Status& local) const;
  // Root's bytes on every rank.
  [[nodiscard]] std::string Broadcast(const std::string& bytes, int root) const;
  // Every rank's bytes, by rank, on root (empty elsewhere).
  [[nodiscard]] std::vector<std::string> Gather(const std::string& bytes, int root) const;
  // Every rank's bytes, by rank, on every rank.
  [[nodiscard]] std::vector<std::string> AllGather(const std::string& bytes) const;
  // One step round the ring: sends bytes to rank + 1 and returns what rank - 1 sent.
  [[nodiscard]] std::string RingShift(const std::string& bytes) const;
  // Bytes this rank has sent so far (payloads only), for the scaling bench.
  [[nodiscard]] std::uint64_t bytes_sent() const { return bytes_sent_; }

 private:
  int rank_ = 0, size_ = 1;
  mutable std::uint64_t bytes_sent_ = 0;
};

// MPI_Init_thread / MPI_Finalize for main (RAII).
class MpiSession {
 public:
  MpiSession(int* argc, char*** argv);
  ~MpiSession();
  MpiSession(const MpiSession&) = delete;
  MpiSession& operator=(const MpiSession&) = delete;
};

// The seam over MPI: this rank's shard among comm.size(), exchanging through comm and
// committing every write in two phases (api/shards.h's ShardWrite):
//   1. each rank prepares its part (kept durable, not applied) under the next generation;
//   2. once every rank prepared, rank 0 writes the manifest with that generation: the commit
//      point;
//   3. each rank applies its part.
// A rank that fails before 2 leaves no trace after recovery (OpenShard drops a pending part of
// a generation the manifest has not reached); after 2, recovery applies it. Test hook: with
// SHAPEDB_MPI_KILL_AT=prepared (after this rank's part is prepared, before the ranks agree) or
// =committed (after the manifest names the write), rank $SHAPEDB_MPI_KILL_RANK (default 0)
// kills itself with SIGKILL.
class MpiShards final : public Shards {
 public:
  MpiShards(const Comm& comm, std::string dir, ShardManifest manifest);
  std::uint32_t index() const override { return static_cast<std::uint32_t>(comm_.rank()); }
  std::uint32_t count() const override { return static_cast<std::uint32_t>(comm_.size()); }
  Status Agree(const Status& local) override { return comm_.Agree(local); }
  std::string Broadcast(const std::string& bytes, std::uint32_t root) override;
  std::vector<std::string> AllGather(const std::string& bytes) override { return comm_.AllGather(bytes); }
  std::vector<std::string> Gather(const std::string& bytes, std::uint32_t root) override;
  std::string RingShift(const std::string& bytes) override { return comm_.RingShift(bytes); }
  Status Commit(ShardWrite& write, bool sync) override;
  Result<Committed> LastCommit() const override;

 private:
  const Comm& comm_;
  const std::string dir_;
  ShardManifest manifest_;  // as of the last commit
};

}  // namespace shapedb::mpi
