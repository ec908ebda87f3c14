// The sharded query by stored id or by file (issue 22, item 3): the shard that owns the query mesh sends
// its features (all its points, with their RTDs and predicted distinction) to every rank; the
// ranks choose the candidates together as one database would (mpi/sharded_candidates.h); each
// rank searches its own candidates with them; rank 0 merges the ranks' best N by the one
// ranking rule (engine::RanksBefore, ties by id as one database's position order breaks them).
// The result equals one database's query of the same meshes, with the candidate stage (the
// default) or exhaustive. The target filters (within_class, within_ids) are refused.
#pragma once

#include <vector>

#include "api/database_impl.h"
#include "mpi/sharded_candidates.h"
#include "mpi/shards.h"

namespace shapedb::mpi {

struct ShardedQueryResult {
  MeshId query = 0;
  QueryResult result;  // on rank 0: the merged best matches; targets and searched over all shards
};

// Runs on every rank at once. NotFound (on every rank) when no shard holds the id.
// `candidates` holds the sharded candidate index between queries (built on first use, again
// when a shard's feature sets changed).
[[nodiscard]] Status ShardedQueryById(const Comm& comm, const DatabaseImpl& shard, std::uint32_t shards, MeshId id,
                                      const QueryOptions& options, ShardCandidateIndex* candidates,
                                      ShardedQueryResult* out);

// The same for a mesh file: rank 0 describes it; its RTDs are measured against the classified
// meshes of every shard (each rank measures its own; rank 0 sorts them all), as one database
// measures them against its own.
[[nodiscard]] Status ShardedQueryFile(const Comm& comm, const DatabaseImpl& shard, const std::string& path,
                                      const QueryOptions& options, ShardCandidateIndex* candidates,
                                      ShardedQueryResult* out);

}  // namespace shapedb::mpi
