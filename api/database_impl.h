// The Database facade: validates input and delegates, in the spirit of LevelDB's DBImpl, to
// small subsystems with their own headers:
//   storage::Store          the RocksDB store, typed records, atomic batches, snapshots
//   CurrentPca              the PCA bases of the current generation (prepared_mesh.h)
//   MaintainedDistinction   live R-lists, scores, RTDs and selections (maintained_distinction.h)
//   FeatureIndex            the feature sets of priority-driven search (feature_index.h)
//   Checker                 Check and CheckDeep (checker.h)
// and to the build steps BuildPca (descriptor_build.h) and BuildDistinction
// (distinction_build.h). Every single-batch mutation (insert, import, remove, set-class,
// classification) goes through one write helper, Write; Build, which writes in resumable
// steps of many batches, holds the writer lock itself.
//
// Locking: one writer at a time (write_mu_, held by every mutation and by Build); readers use
// snapshots and never wait for it.
//
// Shards (api/shards.h): a DatabaseImpl is one shard of a database; with LocalShards the whole
// of it. Every write, build, query and check runs the same code on every shard at once and asks
// the shards for what only all of them know; each shard holds the meshes its ids map to (their
// records, descriptors and lists) and a copy of what every shard needs alike (classes, bases,
// likelihood models, distinction state, the id counter). Reads of one mesh's records answer
// from the shard that holds it (NotFound elsewhere): a sharded Database routes them there.
#pragma once

#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "api/checker.h"
#include "api/feature_index.h"
#include "api/maintained_distinction.h"
#include "api/prepared_mesh.h"
#include "api/shard_candidates.h"
#include "api/shards.h"
#include "shapedb/database.h"
#include "shapedb/eval.h"
#include "storage/store.h"

namespace rocksdb {
class Env;
}  // namespace rocksdb

namespace shapedb {

class DatabaseTestPeer;

class DatabaseImpl final : public Database {
 public:
  // Database::Open on a given RocksDB environment (null: the operating system's); the
  // fault-injection tests open databases on a failing file system through it.
  [[nodiscard]] static Result<std::unique_ptr<Database>> TEST_OpenOn(const std::string& path, const Options& options,
                                                                     std::shared_ptr<rocksdb::Env> env);
  // Opens one shard of a database whose shards talk through `shards` (OpenShard).
  [[nodiscard]] static Result<std::unique_ptr<DatabaseImpl>> OpenOn(const std::string& path, const Options& options,
                                                                    std::shared_ptr<rocksdb::Env> env,
                                                                    std::shared_ptr<Shards> shards);

  DatabaseImpl(std::string path, Options options, std::unique_ptr<storage::Store> store, MeshId next_id,
               storage::DescriptorConfig config, std::shared_ptr<const PcaSet> pca, std::shared_ptr<Shards> shards);

  // The generation of the last sharded commit this shard applied (AppliedGeneration).
  [[nodiscard]] Result<std::uint64_t> applied_generation() const;
  ~DatabaseImpl() override;

  // Writes (database_write.cc).
  Result<MeshId> Insert(const Mesh& mesh, const InsertOptions& options) override;
  Result<MeshId> InsertFile(const std::string& path, const InsertOptions& options) override;
  Status Remove(MeshId id, const WriteOptions& options) override;
  Status SetClass(MeshId id, std::string_view class_name, const SetClassOptions& options) override;
  Result<ClassificationReport> ImportClassification(const Classification& cla,
                                                    const ImportClassificationOptions& options) override;
  Result<ImportReport> ImportCollection(const std::string& cla_path, const std::string& model_dir,
                                        const ImportOptions& options) override;  // database_import.cc
  Result<ImportReport> ImportFolder(const std::string& folder, const ImportFolderOptions& options) override;
  Result<BuildReport> Build(const BuildOptions& options) override;

  // Reads (database.cc).
  Result<MeshInfo> Get(MeshId id) const override;
  Result<Mesh> GetGeometry(MeshId id) const override;
  Result<MeshId> FindByName(std::string_view name) const override;
  Result<std::vector<MeshInfo>> List(const ListOptions& options) const override;
  Result<std::vector<ClassInfo>> Classes() const override;
  Result<Classification> GetClassification() const override;
  Result<StoredDescriptors> GetDescriptors(MeshId id) const override;
  const DescriptorOptions& descriptor_config() const override { return config_.options; }
  const ReadMeshOptions& read_options() const override { return options_.read; }
  Result<PcaInfo> GetPcaInfo() const override;
  Result<MeshDistinction> GetDistinction(MeshId id) const override;
  Result<DistinctionInfo> GetDistinctionInfo() const override;
  // (surface_distinction.cc)
  Result<SurfaceDistinction> PredictSurfaceDistinction(const Mesh& mesh, double scale) const override;
  Result<std::vector<StorageItem>> MeshStorage(MeshId id) const override;
  Status Check(CheckReport* report) const override;
  Status CheckDeep(CheckReport* report) const override;
  const std::string& path() const override { return path_; }
  bool read_only() const override { return options_.read_only; }
  Status Refresh() override;
  Status Backup(const std::string& dir) const override;
  Status Compact() override;

