// shapedb::Database: a persistent, classified collection of meshes in one directory.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "shapedb/classification.h"
#include "shapedb/descriptors.h"
#include "shapedb/export.h"
#include "shapedb/mesh.h"
#include "shapedb/options.h"
#include "shapedb/status.h"
#include "shapedb/types.h"

SHAPEDB_API_BEGIN
namespace shapedb {

// A class of the stored classification.
struct ClassInfo {
  std::string name;
  std::string parent;              // empty for a top-level class
  std::uint64_t member_count = 0;  // meshes whose leaf class this is
};

// The names of class `root` and of every class below it in `classes` (a hierarchy as
// Database::Classes returns it), root first, then in the order of `classes`; NotFound when
// no class is called root.
[[nodiscard]] Result<std::vector<std::string>> ClassSubtree(const std::vector<ClassInfo>& classes,
                                                            std::string_view root);

// What ImportClassification did.
struct ClassificationReport {
  std::uint64_t classified = 0;              // stored meshes that now have a class
  std::uint64_t unclassified = 0;            // stored meshes that now have none
  std::uint64_t reclassified = 0;            // meshes whose class the import changed
  std::vector<std::string> created_classes;  // classes the import added, in the classification's order
};

// A model or file an import could not store, and why; nothing of it is stored.
struct ImportFailure {
  std::string source;  // the .cla's model id (ImportCollection) or the file's path (ImportFolder)
  Status error;
};

// What ImportCollection and ImportFolder did.
struct ImportReport {
  std::uint64_t inserted = 0;
  std::uint64_t skipped_existing = 0;
  std::vector<ImportFailure> failures;  // in the order of the import
  // Meshes of the import the PCA bases were fitted on (ImportOptions::fit_bases_from); 0 when
  // the import fitted none.
  std::uint64_t bases_fitted_on = 0;
};

// The descriptors stored for a mesh.
struct StoredDescriptors {
  PointMatrix positions;     // #P by 3 sample points
  PointMatrix normals;       // #P by 3 their unit normals
  double mean_distance = 0;  // RAVG
  double radius = 0;         // R
  std::vector<double> scales;
  std::vector<DescriptorMatrix> hsd;  // per scale, #P by 512, uncompressed (stored as float16)
  std::vector<DescriptorMatrix> sd;   // per scale, #P by 32: the l = 0 columns of hsd
  // Per type (index DescriptorType) and scale, #P by k PCA coordinates; empty until a build
  // has completed.
  std::array<std::vector<DescriptorMatrix>, kDescriptorTypeCount> compressed;
  std::uint64_t pca_generation = 0;  // the basis that compressed them; 0 when none
  Eigen::VectorXf ghsd;              // global descriptors: GHSD,
  Eigen::VectorXf d2;                // D2
  Eigen::VectorXf shells;            // and Shells
};

// One fitted PCA basis.
struct PcaBasisInfo {
  DescriptorType type = DescriptorType::kHsd;
  double scale = 0;
  int input_dim = 0;
  int output_dim = 0;
  double explained_variance = 0;  // fraction of the total variance the kept components hold
  std::uint64_t fitted_rows = 0;
  std::uint64_t fitted_meshes = 0;
};

struct PcaInfo {
  std::uint64_t generation = 0;  // 0: never built
  bool complete = false;         // every mesh is compressed with this generation
  std::vector<PcaBasisInfo> bases;
};

// What Build did.
struct BuildReport {
  std::uint64_t pca_generation = 0;
  bool resumed = false;  // continued an interrupted build instead of refitting
  std::uint64_t meshes_compressed = 0;
  double fit_seconds = 0;
  double compress_seconds = 0;
  std::uint64_t distinction_generation = 0;
  std::uint64_t classified_meshes = 0;
  // Fewer than two meshes were classified: distinction was measured against pseudo-classes, groups
  // of meshes alike in global shape (GHSD k-means), over every mesh; classifying meshes and
  // building again measures it against their classes instead.
  bool unsupervised = false;
  std::uint64_t pseudo_classes = 0;  // the groups (0: labeled)
  // Labeled, with unclassified meshes: how many of those had their distinction measured against
  // a class predicted from the labeled meshes their lists retrieve (maintained mode).
  std::uint64_t predicted_classes = 0;
  bool maintained = false;  // the mode the build left the database in
  int truncation = 0;       // R of the lists it scored (0: full lists)
  // What its distinction was computed on; with fewer than 2 classified meshes (none computed),
  // what it would have been.
  DescriptorType descriptor = DescriptorType::kHsd;
  double distinction_seconds = 0;  // retrieval lists, scores and RTDs of every descriptor
  double model_seconds = 0;        // likelihood models, predictions and selections
  double write_seconds = 0;
};

// The distinction stored for a mesh, per scale.
struct ScaleDistinction {
  double scale = 0;
  std::vector<float> scores;            // per descriptor; NaN when the mesh is unclassified
  std::vector<float> likelihood;        // log-likelihood under the scale's Gaussian
  std::vector<float> predicted;         // distinction predicted from likelihood (§7)
  std::vector<int> selected;            // the mesh's selected features, in order of choice
  bool selected_by_prediction = false;  // selected without a measured distinction (unclassified: least likely first)
  std::vector<int> rtd_ranks;           // 1, 2, 4, ..., n
  DescriptorMatrix rtd;                 // #P by ranks: distance at each rank of each descriptor's list
};

struct MeshDistinction {
  std::uint64_t generation = 0;
  std::vector<ScaleDistinction> scales;
  // The class its distinction is measured against: its own; for an unclassified mesh of a
  // labeled database the class the last build predicted from the labeled meshes its lists
  // retrieve (BuildReport::predicted_classes); in an unsupervised one its pseudo-class; empty
  // where none (its descriptors are not scored).
  std::string distinction_class;
};

// Distinction over the surface of one mesh at one of the database's scales (§4.1.4).
struct SurfaceDistinction {
  double scale = 0;                   // the regions' radius as a multiple of R
  double radius = 0;                  // R of the mesh
  PointMatrix points;                 // #P by 3 sample points (the regions' centres)
  std::vector<float> point_scores;    // #P: stored distinction, or predicted (§7) where none
  bool predicted = false;             // the scores are predicted: an unclassified or unstored mesh
  std::vector<double> vertex_scores;  // #V: the point scores' Gaussian-weighted mean at each
                                      // vertex, sigma = 0.1 R
};

struct DistinctionInfo {
  std::uint64_t generation = 0;  // 0: never built
  bool complete = false;         // current for every mesh (any change clears it)
  std::string metric;            // "dcg", ...
  int truncation = 0;            // 0: exact over full retrieval lists
  std::uint64_t classified_meshes = 0;
  // Built with fewer than two classified meshes: distinction is measured against pseudo-classes
  // of global shape (BuildReport::unsupervised), every mesh has lists of its own, and classes
  // set since are used from the next build on.
  bool unsupervised = false;
  std::uint64_t pseudo_classes = 0;                  // the groups (0: labeled)
  std::uint64_t predicted_classes = 0;               // unclassified meshes measured against a
                                                     // class the last build predicted for them
  double seconds = 0;                                // time of the last distinction computation
  DescriptorType descriptor = DescriptorType::kHsd;  // what distinction and PDS are computed on
  bool maintained = false;                           // R-truncated lists (R = truncation) kept exact by every
                                                     // insert, remove and reclassification (SPEC 3)
  bool approximate_lists = false;                    // maintained: the last build found its lists' meshes
                                                     // through an HNSW graph (BuildOptions::approximate_lists_from);
                                                     // writes since enter and repair lists exactly
  double load_seconds = 0;                           // maintained: time this process took to rebuild the
                                                     // in-memory cover trees and lists from the store (0: not yet)
};

// One feature correspondence of a match.
struct MatchedPair {
  double scale = 0;
  int query_point = 0;   // index among the query's sample points
  int target_point = 0;  // index among the target's sample points
  Eigen::Vector3d query_position = Eigen::Vector3d::Zero();
  Eigen::Vector3d target_position = Eigen::Vector3d::Zero();
  double cost = 0;  // of the correspondence alone
};

// One target of a query's results. Results are ordered by `score`, lowest first (ties by
// id): the cost plus QueryOptions::missing_cost for each correspondence the target's matches
// lack (k at every scale searched, each weighed by its scale weight, less `matched`). With
// missing_cost 0 a missing correspondence costs infinitely much: results are then ordered by
// `matched` (most first), then by cost, and `score` equals `cost`.
struct QueryMatch {
  MeshId id = 0;
  std::string name;
  std::string class_name;
  int rank = 0;                    // its place in the results, 1 for the best
  double score = 0;                // what the results are ordered by (above)
  double cost = 0;                 // of the best match at each scale searched, summed
  int matched = 0;                 // feature correspondences of those matches, summed (k
                                   // at each complete scale, fewer where only part matched)
  int complete_scales = 0;         // scales at which a complete k-feature match was found
  std::vector<MatchedPair> pairs;  // only with QueryOptions::pairs
};

struct QueryResult {
  std::vector<QueryMatch> matches;  // the best QueryOptions::top, best first (QueryMatch)
  bool stale = false;               // distinction is older than the last change (run build)
  std::uint64_t targets = 0;        // meshes that could match (every one with distinction)
  std::uint64_t candidates = 0;     // of those, the ones the candidate stage proposed (all of
                                    // them when exhaustive), each bounded from its plausible
                                    // correspondences
  std::uint64_t searched = 0;       // of those, the ones priority-driven search ran on, in the
                                    // order of their bounds until none could enter the top
  double seconds = 0;               // search time, query descriptors given
  double describe_seconds = 0;      // describing the query (0 for a stored mesh)
};

struct ClassVote {
  std::string class_name;
  double score = 0;  // share of the rank-weighted votes of the best matches
};

struct ClassifyResult {
  std::string class_name;          // the predicted class (of the best match)
  double score = 0;                // its share of the votes
  std::vector<ClassVote> classes;  // the top classes, best first
  QueryResult query;
};

// The class that the best matches of a query vote for: each classified match among
// result.matches votes for its class with weight 1/rank, and the class with the largest share
// wins (ties: the class of the better match first). The rule Database::Classify applies;
// FailedPrecondition when no match is classified.
[[nodiscard]] Result<ClassifyResult> ClassifyMatches(QueryResult result);

class Database {
 public:
  // Opens (or, per options, creates) the database in directory `path`, opening every column
  // family together. A sharded database (a folder with a manifest, shapedb-mpi) opens only in
  // a program that serves shards (shapedb-mpi under mpirun); elsewhere it is NotSupported.
  [[nodiscard]] static Result<std::unique_ptr<Database>> Open(const std::string& path, const Options& options = {});

