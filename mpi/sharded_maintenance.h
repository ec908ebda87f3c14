// Sharded inserts and removes (issue 22, item 4) on a built sharded database: the change is
// routed to the shard that owns the mesh's id and updates the lists of every shard it changes,
// as one database's maintained distinction would (index::RListMaintainer's rules: a new mesh
// enters a list it beats the threshold of, at its place; a removal shortens the lists that
// held the mesh and searches again, over every shard, those left shorter than R), then every
// shard commits its part in one coordinated commit (sharded_commit.h).
//
// Each rank holds its shard's lists in memory with exact distances for the command's duration:
// loaded from the stored R-lists, their distances measured while every shard's classified
// descriptors pass round the ring once.
#pragma once

#include <string>

#include "mpi/sharded_database.h"

namespace shapedb::mpi {

struct ShardedWriteReport {
  MeshId id = 0;
  std::uint64_t lists_changed = 0;    // over all shards (whole lists rewritten)
  std::uint64_t records_written = 0;  // distinction, RTD and feature records, over all shards
  double load_seconds = 0;            // rank 0: loading the lists
  double seconds = 0;                 // rank 0: the whole write
};

// What a sharded insert takes.
struct ShardedInsertInput {
  std::string path;         // the mesh file, read by rank 0 only (its bytes go to the owner
                            // shard's rank: the ranks need not share a file system)
  std::string class_name;   // an existing class, or "" (unclassified)
  std::string name;         // "": the file's stem
  std::string source_path;  // what the mesh records as its source; "": the file's absolute path
};

// Inserts a mesh file under the manifest's next id, into the shard that id maps to.
// FailedPrecondition unless the sharded database is built (maintained).
[[nodiscard]] Status ShardedInsert(const Comm& comm, const std::string& dir, OpenShard* shard,
                                   const ShardedInsertInput& input, ShardedWriteReport* report);
// Inserts meshes one after another as ShardedInsert inserts each (the lists loaded once),
// committing every `group` of them on every shard at once (an interrupted run leaves whole
// groups). `inputs` pairs each with the key a failure is reported under: a file that cannot be
// read or prepared, or a class that does not exist, is a failure and the others go on (their
// ids stay consecutive). What a sharded import into a built database does.
[[nodiscard]] Status ShardedInsertMany(const Comm& comm, const std::string& dir, OpenShard* shard,
                                       const std::vector<std::pair<std::string, ShardedInsertInput>>& inputs,
                                       std::size_t group, ShardedImportReport* report);
// Moves a mesh into an existing class (or "": unclassified), as one maintained database's
// SetClass does: out of every shard's lists under its old class, into them under the new one;
// nothing when it is in that class already. NotFound for an unknown mesh or class.
[[nodiscard]] Status ShardedSetClass(const Comm& comm, const std::string& dir, OpenShard* shard, MeshId id,
                                     const std::string& class_name, ShardedWriteReport* report);
// Removes a mesh from the shard that owns it; NotFound when it is on none.
[[nodiscard]] Status ShardedRemove(const Comm& comm, const std::string& dir, OpenShard* shard, MeshId id,
                                   ShardedWriteReport* report);

}  // namespace shapedb::mpi
