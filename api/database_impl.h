// The Database facade: validates input, computes what a mesh needs (engine/) and commits it
// in one atomic batch (storage/). One writer at a time; readers use snapshots and never wait.
#pragma once

#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <utility>
#include <vector>

#include "shapedb/database.h"
#include "engine/distinction/batch_distinction.h"
#include "engine/pds/search.h"
#include "storage/distinction_codec.h"
#include "storage/store.h"

namespace shapedb {

// A mesh ready to commit: validated geometry, its record without an id yet, and its
// descriptors.
struct PreparedMesh {
  Mesh mesh;
  MeshInfo info;
  ShapeDescription description;
  GlobalDescriptors global;
};

// The PCA bases of one generation, immutable once published.
struct PcaSet {
  storage::PcaState state;
  // (type, scale index) -> basis.
  std::map<std::pair<int, int>, storage::PcaRecord> bases;

  [[nodiscard]] const storage::PcaRecord* Find(DescriptorType type, std::size_t scale) const {
    const auto it = bases.find({static_cast<int>(type), static_cast<int>(scale)});
    return it == bases.end() ? nullptr : &it->second;
  }
};

// Feature sets for priority-driven search, read from one snapshot: per scale and mesh (in id
// order) all sample points as a query and the selected ones as a target; null where a mesh
// has no distinction yet.
struct PdsIndex {
  std::uint64_t generation = 0;
  bool complete = false;
  std::vector<double> scales;
  std::vector<MeshInfo> meshes;
  std::vector<std::vector<std::shared_ptr<const engine::PdsFeatures>>> full, selected;
  // Per scale and mesh: the stored distinction (or predicted) scores and the spacing, so that
  // an evaluation can reselect features with another cap.
  std::vector<std::vector<std::vector<double>>> priority;
  std::vector<std::vector<std::vector<double>>> predicted;
  std::vector<std::vector<double>> min_length;
  // Per scale: the likelihood model (predicts query distinction), and every classified mesh's
  // full descriptors, the lists a new query's RTDs are measured against.
  std::vector<storage::LikelihoodModel> likelihood;
  std::vector<engine::DescriptorSet> classified;
  std::uint64_t sequence = 0;  // the snapshot it was read from
  [[nodiscard]] int Find(MeshId id) const;
};

// A PDS configuration of the evaluation: the base one and the ablations of Table 5.2.
struct PdsVariant {
  engine::PdsParams params;
  bool distinct = true;    // targets reduced to their selected features
  double scale_only = 0;   // > 0: match only at this scale (otherwise every scale, costs summed)
  int fast_features = 0;   // > 0: query with only this many of its features per scale, the most
                           // distinctive by predicted distinction (fast mode, §7)
  bool soft = false;       // incomplete scales cost the query's worst complete match there plus
                           // their partial cost, instead of ranking after every complete target
  int max_features = -1;   // >= 0: reselect each target's features from its stored scores with
                           // this cap (0: as many as the spacing allows); -1: the stored selection
};

// Leave-one-out PDS distances among meshes: row q ranks the others complete-first by cost.
[[nodiscard]] Result<std::vector<float>> PdsDistanceMatrix(const PdsIndex& index, const std::vector<MeshId>& meshes,
                                                           const PdsVariant& variant);

class DatabaseImpl final : public Database {
 public:
  // Database::Open on a given RocksDB environment (null: the operating system's); the
  // fault-injection tests open databases on a failing file system through it.
  [[nodiscard]] static Result<std::unique_ptr<Database>> OpenOn(const std::string& path, const Options& options,
                                                                std::shared_ptr<rocksdb::Env> env);

  DatabaseImpl(std::string path, Options options, std::unique_ptr<storage::Store> store, MeshId next_id,
               storage::DescriptorConfig config, std::shared_ptr<const PcaSet> pca);

  Result<MeshId> Insert(const Mesh& mesh, const InsertOptions& options) override;
  Result<MeshId> InsertFile(const std::string& path, const InsertOptions& options) override;
  Status Remove(MeshId id, const WriteOptions& options) override;
  Status SetClass(MeshId id, std::string_view class_name, const WriteOptions& options) override;

  Result<MeshInfo> Get(MeshId id) const override;
  Result<Mesh> GetGeometry(MeshId id) const override;
  Result<MeshId> FindByName(std::string_view name) const override;
  Result<std::vector<MeshInfo>> List() const override;
  Result<std::vector<ClassInfo>> Classes() const override;
  Result<Classification> GetClassification() const override;

  Result<ClassificationReport> ImportClassification(const Classification& cla,
                                                    const WriteOptions& options) override;
  Result<ImportReport> ImportCollection(const std::string& cla_path, const std::string& model_dir,
                                        const ImportOptions& options) override;