  virtual ~Database() = default;
  Database(const Database&) = delete;
  Database& operator=(const Database&) = delete;

  // ---- writes: each is one atomic write; on any failure nothing is stored ----

  // Validates mesh (dropping degenerate triangles), computes its statistics, describes it and
  // stores it. options.class_name must name an existing class unless options.create_class.
  [[nodiscard]] virtual Result<MeshId> Insert(const Mesh& mesh, const InsertOptions& options) = 0;
  // Reads a mesh file (ReadMeshFile with read_options(): bad files are refused with its
  // errors) and inserts it; the name defaults to the file's stem, the source to its absolute
  // path, and the record keeps the file's format and the degenerate triangles its reader
  // dropped.
  [[nodiscard]] virtual Result<MeshId> InsertFile(const std::string& path, const InsertOptions& options = {}) = 0;
  // Removes a mesh and everything stored for it; NotFound if absent.
  [[nodiscard]] virtual Status Remove(MeshId id, const WriteOptions& options = {}) = 0;
  // Changes a mesh's class (empty unclassifies it). An unknown class is NotFound unless
  // options.create_class, which creates it at top level.
  [[nodiscard]] virtual Status SetClass(MeshId id, std::string_view class_name,
                                        const SetClassOptions& options = {}) = 0;
  // Applies a classification to the stored meshes, merged into the stored one (the default)
  // or replacing it (options.replace). A model X of cla names the stored mesh called X, else
  // the one called mX (MeshNamesOfModel), else, when X is a decimal number, the mesh with id X.
  // All or nothing: a model that names no stored mesh, two models naming one mesh, or (when
  // merging) a class whose stored parent differs from cla's fails the whole import, the error
  // listing them, and nothing changes.
  [[nodiscard]] virtual Result<ClassificationReport> ImportClassification(
      const Classification& cla, const ImportClassificationOptions& options = {}) = 0;
  // Inserts every model of a .cla from model_dir (the benchmark layout
  // db/<id/100>/m<id>/m<id>.off, or m<id>.off directly inside) with its class, and adds the
  // .cla's classes (importing a classification creates its classes); each mesh is wholly
  // stored or not at all, and ids are given in the .cla's order.
  [[nodiscard]] virtual Result<ImportReport> ImportCollection(const std::string& cla_path, const std::string& model_dir,
                                                              const ImportOptions& options = {}) = 0;
  // Inserts every mesh file under `folder` and its subfolders whose extension ReadMeshFile
  // knows (files of other types are passed over), in path order, unclassified or with its
  // folder's class (options.classes_from_folders); each mesh is wholly stored or not at all.
  // A mesh is named after its file's stem, or, when another file under folder has the same
  // stem, after its path relative to folder without the extension ("chairs/c1"); whitespace in
  // names and folder classes becomes '_'. With options.import.skip_existing, files whose name
  // is already stored are skipped, so an interrupted import can be rerun. Folder classes that
  // clash (two folders of one name under different parents, or a stored class under another
  // parent) fail the import before anything is stored.
  [[nodiscard]] virtual Result<ImportReport> ImportFolder(const std::string& folder,
                                                          const ImportFolderOptions& options = {}) = 0;
  // Rebuilds the derived state: fits PCA bases per scale and type on the stored meshes and
  // compresses every mesh's descriptors with them (the bases stay until options.refit), then
  // computes distinction on the chosen descriptor type: every descriptor's retrieval list and
  // score, RTDs, likelihood models with predicted distinction, and selected features: R-
  // truncated and maintained by every later write (the mode of a database's first build, and
  // kept by later ones), or exact until the next change (options.mode). Resumable:
  // an interrupted build continues where it stopped unless options.refit; holds the writer
  // lock throughout (readers are not blocked).
  [[nodiscard]] virtual Result<BuildReport> Build(const BuildOptions& options = {}) = 0;

