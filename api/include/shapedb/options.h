// Plain option structs of the public API; every field has a default.
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "shapedb/descriptors.h"
#include "shapedb/export.h"
#include "shapedb/mesh.h"
#include "shapedb/types.h"

SHAPEDB_API_BEGIN
namespace shapedb {

// Called with (done, total) as bulk work advances; returning false cancels the work, and the
// call then returns Cancelled after committing only whole units (meshes).
using ProgressCallback = std::function<bool(std::uint64_t done, std::uint64_t total)>;

// How a database is opened.
struct Options {
  // Create the database directory and its column families if they do not exist.
  bool create_if_missing = true;
  // Fail with AlreadyExists if a database is already there.
  bool error_if_exists = false;
  // Open as a reader beside the database's one writer, which may be another process: no lock
  // is taken and nothing can be written (writes are NotSupported). Reads see only committed
  // states: the one at open, then the newest at each Database::Refresh. Needs an existing
  // database. Default false: the opener is the writer.
  bool read_only = false;
  // How long the writer's open waits for another process holding the database to let go
  // before failing with FailedPrecondition (naming the holder's pid where the system tells
  // it). Default 0, fail at once; the CLI waits 60 s, since a writer's first write after its
  // open may rebuild in-memory state for a while.
  double lock_wait_seconds = 0;
  // Limits applied to every mesh file read through the database.
  ReadMeshOptions read;
  // How meshes are described (points, scales, seed, GEDT sigma, frame, types): fixed when the
  // database is created and stored in it. Empty (the default): DescriptorOptions' defaults for
  // a new database, the stored configuration for an existing one. Given for an existing
  // database, it must equal the stored configuration: a database described otherwise is
  // InvalidArgument naming the first field that differs, never silently opened.
  std::optional<DescriptorOptions> descriptors;
  // CheckDeep of approximate lists (BuildOptions::approximate_lists_from) compares a sample of
  // them with exact lists: a mean recall@R below this is a problem. Default 0.9, below the
  // 0.95 the default graph search measured on the PSB training half's descriptors
  // (docs/benchmarks.md, "Approximate lists"), so that a sound database passes.
  double min_list_recall = 0.9;
};

// How a single write is made durable.
struct WriteOptions {
  // Wait until the write-ahead log is on stable storage (survives power loss, not only a
  // process kill, which every acknowledged write survives anyway).
  bool sync = false;
};

// Describes a mesh being inserted.
struct InsertOptions {
  // Unique name; empty means the file name without its extension (InsertFile), or
  // "mesh<id>" for an in-memory mesh. Names contain no whitespace.
  std::string name;
  // Leaf class; empty leaves the mesh unclassified. It must exist unless create_class.
  std::string class_name;
  // Create class_name at top level when there is no such class (otherwise an unknown class is
  // NotFound: a typo must not become a class). Default false.
  bool create_class = false;
  // Recorded as the mesh's source; InsertFile sets it to the file path when empty.
  std::string source_path;
  WriteOptions write;
};

// How a mesh's class is changed (Database::SetClass).
struct SetClassOptions {
  // Create the class at top level when there is no such class (otherwise NotFound). Default
  // false.
  bool create_class = false;
  WriteOptions write;
};

// Which stored meshes Database::List returns, in id order.
struct ListOptions {
  // Only meshes of this class or of a class below it; empty (the default): every mesh,
  // classified or not. An unknown class is NotFound.
  std::string class_name;
  // Only meshes with a larger id (paging: the last id of the previous page). Default 0.
  MeshId after = 0;
  // At most this many meshes, at least 1; empty (the default): all of them.
  std::optional<std::uint64_t> limit;
};

// Bulk import of a classified collection (a .cla file and a folder of models).
struct ImportOptions {
  // Progress and cancellation, called after each committed group of meshes.
  ProgressCallback progress;
  // Models whose name is already stored are skipped, so an interrupted import can be rerun.
  bool skip_existing = true;
  // Threads that parse models in parallel; 0 uses every hardware thread.
  int threads = 0;
  // Sync the last write (and so everything before it) to stable storage.
  bool sync = true;
  // An import of at least this many files into a database with no meshes (and no complete
  // PCA bases) first fits the bases on files spread over the import, as a build with default
  // options would fit them on the same meshes, then compresses every mesh at its insert: each
  // mesh is described once, and the build that follows describes none again (a build that
  // fits its own bases describes FSDs again from the geometry, which a store does not keep
  // raw). 64 is the meshes a build's FSD fit uses at the default 128 points (8192 rows), so
  // that a small first import does not fix the bases a larger collection is then compressed
  // with; below it the first build fits them. 0: never. Sharded databases always leave the
  // fit to the build.
  int fit_bases_from = 64;
};

// Bulk import of a folder of mesh files (Database::ImportFolder).
struct ImportFolderOptions {
  ImportOptions import;
  // Each file's class is the name of the folder that holds it, and the folders above it are
  // that class's ancestors ("vehicle/car/a.obj": class car, below vehicle); files directly in
  // the imported folder stay unclassified. Naming the classes so counts as creating them
  // explicitly: the ones not stored yet are created, a stored one must have the same parent.
  // Default false: every file is inserted unclassified.
  bool classes_from_folders = false;
};

// How Database::ImportClassification applies a classification.
struct ImportClassificationOptions {
  // Replace the stored classification: the hierarchy becomes the classification's, and every
  // stored mesh it does not name becomes unclassified. Default false, merge: labels arrive in
  // parts, so the classification's classes are added to the stored ones (a class stored
  // already must have the same parent), the meshes it names take its classes, and every
  // other mesh keeps its own.
  bool replace = false;
  WriteOptions write;
};

// R, the meshes a maintained database's retrieval lists keep (BuildOptions::truncation): with 128
// neighbours distinction gives retrieval results similar to the full lists' (dissertation Table
// 6.2).
inline constexpr int kDefaultMaintainedR = 128;

// How a database's distinction follows the writes after a build (SPEC 3).
enum class BuildMode : std::uint8_t {
  // The database's current mode; a database never built becomes maintained. The default:
  // a database is live from its first build on.
  kKeep = 0,
  // R-truncated distinction (BuildOptions::truncation, R = 128 by default), kept exact by
  // every insert, remove and reclassification in the same atomic write: every mesh, classified
  // or not, is a query target from the write that inserts it.
  kMaintained = 1,
  // Exact batch distinction over full retrieval lists: any change marks it stale, and meshes
  // inserted since wait for the next build to become query targets.
  kExact = 2,
};

// The names BuildOptions::distinction_metric accepts, in the order above.
[[nodiscard]] std::vector<std::string> DistinctionMetricNames();

// A rebuild of the derived state of the database: the PCA bases and every mesh's compressed
// descriptors, then distinction, RTDs, likelihood models and selected features.
struct BuildOptions {
  // Progress and cancellation, over the meshes compressed, then over those written.
  ProgressCallback progress;
  // Fit new bases even when an interrupted build could be resumed.
  bool refit = false;
  // Descriptors (rows) the SD and HSD bases are fitted on, drawn evenly over the meshes.
  int max_fit_rows = 32768;
  // Rows the FSD bases are fitted on; FSDs are recomputed from the geometry for this.
  int max_fsd_fit_rows = 8192;
  // Retrieval metric that scores distinction: dcg (default), nn, nn3, top10, tier1, tier2, e,
  // dcg-x1, dcg-x2, dcg-x4, dcg-x8, dcg-x16.
  std::string distinction_metric = "dcg";
  // Maintained, exact, or (the default) whatever the database is; see BuildMode.
  BuildMode mode = BuildMode::kKeep;
  // R: score only the first R meshes of each retrieval list. 0 (the default): the mode's own
  // R, that is the database's current R when its mode is kept, else 128 when maintained and
  // the full lists when exact.
  int truncation = 0;
  // Feature spacing for selection, as a multiple of the mesh's RAVG (§5.1.2: 0.3): 5-fold
  // cross-validation on FSD gave 72.6 DCG / 71.9 NN at 0.2 and 71.9 / 73.7 at 0.45 against
  // 72.3 / 73.5, none better in both (docs/benchmarks.md, "k, the spacings and the geometric
  // thresholds").
  double min_length = 0.3;
  // At most this many features per mesh and scale (0: as many as the spacing allows, ~45 of
  // 128 on the PSB training set). Default 15: the best priority-driven search of the caps
  // measured when it was chosen (docs/benchmarks.md, "Selection cap"); 10 scored 0.5 DCG more
  // in 5-fold cross-validation but lost best matches on small collections of 16 points
  // ("Cross-validation").
  int max_features = 15;
  // Descriptors that distinction, RTDs and priority-driven search use: kHsd (the base
  // configuration) or kFsd (the dissertation's best; needs a database that describes FSDs, the
  // default). Empty (the default): the database's own, kept as the mode is; a first build takes
  // kDefaultDescriptor when the database describes FSDs, else kHsd.
  std::optional<DescriptorType> descriptor;
  // A maintained build with two or more classified meshes and unclassified ones beside them
  // predicts each unclassified mesh's class from the labeled meshes its lists retrieve and
  // measures its distinction against it (docs/design.md, "Predicted classes"); until the next
  // build, meshes inserted unclassified select their features least likely first. false: no
  // predictions, every unclassified mesh selects least likely first.
  bool predict_classes = true;
  // A maintained build with at least this many meshes in its lists (on one process) finds each
  // list's meshes through an HNSW graph over the descriptors instead of measuring every mesh:
  // measured growing as N^1.45 against the exact lists' N^2 up to 9,944 meshes (perturbed
  // copies of the PSB's descriptors), the lists' distances exact, their membership approximate
  // (recall@128 0.95 on the PSB training half's descriptors; docs/design.md, "Approximate
  // lists"). Below it, and on shards, lists are exact. 0: always exact. Default 4096: below it
  // exact lists cost little (docs/benchmarks.md, "Approximate lists").
  int approximate_lists_from = 4096;
};

// The descriptor of a first build (BuildOptions::descriptor empty) in a database that describes
// FSDs. FSD, compressed to HSD's 51 coordinates (CompressedDimension): leave-one-out DCG 75.3
// against HSD's 71.7 on the PSB training half, held out (5 folds) 72.3 against 68.4, at HSD's
// cost but for describing a query file (docs/benchmarks.md, "Descriptors").
inline constexpr DescriptorType kDefaultDescriptor = DescriptorType::kFsd;

// How a query is matched (priority-driven search, SPEC 2, §5.1). The defaults are the base
// configuration of §5.2 except where a measurement on the PSB training set said otherwise
// (max_rank); the evaluation's method names (Database::DistanceMatrix, "pds-...") set these
// same fields. Every target is searched to the end, so the order of the results is exact.
struct QueryOptions {
  // Best matches to return. Default 10.
  int top = 10;
  // Feature correspondences of a complete match, 1 to 16. Default 3 (§5.2): 5-fold
  // cross-validation on the PSB training half found no better, 72.3 DCG against 72.2 at k 2 and
  // 72.3 at k 4 (FSD; HSD under the old cost 66.2 against 65.2 and 66.6; docs/benchmarks.md,
  // "k, the spacings and the geometric thresholds").
  int k = 3;
  // Scales to match at, their costs summed per target; empty (the default): every scale of
  // the database. Scales the database does not have are ignored, but one must match.
  std::vector<double> scales;
  // Weights of the scales in a target's tally, one per scale of the database in its order
  // (ascending: 0.25, 0.5, 1, 2 by default), each >= 0: a scale's match adds weight x its cost
  // and weight x its correspondences (so with missing_cost, weight x the price of each one
  // missing; weight 0 is the scale left out). Empty (the default): 1 each, §5.2's plain sum.
  // No weights by default: of those searched by 5-fold cross-validation on the PSB training
  // half (FSD), leaving out scale 1 or halving scale 2 gained 0.3 DCG (72.6 against 72.3), inside
  // the folds' spread, and a list of weights is a database's own (docs/benchmarks.md, "Scale
  // weights and the fast-mode count").
  std::vector<double> scale_weights;
  // Match only the query's fast_features most distinctive features per scale by predicted
  // distinction (§7), spaced min_length x its RAVG, instead of all its sample points.
  // Default off.
  bool fast = false;
  // Query features per scale in fast mode, at least 1. Default 64: chosen by 5-fold
  // cross-validation on the PSB training half, 71.2 DCG against 69.3 at 16 and 70.6 at 32 (FSD;
  // HSD 67.4 against 66.7 at 32), 96 no better, all 128 72.3 at twice the ranking time
  // (docs/benchmarks.md, "Fast mode").
  int fast_features = 64;
  // The shape term of a correspondence: the rank cost alpha_rank x C_rank^gamma_rank (true,
  // the default, §5.1.2), or the L2 descriptor distance (false: the ablation of Table 5.2).
  bool use_rank = true;
  // Targets bring their selected features (true, the default: §5.1's distinctive targets), or
  // all their sample points (false: the ablation of Table 5.2).
  bool distinct = true;
  // -1 (the default): each target's stored selection. N >= 0: each target's features selected
  // again from its stored scores with this cap (0: as many as the spacing allows), to compare
  // caps without a rebuild.
  int max_target_features = -1;
  // Threshold on C_rank, the sum of both features' rank positions (0: none). Default 64:
  // chosen by 5-fold cross-validation on the PSB training half, 67.7 DCG against 66.2 at the
  // former 256, better in every fold, and queries by id ~1.6x faster; without a threshold searches
  // enumerate hopeless correspondences (docs/benchmarks.md, "Rank threshold",
  // "Cross-validation").
  double max_rank = 64;
  // Weight and exponent of the rank cost. Defaults 0.01 and 1: a rank sum r costs 0.01 r, at
  // most 0.64 below max_rank, against the geometric terms' 0.0625 each. §5.2's exponent 4 made
  // the cost of one bad pair outweigh any number of good ones; with missing_cost (below), 1
  // scored 68.4 DCG in 5-fold cross-validation against 67.7 for 4 (+2.5 NN, better in all five
  // folds; docs/benchmarks.md, "Cost terms and the price of a missing correspondence").
  double alpha_rank = 0.01;
  double gamma_rank = 1;
  // Distinction weight beta in [0, 1] (the future work of ch. 9): each correspondence's cost
  // (shape, radius and normal terms; not the chords) is multiplied by 1 - beta x D, where D is
  // the target feature's stored distinction score (predicted for an unclassified target), so
  // that matches on a target's distinctive regions cost less. Default 0 (off): no gain measured
  // (leave-one-out 70.7 DCG at 0, 0.5 and 1 with the old cost; 68.4 held out at 0 and 0.5).
  double distinction_weight = 0;
  // What a target pays for each correspondence its matches lack (k per scale, less the size of
  // its best match there): > 0 ranks targets by summed cost plus this per missing
  // correspondence, so a cheap partial match may rank before a costly deeper one; 0 ranks by
  // correspondences matched first, then cost, as if a missing one cost infinitely much. Each
  // target's match at a scale is its deepest either way. Default 0.7, about the costliest
  // correspondence max_rank admits (0.01 x 64 = 0.64; the best price sat there at every
  // exponent and threshold tried, so scale it with them): chosen by 5-fold cross-validation
  // (docs/benchmarks.md, "Cost terms and the price of a missing correspondence").
  double missing_cost = 0.7;
  // Thresholds of the geometric terms (§5.1.3-5.1.4): radius ratio, radial normal, chord
  // length and chord orientation differences. Defaults 0.25 (§5.2): in 5-fold cross-validation
  // (FSD) 0.15 and 0.35 each moved DCG by at most 0.5 against 72.3, inside the folds' spread, the
  // best (radius 0.35, +0.2) losing NN (docs/benchmarks.md, "k, the spacings and the geometric
  // thresholds").
  double max_radius = 0.25, max_normal = 0.25, max_length = 0.25, max_orientation = 0.25;
  // Features of one match at least this x the object's RAVG apart, and the spacing of fast
  // mode's query features. Default 0.3 (§5.2): 0.2 and 0.4 scored the same 72.3 DCG in 5-fold
  // cross-validation (FSD; docs/benchmarks.md, "k, the spacings and the geometric
  // thresholds").
  double min_length = 0.3;

