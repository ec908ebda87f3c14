// shapedb-mpi serve (issue 22, item 3): an HTTP/JSON server on rank 0 over the sharded
// database. Rank 0 listens; each request that needs the shards is handed to rank 0's main
// thread (the only one that calls MPI), which broadcasts it to every rank, runs the sharded
// operation with them and answers. The other ranks wait for the next request meanwhile.
//   GET  /api/health                     {"ok": true, "shards": P}
//   GET  /api/info                       the manifest and the number of meshes
//   GET  /api/query?id=ID[&top=N]        a sharded query by stored id
//   POST /api/query[?top=N]              a sharded query with the mesh file in the body
//                                        (?format=off|obj|ply|stl, default off)
//   POST /api/meshes[?class=C&name=N]    inserts a mesh (multipart field "mesh", as `shapedb
//                                        serve` takes it, or the file as the body with
//                                        ?format=off|obj|ply|stl): 201 {"inserted": ID, ...}
//   DELETE /api/meshes/ID                removes a mesh: {"removed": ID, ...}
//   PUT /api/meshes/ID/class?class=C     moves it into an existing class ("": none)
//   POST /api/shutdown                   stops every rank
// Queries take `shapedb serve`'s query parameters (top, exhaustive, candidates, k, ...). Writes
// and shutdown need the token: header "Authorization: Bearer TOKEN" (as `shapedb serve`) or
// "X-Shapedb-Token: TOKEN". A write is the sharded insert or remove (mpi/sharded_maintenance.h),
// committed on every shard before the answer; later queries see it.
#pragma once

#include <string>

#include <nlohmann/json.hpp>

#include "mpi/sharded_database.h"

namespace shapedb::mpi {

struct ShardedServerOptions {
  std::string host = "127.0.0.1";  // loopback unless asked
  int port = 8080;                 // 0: any free port (printed)
  std::string token;               // what writes and /api/shutdown need; empty: refused
  int threads = 4;                 // HTTP worker threads on rank 0
};

// The JSON of one sharded query's result (what `query --json` prints per query, and the
// server answers).
[[nodiscard]] nlohmann::json ShardedQueryJson(const nlohmann::json& query, const QueryResult& result);

// Serves the sharded database in folder `dir` (this rank's shard open in `shard`) until
// /api/shutdown (every rank returns then). Prints {"listening": "HOST:PORT"} on rank 0's
// stdout once it listens.
[[nodiscard]] Status ServeSharded(const Comm& comm, const std::string& dir, OpenShard* shard,
                                  const ShardedServerOptions& options);

}  // namespace shapedb::mpi
