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
  // A build replaces what the in-memory maintained state describes (requires the writer lock).
  static void DropMaintained(DatabaseImpl& db) { db.maintained_.Drop(); }
};

}  // namespace shapedb::mpi
