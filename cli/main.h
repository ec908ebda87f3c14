// The shapedb command line as a function: what the shapedb program runs, and what shapedb-mpi
// runs on rank 0 with sharded databases behind Database::Open.
#pragma once

namespace shapedb::cli {

// Parses argv, runs the command, prints; returns the exit code (0 ok, 1 failure, 2 usage).
int Main(int argc, char** argv);

}  // namespace shapedb::cli