  // ---- reads: each from one committed state ----

  // The stored record of a mesh; NotFound if absent.
  [[nodiscard]] virtual Result<MeshInfo> Get(MeshId id) const = 0;
  // The stored geometry of a mesh; NotFound if absent.
  [[nodiscard]] virtual Result<Mesh> GetGeometry(MeshId id) const = 0;
  // The id of the mesh with this name; NotFound if none.
  [[nodiscard]] virtual Result<MeshId> FindByName(std::string_view name) const = 0;
  // The stored meshes options admit, in id order (ListOptions: a class's subtree, ids after
  // one, at most a number); NotFound for an unknown class.
  [[nodiscard]] virtual Result<std::vector<MeshInfo>> List(const ListOptions& options = {}) const = 0;
  // The stored classes in classification order, with member counts.
  [[nodiscard]] virtual Result<std::vector<ClassInfo>> Classes() const = 0;
  // The stored classification as a .cla structure; model ids are mesh names with a leading
  // "m" removed when the rest is a number (so "m1231" is model 1231, as in the benchmark).
  [[nodiscard]] virtual Result<Classification> GetClassification() const = 0;
  // Everything stored about a mesh's descriptors.
  [[nodiscard]] virtual Result<StoredDescriptors> GetDescriptors(MeshId id) const = 0;
  // The descriptor configuration this database was created with.
  [[nodiscard]] virtual const DescriptorOptions& descriptor_config() const = 0;
  // The limits mesh files are read with (Options::read).
  [[nodiscard]] virtual const ReadMeshOptions& read_options() const = 0;
  // The state of the PCA bases.
  [[nodiscard]] virtual Result<PcaInfo> GetPcaInfo() const = 0;
  // The distinction, likelihood, predictions, RTDs and selections of a mesh; NotFound until a
  // build has computed them.
  [[nodiscard]] virtual Result<MeshDistinction> GetDistinction(MeshId id) const = 0;
  // The state of the last distinction build.
  [[nodiscard]] virtual Result<DistinctionInfo> GetDistinctionInfo() const = 0;
  // The distinction of a stored mesh at `scale` (one of descriptor_config().scales) on its
  // sample points and its vertices: NotFound until a build has computed it; InvalidArgument
  // for another scale, naming the database's.
  [[nodiscard]] Result<SurfaceDistinction> GetSurfaceDistinction(MeshId id, double scale) const;
  // The same for a mesh that is not stored: validated and described as a query is, its
  // distinction predicted from the likelihood models (§7). FailedPrecondition before a build.
  [[nodiscard]] virtual Result<SurfaceDistinction> PredictSurfaceDistinction(const Mesh& mesh, double scale) const = 0;
  // Writes a binary PLY of the mesh with per-vertex colours of its distinction at `scale` (one
  // of descriptor_config().scales; predicted distinction for an unclassified mesh): red
  // distinctive, blue not.
  [[nodiscard]] Status ExportHeatmap(MeshId id, double scale, const std::string& path) const;
  // The bytes (keys and values) stored for a mesh, by kind of record.
  [[nodiscard]] virtual Result<std::vector<StorageItem>> MeshStorage(MeshId id) const = 0;

