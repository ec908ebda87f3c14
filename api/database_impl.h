// The Database facade: validates input, computes what a mesh needs (engine/) and commits it
// in one atomic batch (storage/). One writer at a time; readers use snapshots and never wait.
#pragma once

#include <array>
#include <atomic>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "engine/distinction/batch_distinction.h"
#include "engine/pds/search.h"
#include "index/rlist_maintainer.h"
#include "shapedb/database.h"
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
  // The compressed descriptors exactly as the store keeps them (StoredCompression), by
  // (descriptor type, scale index), computed with the PCA bases of `compressed_generation`
  // while preparing, outside the writer lock; recomputed at commit if the bases changed.
  std::map<std::pair<int, int>, DescriptorMatrix> compressed;
  std::optional<std::uint64_t> compressed_generation;  // nullopt: not compressed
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
  DescriptorType descriptor = DescriptorType::kHsd;  // the distinction state's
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

// Everything a distinction build computes from one snapshot, before it is written (and what a
// deep check compares the stored records with).
struct ComputedDistinction {
  storage::DistinctionState state;
  std::vector<MeshInfo> meshes;                  // in id order
  std::vector<storage::LikelihoodModel> models;  // per scale
  // Per scale and mesh.
  std::vector<std::vector<storage::DistinctionRecord>> dist;
  std::vector<std::vector<storage::RtdRecord>> rtds;
  std::vector<std::vector<storage::FeatureRecord>> features;
  // Maintained: per scale, mesh and point the R-list (empty for unclassified meshes).
  std::vector<std::vector<std::vector<storage::RListRecord>>> lists;
  double distinction_seconds = 0, model_seconds = 0;
};

// Maintained distinction in memory (SPEC 3): per scale the R-list maintainer over the
// classified meshes' compressed HSDs, and what reselecting a mesh's features needs.
struct MaintainedState {
  storage::DistinctionState state;
  std::vector<storage::LikelihoodModel> models;
  std::vector<std::unique_ptr<index::RListMaintainer>> scales;
  std::map<std::string, int> class_ids;
  struct MeshCache {
    PointMatrix positions;
    double mean_distance = 0;
    std::vector<std::vector<float>> likelihood, predicted;  // per scale
    bool classified = false;
    // Per scale, the stored encodings of the distinction, RTD and feature records once a
    // write has read or written them: later writes compare against these instead of reading
    // thousands of records back (nullopt: not known, read the store).
    std::vector<std::array<std::optional<std::string>, 3>> stored;
    // Per scale, the RTD distances (#P by ranks) of the cached RTD encoding and the last rank
    // they were made with (-1: none). A row changes only with the first R entries of its
    // list, so a write recomputes only those rows: reading every list's ranks of every
    // touched mesh was most of the time of computing its records.
    std::vector<std::vector<float>> rtd_rows;
    std::vector<int> rtd_length;
  };
  std::map<MeshId, MeshCache> meshes;
  int ClassId(const std::string& name) {
    return class_ids.emplace(name, static_cast<int>(class_ids.size())).first->second;
  }
  [[nodiscard]] DescriptorType descriptor() const { return static_cast<DescriptorType>(state.descriptor_type); }
  [[nodiscard]] storage::DescriptorKind kind() const { return storage::PcaKind(descriptor()); }
};

// The records of one mesh at one scale in maintained mode: scores and RTD prefix from the
// maintainer's lists (NaN scores and no RTD rows when unclassified), features selected by the
// scores (or by predicted distinction). Without with_rtd the RTD record is left empty and
// rtd_length says what it would be made with.
struct MeshScaleRecords {
  storage::DistinctionRecord dist;
  storage::RtdRecord rtd;
  storage::FeatureRecord features;
  int rtd_length = 0;
};
[[nodiscard]] MeshScaleRecords MaintainedMeshRecords(const index::RListMaintainer& m, MeshId id,
                                                     const MaintainedState::MeshCache& c, std::size_t scale,
                                                     const storage::DistinctionState& state, int points,
                                                     bool with_rtd = true);
// Every list of a state has the same length: min(R, classified meshes - 1).
[[nodiscard]] int MaintainedListLength(const index::RListMaintainer& m, const MaintainedState::MeshCache& c,
                                       const storage::DistinctionState& state);
