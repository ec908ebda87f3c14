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
  static const storage::Store* const_store(const DatabaseImpl& db) { return db.store_.get(); }
  static const storage::DescriptorConfig& config(const DatabaseImpl& db) { return db.config_; }
  static CurrentPca* pca(DatabaseImpl& db) { return &db.pca_; }
  static std::shared_ptr<const PcaSet> bases(const DatabaseImpl& db) { return db.pca_.Get(); }
  static std::mutex& writer(DatabaseImpl& db) { return db.write_mu_; }
  // The feature sets of the shard's latest state (what its queries search).
  static Result<std::shared_ptr<const FeatureSets>> Features(const DatabaseImpl& db) {
    const auto snap = db.store_->GetSnapshot();
    return db.features_.At(*snap);
  }
  // A query mesh's features and predicted distinction, without RTDs.
  static Status DescribeQuery(const DatabaseImpl& db, const Mesh& mesh, const FeatureSets& sets, const PcaSet& bases,
                              std::vector<std::shared_ptr<engine::PdsFeatures>>* features,
                              std::vector<std::vector<double>>* predicted) {
    return db.DescribeQuery(mesh, sets, bases, features, predicted);
  }
  // The shard's own part of a query: the targets it may search (all but `exclude`), and those it
  // searches (its candidates) searched with the query's features.
  static Result<std::vector<std::size_t>> EligibleTargets(const DatabaseImpl& db, const FeatureSets& sets,
                                                          int exclude, const engine::PdsSettings& settings) {
    return db.EligibleTargets(sets, {}, exclude, settings);
  }
  static Result<QueryResult> SearchAmong(const DatabaseImpl& db, const FeatureSets& sets,
                                         const std::vector<std::size_t>& targets,
                                         const std::vector<std::shared_ptr<const engine::PdsFeatures>>& query,
                                         const std::vector<std::vector<double>>& predicted,
                                         const engine::PdsSettings& settings) {
    return db.SearchAmong(sets, targets, query, predicted, settings);
  }
  // How the shard reads mesh files.
  static const ReadMeshOptions& read_options(const DatabaseImpl& db) { return db.options_.read; }
  // An insert's first half (validate, describe, compress), outside any lock.
  static Result<PreparedMesh> Prepare(const DatabaseImpl& db, ImportedMesh imported, const InsertOptions& options) {
    return db.Prepare(std::move(imported.mesh), imported.info.dropped_degenerate, &imported.info, options);
  }
  // The records of an insert or a remove, without distinction (requires the writer lock).
  static Status StageMeshes(DatabaseImpl& db, std::vector<PreparedMesh>* meshes, storage::Store::Batch* batch,
                            MeshId* next, std::vector<MeshId>* ids) {
    return db.StageMeshes(meshes, batch, next, ids);
  }
  static Result<MeshInfo> StageRemove(DatabaseImpl& db, MeshId id, storage::Store::Batch* batch) {
    return db.StageRemove(id, batch);
  }
  static Result<MeshInfo> StageSetClass(DatabaseImpl& db, MeshId id, const std::string& cls,
                                        storage::Store::Batch* batch) {
    return db.StageSetClass(id, cls, batch);
  }
  // The id counter of the open shard, after a sharded insert committed (requires the lock).
  static MeshId next_id(const DatabaseImpl& db) { return db.next_id_; }
  static void set_next_id(DatabaseImpl& db, MeshId next) { db.next_id_ = next; }
  // A build replaces what the in-memory maintained state describes (requires the writer lock).
  static void DropMaintained(DatabaseImpl& db) { db.maintained_.Drop(); }
};

}  // namespace shapedb::mpi
