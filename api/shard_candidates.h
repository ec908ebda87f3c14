// The candidate stage of a query over several shards (api/shards.h), chosen as one database of
// the same meshes chooses it (index/candidate_index.h):
//   - the index: one k-means over every shard's selected features, fitted on shard 0 on exactly
//     the rows one database would sample (CentroidSample of the rows in global id order), its
//     centroids broadcast; each shard groups its own rows around them. Every distance the index
//     measures is a fixed sum of its two rows, so a row is as near on its shard as in one index;
//   - a query: each shard proposes, per query feature and scale, its `candidate_neighbors`
//     nearest targets with their distances; shard 0 merges them (nearest first, ties by id: one
//     database's position order), votes with the single database's function
//     (index::VoteForCandidates) and broadcasts the `candidates` chosen; each shard then searches
//     those it owns.
// With no more eligible targets over all shards than `candidates`, or exhaustive settings,
// every eligible target is searched, as one database does.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "api/feature_index.h"
#include "api/shards.h"

namespace shapedb {

// A shard's part of the global candidate index, for the feature sets it was built on.
struct ShardCandidateIndex {
  std::shared_ptr<const FeatureSets> sets;  // this shard's, which the index describes
  std::vector<MeshId> ids;                  // every shard's meshes, ascending: global positions
  std::vector<std::uint32_t> global_of;     // per position in sets->meshes, its global position
  // Per scale: this shard's rows grouped around the centroids of all shards' rows (owners:
  // positions in sets->meshes).
  std::vector<std::unique_ptr<index::CandidateIndex>> scales;
};

// Builds the index over `sets` (this shard's latest feature sets) on every shard at once (a collective).
[[nodiscard]] Status BuildShardCandidates(Shards& shards, std::shared_ptr<const FeatureSets> sets,
                                          ShardCandidateIndex* out);

// The targets this shard searches for a query (positions in sets.meshes, ascending), on every
// shard at once: `eligible` are this shard's eligible targets (ascending), `query` the query's
// features at the `scales` searched. The index is (re)built through `cache` when a shard's sets
// are not the ones it describes. `chosen` receives the number of targets searched over all
// shards, `eligible_total` the number eligible.
[[nodiscard]] Status ShardedSearchedTargets(Shards& shards, const std::shared_ptr<const FeatureSets>& sets,
                                            const std::vector<std::size_t>& eligible,
                                            const std::vector<const engine::PdsFeatures*>& query,
                                            const std::vector<std::size_t>& scales, const engine::PdsSettings& settings,
                                            ShardCandidateIndex* cache, std::vector<std::size_t>* searched,
                                            std::uint64_t* chosen, std::uint64_t* eligible_total);

}  // namespace shapedb
