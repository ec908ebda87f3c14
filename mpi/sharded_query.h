// The sharded query by stored id or by file (issue 22, item 3): the shard that owns the query mesh sends
// its features (all its points, with their RTDs and predicted distinction) to every rank; each
// rank searches its own targets with them; rank 0 merges the ranks' best N by the one ranking
// rule (engine::RanksBefore, ties by id as one database's position order breaks them). In
// exhaustive mode the result equals one database's query of the same meshes. The candidate
// stage is not sharded yet: a sharded query always searches every target.
#pragma once

#include <vector>

#include "api/database_impl.h"
#include "mpi/shards.h"

namespace shapedb::mpi {

struct ShardedQueryResult {
  MeshId query = 0;
  QueryResult result;  // on rank 0: the merged best matches; targets and searched over all shards
};

// Runs on every rank at once. NotFound (on every rank) when no shard holds the id.
[[nodiscard]] Status ShardedQueryById(const Comm& comm, const DatabaseImpl& shard, std::uint32_t shards, MeshId id,
                                      const QueryOptions& options, ShardedQueryResult* out);

// The same for a mesh file: rank 0 describes it; its RTDs are measured against the classified
// meshes of every shard (each rank measures its own; rank 0 sorts them all), as one database
// measures them against its own.
[[nodiscard]] Status ShardedQueryFile(const Comm& comm, const DatabaseImpl& shard, const std::string& path,
                                      const QueryOptions& options, ShardedQueryResult* out);

}  // namespace shapedb::mpi
