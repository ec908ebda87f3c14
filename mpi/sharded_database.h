// A sharded database under MPI (issue 35): the public Database interface on rank 0, over one
// shard per rank. Each call is broadcast to every rank with its arguments (mpi/message.h), and
// every rank runs the same method of its own shard (a DatabaseImpl opened through the seam,
// api/shards.h), which asks the other shards for what only all of them know. What a call
// returns is rank 0's, or for the reads of one mesh's records the answer of the shard that
// holds it, or for lists and counts every shard's answers merged. Calls are serialized (the
// ranks run them in one order); the server, the commands and their JSON use it as they use a
// database of one process.
//
// Ranks share a file system: the paths a call names (an import's folder, a file to insert) are
// read on the ranks that need them.
#pragma once

#include "api/shards.h"
#include "mpi/comm.h"

namespace shapedb::mpi {

// The opener shapedb-mpi registers on rank 0 (SetShardedOpener): every path opens as a sharded
// database of comm.size() shards, created when missing and allowed.
[[nodiscard]] ShardedOpener ShardedOpenerOn(const Comm& comm);

// Ranks 1 and up: run the calls rank 0's databases broadcast until rank 0 stops them. Returns
// the process's exit code.
int RunFollower(const Comm& comm);
// Rank 0, when its program is done: every follower returns.
void StopFollowers(const Comm& comm);

}  // namespace shapedb::mpi