  // Queries (database_query.cc).
  Result<QueryResult> Query(const Mesh& mesh, const QueryOptions& options) const override;
  Result<QueryResult> QueryById(MeshId id, const QueryOptions& options) const override;

  // Evaluation (database_eval.cc, database_cross_validation.cc): what shapedb/eval.h's
  // DistanceMatrix and CrossValidate run on one database.
  Result<std::vector<float>> DistanceMatrix(const std::vector<MeshId>& meshes, std::string_view method) const;
  Result<CrossValidationResult> CrossValidate(const std::vector<MeshId>& meshes,
                                              const std::vector<std::string>& classes,
                                              const std::vector<std::string>& methods,
                                              const CrossValidationOptions& options) const;

  // What the last insert, remove or reclassification cost, for benches.
  [[nodiscard]] WriteStats TEST_last_write() const;
  // What the in-memory maintained state holds, for benches (zero when none is loaded).
  [[nodiscard]] MaintainedDistinction::Memory TEST_maintained_memory() const;

 private:
  friend class DatabaseTestPeer;  // tests/api/database_test_peer.h

  // The two halves of every insert. Prepare validates, measures, describes and compresses a
  // mesh outside the writer lock (the expensive part); CommitMeshes commits prepared meshes in
  // one atomic batch, assigning consecutive ids, and fails as a whole.
  Result<PreparedMesh> Prepare(Mesh mesh, std::uint64_t dropped, const ImportInfo* import,
                               const InsertOptions& options) const;
  Result<std::vector<MeshId>> CommitMeshes(std::vector<PreparedMesh> meshes, bool sync);
  // The records of an insert and of a remove, staged into batch without distinction (what
  // CommitMeshes and Remove write besides what maintenance adds): StageMeshes assigns ids from
  // *next, moving *next past them, checks names over every shard, stages the meshes this shard
  // holds and writes the id counter; StageRemove returns the removed mesh's record (on every
  // shard). Require write_mu_.
  Status StageMeshes(std::vector<PreparedMesh>* meshes, storage::Store::Batch* batch, MeshId* next,
                     std::vector<MeshId>* ids);
  Result<MeshInfo> StageRemove(MeshId id, storage::Store::Batch* batch);