  Result<StoredDescriptors> GetDescriptors(MeshId id) const override;
  const DescriptorOptions& descriptor_config() const override { return config_.options; }
  Result<PcaInfo> GetPcaInfo() const override;
  Result<BuildReport> Build(const BuildOptions& options) override;
  Result<std::vector<StorageItem>> MeshStorage(MeshId id) const override;
  Result<MeshDistinction> GetDistinction(MeshId id) const override;
  Result<DistinctionInfo> GetDistinctionInfo() const override;
  Status ExportHeatmap(MeshId id, std::size_t scale, const std::string& path) const override;
  Result<std::vector<float>> DistanceMatrix(const std::vector<MeshId>& meshes, std::string_view method) const override;
  Result<QueryResult> Query(const Mesh& mesh, const QueryOptions& options) const override;
  Result<QueryResult> QueryFile(const std::string& path, const QueryOptions& options) const override;
  Result<QueryResult> QueryById(MeshId id, const QueryOptions& options) const override;
  Result<ClassifyResult> Classify(const Mesh& mesh, const QueryOptions& options) const override;

  Status Check(CheckReport* report) const override;
  const std::string& path() const override { return path_; }

  // Reads the descriptor configuration and PCA bases of an opened store, writing the
  // configuration from options when the database is new.
  static Status LoadDerivedState(storage::Store* store, const Options& options, storage::DescriptorConfig* config,
                                 std::shared_ptr<const PcaSet>* pca);

 private:
  // Validates, measures and describes a mesh outside the writer lock (the expensive part).
  Result<PreparedMesh> Prepare(Mesh mesh, std::uint64_t dropped, const ImportInfo* import,
                               const InsertOptions& options) const;
  // Commits prepared meshes in one atomic batch, assigning consecutive ids; fails as a whole.
  Result<std::vector<MeshId>> CommitMeshes(std::vector<PreparedMesh> meshes, bool sync);
  // Adds a mesh's samples and descriptors (compressed too when a complete basis exists).
  void AddDescriptorRecords(storage::Store::Batch* batch, MeshId id, const PreparedMesh& p, const PcaSet* pca) const;
  // Deletes every descriptor record a mesh may have.
  void DeleteDescriptorRecords(storage::Store::Batch* batch, MeshId id) const;
  // Adds to batch a top-level class record for class_name if it does not exist yet.
  // Requires write_mu_.
  Status EnsureClass(storage::Store::Batch* batch, const std::string& class_name,
                     std::vector<std::string>* created);
  Result<std::uint32_t> NextClassOrder() const;
  // Distinction, RTDs, likelihood models, predictions and selections of every mesh from the
  // current compressed HSDs (database_distinction.cc). Requires write_mu_.
  Status BuildDistinction(const BuildOptions& options, BuildReport* report);
  Result<std::optional<storage::DistinctionState>> ReadDistinctionState(const storage::Store::Snapshot* snap) const;
  // Any change to the meshes or their classes makes stored distinction stale: clears the
  // state's complete flag in the same batch. Requires write_mu_.
  Status MarkDistinctionStale(storage::Store::Batch* batch) const;
  void DeleteDistinctionRecords(storage::Store::Batch* batch, MeshId id) const;
  Result<std::shared_ptr<const PdsIndex>> LoadPdsIndex(const storage::Store::Snapshot* snap) const;
  // The index of the state `snap` shows, from the cache when nothing changed since it was read.
  Result<std::shared_ptr<const PdsIndex>> PdsIndexAt(const storage::Store::Snapshot* snap) const;
  // The search shared by Query and QueryById: query features per scale (all its points).
  Result<QueryResult> Search(const PdsIndex& index, const std::vector<std::shared_ptr<const engine::PdsFeatures>>& query,
                             const std::vector<std::vector<double>>& predicted, int exclude, const QueryOptions& options) const;
  std::shared_ptr<const PcaSet> pca() const;

  const std::string path_;
  const Options options_;
  std::unique_ptr<storage::Store> store_;
  const storage::DescriptorConfig config_;
  mutable std::mutex write_mu_;
  MeshId next_id_;  // guarded by write_mu_
  mutable std::mutex index_mu_;
  mutable std::shared_ptr<const PdsIndex> index_cache_;  // guarded by index_mu_
  mutable std::mutex pca_mu_;
  std::shared_ptr<const PcaSet> pca_;  // guarded by pca_mu_; replaced whole, never mutated
};

// Names are unique keys and appear in .cla files, so they must be non-empty and free of
// whitespace and control characters.
[[nodiscard]] Status ValidateName(std::string_view name, const char* what);

// Rounds every value to float16 and back: what a raw HSD becomes once stored.
[[nodiscard]] DescriptorMatrix RoundToHalf(const DescriptorMatrix& m);

}  // namespace shapedb
