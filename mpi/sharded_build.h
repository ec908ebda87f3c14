// The sharded build (issue 22, item 2): Build's two halves run by every rank on its own shard,
// with what only all shards together know exchanged between the ranks, so that every shard ends
// up with the records one database of all the meshes would hold for its meshes.
//   PCA: the fit meshes are chosen from every shard's ids as one database chooses them; their
//        rows are gathered on rank 0, which fits the bases once and broadcasts them; each rank
//        writes them and compresses its own meshes.
//   Distinction (maintained, R-truncated): each scale's compressed descriptors of the classified
//        meshes travel round the ring of ranks one shard's block at a time; each rank merges the
//        block's nearest meshes into the lists of its own descriptors (exact, the same distances
//        and ties as one database's lists), so that no rank holds more than its own block and
//        the two in flight. The likelihood Gaussian is fitted on rank 0 on the rows one database
//        would pick, and the predictor on every classified descriptor's likelihood and score,
//        gathered there; then each rank makes and writes its meshes' records with the functions
//        a single build uses.
#pragma once

#include <cstdint>

#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "api/database_impl.h"
#include "api/distinction_build.h"
#include "mpi/shard_lists.h"
#include "mpi/shards.h"

namespace shapedb::mpi {

struct ShardedBuildReport {
  BuildReport build;                // this rank's (classified_meshes: over all shards)
  std::uint64_t meshes = 0;         // over all shards
  std::uint64_t own_meshes = 0;     // on this rank's shard
  double pca_seconds = 0;           // fit, broadcast and compression
  double ring_seconds = 0;          // the lists: products with each block and the ring steps
  double model_seconds = 0;         // likelihood models, records
  double write_seconds = 0;
  std::uint64_t bytes_sent = 0;     // by this rank during the build
};

// Every rank's meshes: this shard's (checked to live on the shard their ids map to) and every
// shard's ids and classes, in id order (that all shards describe alike is checked too).
[[nodiscard]] Status GatherMeshes(const Comm& comm, const DatabaseImpl& shard, std::vector<MeshInfo>* own,
                                  std::vector<std::pair<MeshId, std::string>>* all);

// This shard's part of a distinction computation over every shard, under `state` (maintained):
// its meshes' records and lists, with `fixed_models` (per scale) as they are, or fitted across
// the ranks when null. What the build writes and the deep check compares with.
struct ShardedComputed {
  ComputedDistinction c;                      // this shard's meshes; c.state.classified_meshes over all
  std::unique_ptr<GlobalClasses> classes;     // what the views score with
  std::vector<std::unique_ptr<ShardLists>> views;  // per scale
  double ring_seconds = 0, model_seconds = 0;
};
[[nodiscard]] Status ComputeShardedDistinction(const Comm& comm, const DatabaseImpl& shard,
                                               const std::vector<MeshInfo>& own,
                                               const std::vector<std::pair<MeshId, std::string>>& all,
                                               const storage::DistinctionState& state,
                                               const std::vector<storage::LikelihoodModel>* fixed_models,
                                               ShardedComputed* out);

// Runs on every rank at once, each with its own shard (opened writable) of a sharded database of
// comm.size() shards. A failure on any rank is the failure of every rank.
[[nodiscard]] Status ShardedBuild(const Comm& comm, DatabaseImpl* shard, const BuildOptions& options,
                                  ShardedBuildReport* report);

}  // namespace shapedb::mpi