  // What a write does to the meshes distinction is computed on.
  struct MeshChange {
    enum class Kind {
      kNone,              // classes only: distinction is untouched
      kInsert,            // `inserted`, whose ids are assigned
      kRemove,            // `mesh`
      kSetClass,          // `mesh` into `class_name`
      kReclassification,  // a whole new classification: not maintained, distinction goes stale
    };
    Kind kind = Kind::kNone;
    const std::vector<PreparedMesh>* inserted = nullptr;
    MeshInfo mesh;
    std::string class_name;
  };
  // The one write helper of every single-batch mutation. Under the writer lock, `stage` adds
  // the change's own records to the batch and says what it changes; distinction then follows
  // it (maintained: the lists, scores, RTDs and selections it alters join the batch; otherwise
  // distinction is marked stale in it), and the batch, unless empty, is written atomically;
  // then `committed` (if any) runs, still under the lock. When anything fails after the
  // maintained state was updated, the state is dropped: it then describes a state that was
  // never committed. The write's cost goes to last_write_.
  Status Write(bool sync, const std::function<Status(storage::Store::Batch*, MeshChange*)>& stage,
               const std::function<void()>& committed = nullptr);
  // NotSupported on a read-only database (every mutation asks first, before any work).
  [[nodiscard]] Status Writable() const;
  // Commits a write's batch on every shard (one atomic store write when there is one).
  Status CommitBatch(const storage::Store::Batch& batch, bool sync);
  // NotFound for an insert's class that does not exist and may not be created.
  [[nodiscard]] Status CheckClassToInsert(const InsertOptions& options) const;
  // Whether the next insert's id maps to this shard (always, with one).
  [[nodiscard]] bool HoldsNextInsert() const;
  // ---- exchanges between shards (collectives; local with one shard) ----
  // The id stored under each name on any shard, or nullopt.
  [[nodiscard]] Result<std::vector<std::optional<MeshId>>> LookupNames(const std::vector<std::string>& names) const;
  // A mesh's record, from its shard, on every shard.
  [[nodiscard]] Result<MeshInfo> RecordEverywhere(MeshId id) const;
  // Per entry, whether any shard's is set.
  [[nodiscard]] Result<std::vector<char>> AnyShard(const std::vector<char>& mine) const;
  // The outcomes of preparing meshes first, first + 1, ..., each from the shard its id maps to.
  [[nodiscard]] Result<std::vector<Status>> OutcomesEverywhere(MeshId first, const std::vector<Status>& mine) const;
  // Check (and with `deep`, CheckDeep): the checker's steps, the id counter's under the lock.
  Status RunChecks(bool deep, CheckReport* report) const;
  // The same on shards (a collective): each shard's checks, that every mesh is on the shard its
  // id maps to, and that every shard holds the same replicated records; the report, every
  // shard's problems prefixed by its number, on shard 0.
  Status RunShardChecks(bool deep, CheckReport* report) const;
  // A file to import: `key` names it in failures (a model id or a path).
  struct ImportJob {
    std::string key, name, class_name, path;
  };
  // Reads and prepares the jobs in parallel and commits them in groups of atomic batches, the
  // work ImportCollection and ImportFolder share; counts into report.
  Status RunImport(const std::vector<ImportJob>& jobs, const ImportOptions& options, ImportReport* report);
  // ImportOptions::fit_bases_from: fits and writes the bases on a sample of jobs when the
  // database is empty and has none (api/descriptor_build.h FitImportBases); `held` receives the
  // sampled files' prepared meshes, whether the bases were adopted or not.
  // `describe` prepares the jobs at the positions given (FitImportBases' PrepareFiles).
  Status FitBasesOnImport(
      std::size_t jobs, const ImportOptions& options,
      const std::function<std::vector<Result<PreparedMesh>>(const std::vector<std::size_t>&)>& describe,
      std::map<std::size_t, Result<PreparedMesh>>* held, ImportReport* report);
  // Adds the classes of a .cla to the stored hierarchy (ImportCollection's and ImportFolder's
  // first step), as StageMergedClasses.
  Status MergeClasses(const Classification& cla);
  // The one rule of merging a hierarchy into the stored one: into batch, the classes of cla not
  // stored yet (appended to `created`); InvalidArgument listing the classes stored under
  // another parent. Requires write_mu_.
  Status StageMergedClasses(const Classification& cla, storage::Store::Batch* batch,
                            std::vector<std::string>* created) const;
  // SetClass's records: the mesh's record and memberships (and its class, when new) into
  // `batch`; the mesh as it was (nothing staged when it is in `cls` already). Requires
  // write_mu_.
  Result<MeshInfo> StageSetClass(MeshId id, const std::string& cls, bool create_class, storage::Store::Batch* batch);
  // Adds to batch a top-level class record for class_name if it does not exist yet (nor in
  // `created`, the classes this batch creates already) and `create` allows it; NotFound for an
  // unknown class otherwise (the one rule of classes a write names). Requires write_mu_.
  Status EnsureClass(storage::Store::Batch* batch, const std::string& class_name, bool create,
                     std::vector<std::string>* created);
  Result<std::uint32_t> NextClassOrder() const;
  // The names of class `root` and every class below it in the classes of `snap`; NotFound for
  // an unknown class.
  Result<std::vector<std::string>> ClassSubtreeAt(const storage::Store::Snapshot& snap, std::string_view root) const;
  // The index of scale among the database's scales; InvalidArgument listing them otherwise.
  Result<std::size_t> ScaleIndex(double scale) const;

