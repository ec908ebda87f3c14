// The describing half of the database: a mesh's descriptor records, the descriptor
// configuration and PCA bases an opened database reads, and Build's first half (fit or resume
// the PCA bases, then compress every mesh with them).
#pragma once

#include <functional>
#include <map>
#include <memory>
#include <vector>

#include "api/prepared_mesh.h"
#include "api/shards.h"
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
// On shards (a collective): bases fitted once on every shard's rows, each shard compressing its
// own meshes.
[[nodiscard]] Status BuildPca(storage::Store* store, const storage::DescriptorConfig& config, CurrentPca* pca,
                              const BuildOptions& options, BuildReport* report, Shards& shards);

// The pieces of BuildPca:
// Evenly spread meshes (of `ids`, in id order) to fit a basis on: all of them when their rows
// fit max_rows.
[[nodiscard]] std::vector<MeshId> PickFitMeshes(const std::vector<MeshId>& ids, int points, int max_rows);
// The rows a generation of bases is fitted on, per scale index: #meshes * #P by 512 raw HSDs
// as stored and #meshes * #P by 4352 FSDs described again from the geometry (FSDs are never
// stored raw), mesh by mesh in the order given.
struct FitRows {
  std::vector<DescriptorMatrix> hsd, fsd;
  std::size_t hsd_meshes = 0, fsd_meshes = 0;
};
[[nodiscard]] Result<FitRows> ReadFitRows(const storage::Store& store, const storage::DescriptorConfig& config,
                                          const std::vector<MeshId>& hsd_meshes, const std::vector<MeshId>& fsd_meshes);
// The coordinates a type's descriptors are compressed to: ~10% of the dimensions for SD and
// HSD (3 and 51, engine::DefaultPcaComponents), and for FSD as many as for HSD: FSD's leading
// 51 principal coordinates retrieve as well as its 435 (~10%) did on the PSB training half
// (leave-one-out DCG 75.4 and 75.4, NN 78.9 and 79.1: docs/benchmarks.md, "Descriptors") at
// HSD's distinction time, memory and search cost. Bases fitted before keep their 435.
[[nodiscard]] int CompressedDimension(DescriptorType type);
// One basis: type's descriptors at scale index scale_index, fitted on data (#rows by the
// type's dimension), as generation `generation`.
[[nodiscard]] Result<storage::PcaRecord> FitBasis(DescriptorType type, std::size_t scale_index,
                                                  const DescriptorMatrix& data, std::uint64_t generation,
                                                  std::uint64_t fitted_meshes);
// Bases of every type and scale fitted on rows, as generation `generation` (incomplete).
[[nodiscard]] Result<std::shared_ptr<PcaSet>> FitBasesOnRows(const storage::DescriptorConfig& config,
                                                             std::uint64_t generation, const FitRows& rows);
// Writes bases and their (incomplete) state in one synced batch.
[[nodiscard]] Status WriteBases(storage::Store* store, const PcaSet& bases);
// Compresses with `bases` every mesh of `ids` not yet compressed with their generation, a few
// meshes per atomic write (options.progress sees the count of `ids` done).
[[nodiscard]] Status CompressMeshes(storage::Store* store, const storage::DescriptorConfig& config, const PcaSet& bases,
                                    const std::vector<MeshId>& ids, const BuildOptions& options, BuildReport* report);
// An import's own bases (Database::ImportCollection and ImportFolder into a database with no
// meshes): fitted as a build with default options fits them (PickFitMeshes over the import's
// files, in its order, rather than over stored ids: the same meshes when every file imports),
// on the very descriptions the import then inserts, so that no mesh is described twice.
// `prepare(positions)` describes the import's files at those positions (of `count`) and
// returns their prepared meshes or failures, in that order.
using PrepareFiles = std::function<std::vector<Result<PreparedMesh>>(const std::vector<std::size_t>&)>;
struct ImportBases {
  // Generation `generation`, not yet marked complete or written; null when fewer than 2 of
  // the sampled files could be described.
  std::shared_ptr<PcaSet> bases;
  // Every sampled file's prepared mesh (or failure), by position. With bases: compressed with
  // them, their raw FSDs (which a store never keeps) dropped to bound the memory held.
  std::map<std::size_t, Result<PreparedMesh>> prepared;
  std::uint64_t fitted_on = 0;  // meshes the bases were fitted on
};
[[nodiscard]] Result<ImportBases> FitImportBases(const storage::DescriptorConfig& config, std::uint64_t generation,
                                                 std::size_t count, const PrepareFiles& prepare);
// Marks the bases complete at `completed_unix_ms` (written, then published to `pca`) unless
// they are.
[[nodiscard]] Status CompleteBases(storage::Store* store, CurrentPca* pca, const std::shared_ptr<const PcaSet>& next,
                                   std::int64_t completed_unix_ms);

}  // namespace shapedb