  // ---- queries ----

  // The best matches of a mesh (validated and described like an insert, not stored) by
  // priority-driven search against every stored mesh with distinction; the whole query sees
  // one committed state of the database. FailedPrecondition before the first build.
  [[nodiscard]] virtual Result<QueryResult> Query(const Mesh& mesh, const QueryOptions& options = {}) const = 0;
  // Reads a mesh file (ReadMeshFile with read_options()) and queries it.
  [[nodiscard]] Result<QueryResult> QueryFile(const std::string& path, const QueryOptions& options = {}) const;
  // Queries with a stored mesh's own features (it is excluded from its results).
  [[nodiscard]] virtual Result<QueryResult> QueryById(MeshId id, const QueryOptions& options = {}) const = 0;
  // Predicts the class of a mesh from its best matches: ClassifyMatches of its Query.
  [[nodiscard]] Result<ClassifyResult> Classify(const Mesh& mesh, const QueryOptions& options = {}) const;
  // The same for a stored mesh: ClassifyMatches of its QueryById (it does not vote for itself).
  [[nodiscard]] Result<ClassifyResult> ClassifyById(MeshId id, const QueryOptions& options = {}) const;

  // ---- checks and maintenance ----

  // Verifies that every record decodes and that no record is orphaned or missing across
  // column families; Corruption (with report->problems filled) if anything is wrong.
  [[nodiscard]] virtual Status Check(CheckReport* report = nullptr) const = 0;
  // Check, then recomputes the stored distinction from scratch on one snapshot and reports
  // every record that differs: for a maintained database its R-lists, scores, RTD prefixes
  // and selections must equal the from-scratch ones exactly. Slow (a full distinction).
  [[nodiscard]] virtual Status CheckDeep(CheckReport* report = nullptr) const = 0;
  // Writes a consistent copy of the database, as of one committed state, into the new
  // directory `dir` (a RocksDB checkpoint: files are hard-linked where dir is on the same file
  // system, copied otherwise), while readers go on; the copy opens as an ordinary database.
  // AlreadyExists if dir exists; NotSupported on a read-only database (its writer backs up).
  [[nodiscard]] virtual Status Backup(const std::string& dir) const = 0;
  // Compacts every column family down to its last level, reclaiming the space of removed and
  // overwritten records; readers go on meanwhile, writers wait. NotSupported when read-only.
  [[nodiscard]] virtual Status Compact() = 0;

  // The directory this database lives in.
  [[nodiscard]] virtual const std::string& path() const = 0;
  // Whether it was opened with Options::read_only.
  [[nodiscard]] virtual bool read_only() const = 0;
  // A read-only database catches up with the commits its writer made since the open or the
  // last Refresh (whole writes only); reads already running finish on the state they began
  // with. On the writer, which sees its own writes at once, OK and nothing to do.
  [[nodiscard]] virtual Status Refresh() = 0;

 protected:
  Database() = default;
};

// The names a .cla's model id may have in a database: X itself, then mX (the benchmark's
// model 1231 is stored as m1231). ImportClassification and ImportCollection look models up so.
[[nodiscard]] std::vector<std::string> MeshNamesOfModel(const std::string& model);
// The model id a mesh name stands for in a .cla: the name without a leading "m" when the rest
// is a number, else the name (GetClassification).
[[nodiscard]] std::string ModelOfMeshName(const std::string& name);

}  // namespace shapedb
SHAPEDB_API_END
