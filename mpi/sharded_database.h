// The sharded commands other than build (issue 22): init, import, check and info, each run by
// every rank at once on its own shard, with the manifest written by rank 0 once every shard
// did its part.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "api/database_impl.h"
#include "mpi/shards.h"

namespace shapedb::mpi {

// This rank's open shard and the manifest it was opened under.
struct OpenShard {
  ShardManifest manifest;
  std::unique_ptr<Database> db;
  DatabaseImpl* impl = nullptr;  // db, as the library's implementation
};

// Creates an empty sharded database of comm.size() shards in `dir` (AlreadyExists when a
// manifest is there).
[[nodiscard]] Status ShardedInit(const Comm& comm, const std::string& dir, const Options& options);
// Opens this rank's shard: InvalidArgument unless the manifest has comm.size() shards.
[[nodiscard]] Result<OpenShard> OpenShardOf(const Comm& comm, const std::string& dir, const Options& options);

struct ShardedImportReport {
  std::uint64_t inserted = 0;                                    // over all shards
  std::vector<std::pair<std::string, std::string>> failures;    // on rank 0: every shard's
  MeshId first_id = 0, next_id = 0;                              // the ids the .cla's models got
};
// Imports a classified collection as `shapedb import` does into one database: the .cla's
// models in order get consecutive ids from the manifest's next_id, each imported by the shard
// its id maps to; every shard merges the whole hierarchy. Into a built sharded database, the
// models are inserted with their lists maintained on every shard, as one maintained database
// imports (ShardedInsertMany; ids consecutive over the models imported), into existing
// classes only (FailedPrecondition naming a new one).
[[nodiscard]] Status ShardedImport(const Comm& comm, const std::string& dir, OpenShard* shard,
                                   const std::string& cla_path, const std::string& model_dir,
                                   ShardedImportReport* report);

// After a sharded build: the manifest records it.
[[nodiscard]] Status MarkBuilt(const Comm& comm, const std::string& dir, OpenShard* shard);

struct ShardedCheckReport {
  std::vector<CheckReport> shards;  // on rank 0: each shard's own check (and its deep comparison)
  bool deep_recomputed = false;     // distinction was recomputed across the ranks and compared
  std::uint64_t meshes = 0;         // over all shards
  std::vector<std::string> problems;  // on rank 0: problems across shards
};
// Each shard's Check, that every mesh lives on the shard its id maps to, that no id reaches the
// manifest's next_id, and that every shard holds the same classes, PCA bases, likelihood
// models and distinction state. With `deep`, distinction is then recomputed from scratch across
// the ranks (with the stored likelihood models, as one database's deep check does) and every
// shard's records and R-lists compared with its part (CompareDistinction).
[[nodiscard]] Status ShardedCheck(const Comm& comm, OpenShard* shard, bool deep, ShardedCheckReport* report);

}  // namespace shapedb::mpi