  // Search every target to the end (true), or first take candidates from an index over the
  // stored selected features and search only those (false, the default): each of the query's
  // features votes for the `candidate_neighbors` targets owning its nearest stored features,
  // and the `candidates` targets with the most votes are searched. With candidates at least
  // the number of targets the two give the same list. Defaults chosen by measurement on the
  // PSB training set (docs/benchmarks.md, "Candidate stage").
  bool exhaustive = false;
  int candidates = 96;
  int candidate_neighbors = 32;
  // Index groups each query feature looks into (0: all, the exact nearest features).
  int candidate_probes = 8;
  // A new query's (a file's) rank-to-difference mappings are its descriptors' retrieval lists
  // over the stored population. Up to rtd_sample_from meshes they are measured against every
  // one; beyond, they are a stratified sample of each list (issue 37: the cost no longer grows
  // with N): measured exactly against the query's candidates (above: the meshes most like it,
  // where its first ranks are) and against rtd_sample meshes spread evenly over the others,
  // each standing for its share of them. 0 in rtd_sample: always every mesh. The defaults keep
  // the benchmark's collections exact (4096 > 904); at 100,344 meshes a scale's RTDs then take
  // 86 ms instead of 7.7 s (every mesh of the 904 takes 56 ms), and 5-fold cross-validation
  // with as coarse a sample (6 meshes beside the candidates, each standing for ~100) kept DCG
  // at 72.5 against 72.4 (docs/benchmarks.md, "A query's RTDs, sampled").
  int rtd_sample_from = 4096;
  int rtd_sample = 1024;
  // Filters on the targets, applied before the candidate stage (so the top is the top among
  // them). within_class: only meshes of this class or of a class below it (empty, the default:
  // every mesh, classified or not); NotFound for an unknown class. within_ids: only these
  // meshes (empty, the default: no restriction); an id that is not stored is NotFound.
  std::string within_class;
  std::vector<MeshId> within_ids;
  // Fill each match's matched feature pairs (QueryMatch::pairs), the positions the web page
  // draws. Default false: a result without them is a few hundred bytes a match, not kilobytes.
  bool pairs = false;
};

}  // namespace shapedb
SHAPEDB_API_END
