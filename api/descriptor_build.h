// The describing half of the database: a mesh's descriptor records, the descriptor
// configuration and PCA bases an opened database reads, and Build's first half (fit or resume
// the PCA bases, then compress every mesh with them).
#pragma once

#include <memory>

#include "api/prepared_mesh.h"
#include "shapedb/database.h"
#include "storage/store.h"

namespace shapedb {

// Adds a mesh's samples and descriptors to batch (compressed ones too when p was compressed
// with the complete bases `pca`).
void AddDescriptorRecords(storage::Store::Batch* batch, MeshId id, const PreparedMesh& p, const PcaSet* pca);
// Deletes every descriptor record a mesh may have.
void DeleteDescriptorRecords(storage::Store::Batch* batch, MeshId id, const storage::DescriptorConfig& config);

// The descriptor configuration and PCA bases of an opened store; a new database's
// configuration is written from options.
[[nodiscard]] Status LoadDescriptorState(storage::Store* store, const Options& options,
                                         storage::DescriptorConfig* config, std::shared_ptr<const PcaSet>* pca);

// Fits PCA bases per scale and type (or resumes an interrupted build, or keeps complete bases
// unless options.refit) and compresses every mesh not yet compressed with them, a few meshes
// per atomic write; publishes the bases to `pca` as they are written. Requires the writer lock.
[[nodiscard]] Status BuildPca(storage::Store* store, const storage::DescriptorConfig& config, CurrentPca* pca,
                              const BuildOptions& options, BuildReport* report);

}  // namespace shapedb
