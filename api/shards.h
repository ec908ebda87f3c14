// The shard seam (SPEC 5, issue 35): what only all shards of a database together know, behind
// one interface, in the spirit of LevelDB's Env. A database is P shards; each is an ordinary
// shapedb database directory that holds the meshes whose id maps to it (id % P), their records,
// descriptors, lists and distinction, and a copy of everything every shard needs alike (the
// classes, the PCA bases, the likelihood models, the distinction state and the id counter).
// One DatabaseImpl opens one shard and runs every operation on it; where an operation needs
// what other shards hold (the nearest meshes of its descriptors over all shards, the class
// sizes, a query's RTD distances, the merge of per-shard top lists and candidate votes, the ids
// of an insert, the fit rows of a basis, the commit of a write) it asks the shards through this
// interface, and the same code runs with one shard (LocalShards: every exchange is the
// identity, every commit a store write) or with many (mpi/: transport and protocol under MPI,
// every rank running the same operation on its own shard at the same time).
//
// This header is the one part of api/'s internals that mpi/ includes.
//
// Collectives: every method marked so is called by every shard, in the same order, from the
// thread that runs the operation (never from a parallel loop), with the shard's own part; it
// returns on every shard when all have called it.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "shapedb/database.h"
#include "shapedb/export.h"
#include "shapedb/status.h"

SHAPEDB_API_BEGIN
namespace shapedb {

// One write's part on one shard, which the shard's store makes durable in the steps a commit
// across shards takes (api/ performs them; the transport only orders them).
class ShardWrite {
 public:
  virtual ~ShardWrite() = default;
  // The write as one atomic store write, when there is one shard.
  [[nodiscard]] virtual Status Direct(bool sync) = 0;
  // The write kept durable but not applied, as pending under the commit `generation`.
  [[nodiscard]] virtual Status Prepare(std::uint64_t generation) = 0;
  // The pending write applied, and the shard's applied generation set, in one atomic write.
  [[nodiscard]] virtual Status Apply(std::uint64_t generation) = 0;
};

class Shards {
 public:
  virtual ~Shards() = default;

  // This shard's index and the number of shards.
  [[nodiscard]] virtual std::uint32_t index() const = 0;
  [[nodiscard]] virtual std::uint32_t count() const = 0;
  [[nodiscard]] bool single() const { return count() == 1; }
  // The shard that owns a mesh id (the only rule: id % count).
  [[nodiscard]] std::uint32_t OwnerOf(MeshId id) const { return static_cast<std::uint32_t>(id % count()); }
  [[nodiscard]] bool Owns(MeshId id) const { return OwnerOf(id) == index(); }

  // ---- collectives ----

  // Every shard's status: OK on every shard when all are OK, otherwise on every shard the
  // status of the lowest failing shard.
  [[nodiscard]] virtual Status Agree(const Status& local) = 0;
  // root's bytes, on every shard.
  [[nodiscard]] virtual std::string Broadcast(const std::string& bytes, std::uint32_t root) = 0;
  // Every shard's bytes, by shard, on every shard.
  [[nodiscard]] virtual std::vector<std::string> AllGather(const std::string& bytes) = 0;
  // Every shard's bytes, by shard, on root (empty elsewhere): what only one shard combines.
  [[nodiscard]] virtual std::vector<std::string> Gather(const std::string& bytes, std::uint32_t root) = 0;
  // One step round the ring: sends bytes to shard index + 1 and returns what index - 1 sent.
  [[nodiscard]] virtual std::string RingShift(const std::string& bytes) = 0;
  // Makes one write durable on every shard or on none (each shard passing its own part, the
  // empty batch included): the commit point of every write of a database.
  [[nodiscard]] virtual Status Commit(ShardWrite& write, bool sync) = 0;

  // A count summed over the shards, on every shard (made of AllGather).
  [[nodiscard]] std::uint64_t Sum(std::uint64_t value);

  // ---- at open (not collective) ----

  // What the last commit left: its generation, which every shard will hold (a pending write of
  // a later one is dropped, of this one applied), and the least id the next insert may take
  // (a database sharded by an earlier version kept its id counter there). Both 0 with one
  // shard, where no write is ever pending.
  struct Committed {
    std::uint64_t generation = 0;
    MeshId next_id = 0;
  };
  [[nodiscard]] virtual Result<Committed> LastCommit() const = 0;
};

// One shard that is the whole database: every exchange the identity, every commit one atomic
// store write.
[[nodiscard]] std::shared_ptr<Shards> LocalShards();

// Opens one shard (a database directory) of a database whose shards talk through `shards`:
// what a sharded database opens on each rank. A write a failure left pending is finished or
// dropped as shards->LastCommit() says before anything reads the store. Collective when
// shards agree on nothing else yet: every shard opens its own, and each checks that every other
// opened (a failure on one is every shard's).
[[nodiscard]] Result<std::unique_ptr<Database>> OpenShard(const std::string& path, const Options& options,
                                                          std::shared_ptr<Shards> shards);

// The generation of the last commit a shard applied (what a reader of every shard compares,
// so that it never pairs one shard's state with another's older one): 0 for a database that
// never was a shard. `db` must be what OpenShard returned.
[[nodiscard]] Result<std::uint64_t> AppliedGeneration(const Database& db);

// Database::Open hands every path to the opener a program that serves sharded databases sets
// (shapedb-mpi); without one, a sharded database's folder is NotSupported. Set it before any
// database is opened; an empty function clears it.
using ShardedOpener = std::function<Result<std::unique_ptr<Database>>(const std::string& path, const Options& options)>;
void SetShardedOpener(ShardedOpener opener);
// The opener set (empty: none), and the NotSupported of a sharded folder without one.
[[nodiscard]] ShardedOpener CurrentShardedOpener();
[[nodiscard]] Status ShardedDatabaseNeedsOpener(const std::string& path);
// Whether `path` holds a sharded database (its manifest).
[[nodiscard]] bool IsShardedDatabase(const std::string& path);
// The manifest's file name in a sharded database's folder.
inline constexpr const char* kShardManifestName = "manifest.json";

}  // namespace shapedb
SHAPEDB_API_END