  // The targets QueryOptions' filters admit, by position in sets.meshes (empty: no filter).
  Result<std::vector<char>> TargetFilter(const storage::Store::Snapshot& snap, const FeatureSets& sets,
                                         const QueryOptions& options) const;
  // A query mesh's features at every scale (all its points, compressed as a stored mesh's
  // would be) and their predicted distinction; their RTDs (the query's own retrieval lists
  // against every classified mesh) are left to the caller, who calls Finish after setting them:
  // Query measures them against this database, a sharded query against every shard.
  Status DescribeQuery(const Mesh& mesh, const FeatureSets& sets, const PcaSet& bases,
                       std::vector<std::shared_ptr<engine::PdsFeatures>>* features,
                       std::vector<std::vector<double>>* predicted) const;
  // The feature sets a query searches: this shard's (on shards, with every shard's classified
  // count, which the stored RTDs are prefixes of).
  Result<std::shared_ptr<const FeatureSets>> SearchSets(const storage::Store::Snapshot& snap) const;
  // The search shared by Query and QueryById: the query's features per scale (all its points)
  // and their predicted distinction, against every mesh with distinction but `exclude` that
  // `admitted` (empty: all) admits; on shards, every shard's (the result on shard 0).
  Result<QueryResult> Search(const std::shared_ptr<const FeatureSets>& sets, const std::vector<char>& admitted,
                             const std::vector<std::shared_ptr<const engine::PdsFeatures>>& query,
                             const std::vector<std::vector<double>>& predicted, int exclude,
                             const engine::PdsSettings& settings) const;
  // Search's two halves: the targets it may search (positions in sets.meshes, ascending), and
  // the search of given ones (the candidates, or all eligible), whose best settings.top it
  // returns (targets and candidates: their number; `tallies`, if given, receives theirs).
  Result<std::vector<std::size_t>> EligibleTargets(const FeatureSets& sets, const std::vector<char>& admitted,
                                                   int exclude, const engine::PdsSettings& settings) const;
  Result<QueryResult> SearchAmong(const FeatureSets& sets, const std::vector<std::size_t>& targets,
                                  const std::vector<std::shared_ptr<const engine::PdsFeatures>>& query,
                                  const std::vector<std::vector<double>>& predicted,
                                  const engine::PdsSettings& settings,
                                  std::vector<engine::TargetTally>* tallies = nullptr) const;
  // ---- a query over several shards (collectives) ----
  // Search on shards: the candidates chosen over every shard, each shard's best, merged on
  // shard 0 in the one order of targets (engine::OrderedBefore).
  Result<QueryResult> SearchShards(const std::shared_ptr<const FeatureSets>& sets,
                                   const std::vector<std::size_t>& eligible,
                                   const std::vector<std::shared_ptr<const engine::PdsFeatures>>& query,
                                   const std::vector<const engine::PdsFeatures*>& query_at,
                                   const std::vector<std::size_t>& scales,
                                   const std::vector<std::vector<double>>& predicted,
                                   const engine::PdsSettings& settings) const;
  // root's query features and predicted distinction, on every shard.
  Status ShareQuery(std::uint32_t root, std::vector<std::shared_ptr<const engine::PdsFeatures>>* query,
                    std::vector<std::vector<double>>* predicted) const;
  // A query's RTDs, its features' retrieval lists over the population (MeasureNewQueryRtds:
  // sampled above QueryOptions::rtd_sample_from; on shards every mesh, shard 0's features:
  // QueryRtdsEverywhere), set on the features, which are then finished; the query from a
  // file's, and a query by id's of a mesh with no lists of its own.
  Status MeasureQueryRtds(const FeatureSets& sets, const std::vector<std::shared_ptr<engine::PdsFeatures>>& features,
                          const engine::PdsSettings& settings) const;
  // The RTDs of the features shard 0 described, over every shard's classified meshes (set on
  // shard 0's features, which it then finishes).
  Status QueryRtdsEverywhere(const FeatureSets& sets,
                             const std::vector<std::shared_ptr<engine::PdsFeatures>>& features) const;

  const std::string path_;
  const Options options_;
  const std::shared_ptr<Shards> shards_;  // this shard among the database's
  const std::unique_ptr<storage::Store> store_;
  const storage::DescriptorConfig config_;
  CurrentPca pca_;  // on a reader, published again by each Refresh
  FeatureIndex features_;
  Checker checker_;
  mutable std::mutex write_mu_;
  // The candidate index over every shard's features (on shards; queries build it for the sets
  // they search).
  mutable std::mutex candidates_mu_;
  mutable ShardCandidateIndex shard_candidates_;  // guarded by candidates_mu_
  std::mutex refresh_mu_;                         // one Refresh at a time, so that PCA is published in order
  MeshId next_id_;                                // guarded by write_mu_
  MaintainedDistinction maintained_;              // guarded by write_mu_ (but its load_seconds)
  WriteStats last_write_;                         // guarded by write_mu_
};

// The index of `scale` among a database's scales; InvalidArgument listing them otherwise.
[[nodiscard]] Result<std::size_t> ScaleIndexOf(const std::vector<double>& scales, double scale);

// A mesh another shard holds, as this one knows it for an insert: by name and class alone.
[[nodiscard]] PreparedMesh HeldElsewhere(const InsertOptions& options);

// NotFound for a class a write names that does not exist (and may not be created).
[[nodiscard]] Status UnknownClass(const std::string& class_name);

// Names are unique keys and appear in .cla files, so they must be non-empty and free of
// whitespace and control characters.
[[nodiscard]] Status ValidateName(std::string_view name, const char* what);

// How many meshes an import commits in one atomic batch (a sharded import into built shards
// too): an interrupted import leaves whole groups.
inline constexpr std::size_t kImportGroupSize = 16;

// Where the benchmark layout (DIR/db/N/mID/mID.off) and simpler flat layouts put the file of a
// .cla's model `id` under `dir`; nullopt when none is there.
[[nodiscard]] std::optional<std::string> LocateModel(const std::filesystem::path& dir, const std::string& id);

// The absolute, normalized form of a file path, as meshes record their source (the path as
// given when the system cannot tell).
[[nodiscard]] std::string AbsoluteSourcePath(const std::string& path);

}  // namespace shapedb
