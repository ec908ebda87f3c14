// shapedb-mpi: the shapedb command line over a sharded database, one shard per MPI rank
// (mpirun -np P shapedb-mpi --db DIR COMMAND ...): the same commands, flags, names and JSON as
// shapedb, which rank 0 runs while the other ranks run its database's calls on their shards.
#include <pthread.h>
#include <signal.h>

#include "api/shards.h"
#include "cli/main.h"
#include "mpi/comm.h"
#include "mpi/sharded_database.h"

int main(int argc, char** argv) {
  // The threads MPI starts never take SIGINT or SIGTERM (they inherit this mask): rank 0's main
  // thread does, as shapedb's does (Ctrl-C stops `serve`, which then stops the other ranks, so
  // that every shard closes cleanly); the other ranks leave them to rank 0.
  sigset_t stop;
  sigemptyset(&stop);
  sigaddset(&stop, SIGINT);
  sigaddset(&stop, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &stop, nullptr);
  const shapedb::mpi::MpiSession session(&argc, &argv);
  const shapedb::mpi::Comm comm;
  if (comm.rank() != 0) return shapedb::mpi::RunFollower(comm);
  pthread_sigmask(SIG_UNBLOCK, &stop, nullptr);
  shapedb::SetShardedOpener(shapedb::mpi::ShardedOpenerOn(comm));
  const int code = shapedb::cli::Main(argc, argv);
  shapedb::SetShardedOpener(nullptr);
  shapedb::mpi::StopFollowers(comm);
  return code;
}