// The last rank of the mesh's RTD record.
[[nodiscard]] int MaintainedRtdLength(const index::RListMaintainer& m, const MaintainedState::MeshCache& c,
                                      const storage::DistinctionState& state);
// A descriptor's stored list: its whole maintained list (R to R + R/2 entries).
[[nodiscard]] storage::RListRecord MaintainedList(const index::RListMaintainer& m, index::Label label,
                                                  std::uint64_t generation);

// A PDS configuration of the evaluation: the base one and the ablations of Table 5.2.
struct PdsVariant {
  engine::PdsParams params;
  bool distinct = true;   // targets reduced to their selected features
  double scale_only = 0;  // > 0: match only at this scale (otherwise every scale, costs summed)
  int fast_features = 0;  // > 0: query with only this many of its features per scale, the most
                          // distinctive by predicted distinction (fast mode, §7)
  int max_features = -1;  // >= 0: reselect each target's features from its stored scores with
                          // this cap (0: as many as the spacing allows); -1: the stored selection
};

// Leave-one-out PDS distances among meshes: row q holds each other mesh's position (1 = best)
// in q's ranked list, as Database::Query orders it (engine/pds/ranking.h); the diagonal is 0.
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

  Result<ClassificationReport> ImportClassification(const Classification& cla, const WriteOptions& options) override;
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
  Status CheckDeep(CheckReport* report) const override;
  const std::string& path() const override { return path_; }

  // What the last insert, remove or reclassification cost under the writer lock (descriptor
  // computation excluded), for benches: seconds to commit, and the maintained R-lists it
  // changed and distinction records it rewrote (0 when distinction is not maintained).
  struct WriteStats {
    double seconds = 0;
    std::uint64_t lists_changed = 0;
    std::uint64_t records_written = 0;
    double maintain_seconds = 0;  // of those, updating the in-memory lists and scores
    double records_seconds = 0;   // computing, encoding and comparing the changed records
    double commit_seconds = 0;    // the atomic store write
    std::uint64_t batch_bytes = 0;
  };
  [[nodiscard]] WriteStats last_write() const {
    std::lock_guard<std::mutex> lock(write_mu_);
    return last_write_;
  }

  // Reads the descriptor configuration and PCA bases of an opened store, writing the
  // configuration from options when the database is new.
  static Status LoadDerivedState(storage::Store* store, const Options& options, storage::DescriptorConfig* config,
                                 std::shared_ptr<const PcaSet>* pca);

  // The two halves of every insert, public so that tests can run writes between them.
  // Validates, measures, describes and compresses a mesh outside the writer lock (the
  // expensive part).
  Result<PreparedMesh> Prepare(Mesh mesh, std::uint64_t dropped, const ImportInfo* import,
                               const InsertOptions& options) const;
  // Commits prepared meshes in one atomic batch, assigning consecutive ids; fails as a whole.
  Result<std::vector<MeshId>> CommitMeshes(std::vector<PreparedMesh> meshes, bool sync);

 private:
  // Adds a mesh's samples and descriptors (compressed too when a complete basis exists).
  void AddDescriptorRecords(storage::Store::Batch* batch, MeshId id, const PreparedMesh& p, const PcaSet* pca) const;
  // Fills p->compressed for every basis of a complete PCA set (clears it otherwise), unless it
  // was already computed with this generation.
  Status Compress(PreparedMesh* p, const PcaSet* pca) const;
  // Deletes every descriptor record a mesh may have.
  void DeleteDescriptorRecords(storage::Store::Batch* batch, MeshId id) const;
  // Adds to batch a top-level class record for class_name if it does not exist yet.
  // Requires write_mu_.
  Status EnsureClass(storage::Store::Batch* batch, const std::string& class_name, std::vector<std::string>* created);
  Result<std::uint32_t> NextClassOrder() const;
  // Distinction, RTDs, likelihood models, predictions and selections of every mesh from the
  // current compressed HSDs (database_distinction.cc). Requires write_mu_.
  Status BuildDistinction(const BuildOptions& options, BuildReport* report);
  Result<std::optional<storage::DistinctionState>> ReadDistinctionState(const storage::Store::Snapshot* snap) const;
  // Any change to the meshes or their classes makes stored distinction stale: clears the
  // state's complete flag in the same batch. Requires write_mu_.
  Status MarkDistinctionStale(storage::Store::Batch* batch) const;
  void DeleteDistinctionRecords(storage::Store::Batch* batch, MeshId id) const;
  // Every distinction record from the snapshot's compressed HSDs (database_distinction.cc), with
  // the given state's metric, truncation, mode and selection parameters; `models` (per scale)
  // are used as they are when given, otherwise fitted. When `maintainers` is given and the
  // mode is maintained, it receives the in-memory state the records came from.
  Result<ComputedDistinction> ComputeDistinction(const storage::Store::Snapshot* snap,
                                                 const storage::DistinctionState& state,
                                                 const std::vector<storage::LikelihoodModel>* models,
                                                 std::unique_ptr<MaintainedState>* maintainers) const;
  // Maintained distinction (database_maintenance.cc); all require write_mu_. The in-memory
  // state when the database is maintained and complete (loaded from the store on first use),
  // or null when it is not maintained.
  Result<MaintainedState*> Maintained();
  // Adds to `batch` the records at one scale of changes.meshes (those still present) that
  // differ from the stored ones, and the changed R-lists: whole when replaced, else as edits.
  // `changes` gathers, in order, everything one write's maintainer calls changed there.
  Status PutMaintainedRecords(storage::Store::Batch* batch, MaintainedState* ms, std::size_t scale,
                              const index::RListChanges& changes);
  // Maintenance of an insert (after ids are assigned), a removal and a class change: updates
  // the in-memory state and adds every record it changed to `batch`. On failure the in-memory
  // state is dropped (reloaded from the store at the next write).
  Status MaintainInsert(storage::Store::Batch* batch, MaintainedState* ms, const std::vector<PreparedMesh>& meshes);
  Status MaintainRemove(storage::Store::Batch* batch, MaintainedState* ms, const MeshInfo& info);
  Status MaintainSetClass(storage::Store::Batch* batch, MaintainedState* ms, const MeshInfo& info,
                          const std::string& cls);
  // Writes a batch; when it carried maintenance (ms not null) and fails, drops the in-memory
  // state, which then describes an uncommitted one.
  Status WriteMaintained(const storage::Store::Batch& batch, bool sync, MaintainedState* ms);
  Result<std::shared_ptr<const PdsIndex>> LoadPdsIndex(const storage::Store::Snapshot* snap) const;
  // The index of the state `snap` shows, from the cache when nothing changed since it was read.
  Result<std::shared_ptr<const PdsIndex>> PdsIndexAt(const storage::Store::Snapshot* snap) const;
  // The search shared by Query and QueryById: query features per scale (all its points).
  Result<QueryResult> Search(const PdsIndex& index,
                             const std::vector<std::shared_ptr<const engine::PdsFeatures>>& query,
                             const std::vector<std::vector<double>>& predicted, int exclude,
                             const QueryOptions& options) const;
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
  std::shared_ptr<const PcaSet> pca_;            // guarded by pca_mu_; replaced whole, never mutated
  std::unique_ptr<MaintainedState> maintained_;  // guarded by write_mu_
  WriteStats last_write_;                        // guarded by write_mu_
  std::atomic<double> maintained_load_seconds_{0};
};

// Names are unique keys and appear in .cla files, so they must be non-empty and free of
// whitespace and control characters.
[[nodiscard]] Status ValidateName(std::string_view name, const char* what);

// Rounds every value to float16 and back: what a raw HSD becomes once stored.
[[nodiscard]] DescriptorMatrix RoundToHalf(const DescriptorMatrix& m);
// Scale k's compressed descriptors of type t of a described mesh, bit for bit what an insert
// stores (#P by the basis's output dimension): the input rounded as stored (HSD), the output
// rounded when stored as float16 (FSD). Needs d's descriptors of that type.
[[nodiscard]] Result<DescriptorMatrix> StoredCompression(const storage::PcaRecord& basis, DescriptorType t,
                                                         const ShapeDescription& d, std::size_t k);

}  // namespace shapedb
