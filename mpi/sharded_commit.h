// The coordinated commit of a sharded write (issue 22, item 4): every shard prepares its batch,
// then all commit, so that a rank killed at any moment leaves, after recovery, the whole change
// or none of it on every shard.
//   1. Prepare: each rank writes its batch, encoded, under its shard's meta["pending"] with the
//      manifest generation the write will have (one synced RocksDB write).
//   2. Once every rank prepared, rank 0 writes the manifest with that generation (and whatever
//      else the write changes in it, such as the next id): the commit point.
//   3. Each rank applies its batch and deletes meta["pending"] in one atomic write.
// Recovery (RecoverShard, as every sharded command opens its shard): a pending batch whose
// generation the manifest has reached is applied (step 3); any other is dropped. Applying and
// deleting the pending record in one batch makes replay idempotent: a pending record present is
// a batch not yet applied.
// Why an intent record and the manifest rather than RocksDB's two-phase commit (TransactionDB):
// the shards are ordinary shapedb databases opened by the library's own store (a plain DB with
// merge operators, and secondary instances for readers); TransactionDB would change how every
// database is opened for the sake of sharding, and its prepared transactions still need a
// coordinator's record of the decision, which the manifest already is.
#pragma once

#include <string>

#include "mpi/sharded_database.h"
#include "storage/store.h"

namespace shapedb::mpi {

// Runs on every rank at once; `next` is the manifest the write leaves (its generation is
// ignored: the commit sets it to the current generation + 1). On success shard->manifest is
// `next`. Test hook: with SHAPEDB_MPI_KILL_AT in the environment, rank $SHAPEDB_MPI_KILL_RANK
// (default 0) kills itself with SIGKILL: "prepared", once its own batch is prepared (before
// the ranks agree that all are: the write must vanish); "committed", once the manifest names
// the write's generation (the write must complete on every shard).
[[nodiscard]] Status CommitSharded(const Comm& comm, const std::string& dir, OpenShard* shard,
                                   const storage::Store::Batch& batch, ShardManifest next);

// Applies or drops this shard's pending batch as the manifest decides (local to the rank);
// *applied says whether it applied one (the open database must then be opened again).
[[nodiscard]] Status RecoverShard(OpenShard* shard, bool* applied);

}  // namespace shapedb::mpi
