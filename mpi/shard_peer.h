// The sharded commands' access to a shard's internals (DatabaseImpl befriends this class): the
// store, the descriptor configuration, the PCA bases and the writer lock, so that a sharded
// build runs Build's steps on each shard with what the ranks exchanged.
#pragma once

#include <mutex>

#include "api/database_impl.h"

namespace shapedb::mpi {

class ShardPeer {
 public:
  static storage::Store* store(DatabaseImpl& db) { return db.store_.get(); }
  static const storage::DescriptorConfig& config(const DatabaseImpl& db) { return db.config_; }
  static CurrentPca* pca(DatabaseImpl& db) { return &db.pca_; }
  static std::mutex& writer(DatabaseImpl& db) { return db.write_mu_; }
  // The feature sets of the shard's latest state (what its queries search).
  static Result<std::shared_ptr<const FeatureSets>> Features(const DatabaseImpl& db) {
    const auto snap = db.store_->GetSnapshot();
    return db.features_.At(*snap);
  }
  // The shard's own part of a query: its targets searched with the query's features.
  static Result<QueryResult> Search(const DatabaseImpl& db, const FeatureSets& sets,
                                    const std::vector<std::shared_ptr<const engine::PdsFeatures>>& query,
                                    const std::vector<std::vector<double>>& predicted, int exclude,
                                    const engine::PdsSettings& settings) {
    return db.Search(sets, {}, query, predicted, exclude, settings);
  }
  // A build replaces what the in-memory maintained state describes (requires the writer lock).
  static void DropMaintained(DatabaseImpl& db) { db.maintained_.Drop(); }
};

}  // namespace shapedb::mpi
