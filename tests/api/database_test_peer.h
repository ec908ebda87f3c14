// Test access to DatabaseImpl's internals: the two halves of an insert, so that a test can run
// other writes (a refit) between preparing a mesh and committing it; and the write helper and
// the maintained state, so that a test can make a write fail after maintenance began.
#pragma once

#include <vector>

#include "api/database_impl.h"

namespace shapedb {

class DatabaseTestPeer {
 public:
  static Result<PreparedMesh> Prepare(const DatabaseImpl& db, Mesh mesh, const InsertOptions& options) {
    return db.Prepare(std::move(mesh), 0, nullptr, options);
  }
  static Result<std::vector<MeshId>> CommitMeshes(DatabaseImpl& db, std::vector<PreparedMesh> meshes) {
    return db.CommitMeshes(std::move(meshes), /*sync=*/false);
  }
  // A write through the helper whose stage declares an insert of `meshes` (ids as given).
  static Status WriteInsert(DatabaseImpl& db, const std::vector<PreparedMesh>& meshes) {
    return db.Write(false, [&](storage::Store::Batch*, DatabaseImpl::MeshChange* change) {
      change->kind = DatabaseImpl::MeshChange::Kind::kInsert;
      change->inserted = &meshes;
      return Status::OK();
    });
  }
  // The in-memory maintained state (null when none is held). Call with no write running.
  static const MaintainedState* Maintained(const DatabaseImpl& db) { return db.maintained_.state(); }
};

}  // namespace shapedb
