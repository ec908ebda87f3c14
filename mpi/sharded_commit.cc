#include "mpi/sharded_commit.h"

#include <signal.h>
#include <unistd.h>

#include <cstdlib>
#include <cstring>

#include "mpi/shard_peer.h"
#include "storage/keys.h"

namespace shapedb::mpi {
namespace {

std::string EncodePending(std::uint64_t generation, const storage::Store::Batch& batch) {
  std::string out;
  storage::AppendBigEndian64(&out, generation);
  out += batch.Encode();
  return out;
}

// The test hook of CommitSharded.
void MaybeDie(const Comm& comm, const char* step) {
  const char* at = std::getenv("SHAPEDB_MPI_KILL_AT");
  if (at == nullptr || std::strcmp(at, step) != 0) return;
  const char* rank = std::getenv("SHAPEDB_MPI_KILL_RANK");
  if (comm.rank() == (rank != nullptr ? std::atoi(rank) : 0)) ::kill(::getpid(), SIGKILL);
}

}  // namespace

Status CommitSharded(const Comm& comm, const std::string& dir, OpenShard* shard, const storage::Store::Batch& batch,
                     ShardManifest next) {
  storage::Store* store = ShardPeer::store(*shard->impl);
  next.generation = shard->manifest.generation + 1;
  {
    storage::Store::Batch prepare;
    prepare.Put(storage::Family::kMeta, storage::kPendingKey, EncodePending(next.generation, batch));
    const Status prepared = store->Write(prepare, /*sync=*/true);
    MaybeDie(comm, "prepared");  // this rank prepared, the others may not know yet
    SHAPEDB_RETURN_IF_ERROR(comm.Agree(prepared));
  }
  SHAPEDB_RETURN_IF_ERROR(comm.Agree(comm.rank() == 0 ? WriteManifest(dir, next) : Status::OK()));
  shard->manifest = next;
  MaybeDie(comm, "committed");
  // Committed: from here a failure is repaired by recovery, never rolled back.
  Result<storage::Store::Batch> apply = storage::Store::Batch::Decode(batch.Encode());
  if (apply.ok()) apply->Delete(storage::Family::kMeta, storage::kPendingKey);
  return comm.Agree(apply.ok() ? store->Write(*apply, /*sync=*/true) : apply.status());
}

Status RecoverShard(OpenShard* shard, bool* applied) {
  *applied = false;
  storage::Store* store = ShardPeer::store(*shard->impl);
  SHAPEDB_ASSIGN_OR_RETURN(std::optional<std::string> pending,
                           store->Get(nullptr, storage::Family::kMeta, storage::kPendingKey));
  if (!pending) return Status::OK();
  if (pending->size() < 8) return Status::Corruption("the shard's pending batch is malformed");
  const std::uint64_t generation = storage::ReadBigEndian64(*pending);
  storage::Store::Batch apply;
  if (generation <= shard->manifest.generation) {
    SHAPEDB_ASSIGN_OR_RETURN(apply, storage::Store::Batch::Decode(std::string_view(*pending).substr(8)));
    *applied = true;
  }
  apply.Delete(storage::Family::kMeta, storage::kPendingKey);
  return store->Write(apply, /*sync=*/true);
}

}  // namespace shapedb::mpi
