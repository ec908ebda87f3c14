// The Princeton Shape Benchmark's evaluation tools (§9.6): scores of a distance matrix exactly
// as $SHAPEDB_PSB/README.md defines them, .matrix files, precision-recall curves, tier
// and distance images, thumbnails and best-match pages.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "shapedb/classification.h"
#include "shapedb/database.h"
#include "shapedb/export.h"
#include "shapedb/mesh.h"
#include "shapedb/status.h"

SHAPEDB_API_BEGIN
namespace shapedb {

struct RetrievalScores {
  double nearest_neighbor = 0;  // 1 if the first result is relevant
  double first_tier = 0;        // relevant among the first C - 1, over C - 1
  double second_tier = 0;       // relevant among the first 2(C - 1), over C - 1
  double e_measure = 0;         // 2 / (1/P + 1/R) over the first 32 results (0 without hits)
  double dcg = 0;               // G_1 + sum_{i>=2} G_i / log2 i, over the ideal value
};

struct ModelScores {
  std::string model;
  std::string class_name;
  RetrievalScores scores;
};

struct ClassScores {
  std::string class_name;
  int size = 0;
  RetrievalScores mean;
};

struct BenchmarkResult {
  std::vector<ModelScores> per_model;  // queries, in classification order
  std::vector<ClassScores> per_class;  // classes that had queries
  RetrievalScores micro;               // mean over queries
  RetrievalScores macro;               // mean over classes of the class means
};

// Scores an N by N row-major matrix (entry i * N + j: distance from model i to model j, in
// cla.ModelOrder() order): every model of a class with more than 2 members, not named "-1", is
// a query; the others are ranked by distance, query excluded, ties by lower index.
[[nodiscard]] Result<BenchmarkResult> EvaluateDistanceMatrix(const std::vector<float>& matrix,
                                                             const Classification& cla);

// Scores ranked lists: ranked[q] holds the indices (in cla.ModelOrder() order) of the models
// query q was ranked against, best first; an empty list means q is not a query. Relevance is
// membership of q's class, C is 1 + the members of q's class among its list, and a query counts
// when its class has more than 2 models in the whole classification (not named "-1") and at
// least one of them is in its list. EvaluateDistanceMatrix is this with every other model in
// each list; cross-validation gives each held-out query the training folds' models.
[[nodiscard]] Result<BenchmarkResult> EvaluateRankings(const std::vector<std::vector<int>>& ranked,
                                                       const Classification& cla);

// A class-stratified split into `folds` folds (2 or more): per model (in cla.ModelOrder()
// order) its fold. Each class's models are shuffled with `seed` and dealt to the folds in turn,
// each class starting where the last one stopped, so that every fold holds every class with at
// least `folds` models and the folds' sizes differ by at most one.
[[nodiscard]] Result<std::vector<int>> StratifiedFolds(const Classification& cla, int folds, std::uint64_t seed);

// Distances between every pair of meshes of a database under a matching method, row i being
// meshes[i] as the query (row-major, #meshes^2): "ghsd", "d2", "shells" (global descriptors,
// L2), or "local-l2" (each query descriptor's nearest target descriptor, summed, §7.2.3) with
// targets reduced by "-distinct", "-random" or "-likely" selections, at "@<scale>" (default
// 1.0); or "pds" and its variants (suffixes -random, -unlikely, -midlikely, -predicted: every
// target's features another selection of as many, the baselines of distinction; -nodistinct,
// -l2, -scale1, -fast[<N>], -f<N>, -k<N>,
// -maxrank<R>, -exhaustive, -c<N>, -cn<N>, -cp<N>, ...: the QueryOptions distinct, use_rank,
// scales, fast and fast_features, max_target_features, k, max_rank, exhaustive, candidates,
// candidate_neighbors, candidate_probes), whose row i holds each other mesh's position (1 =
// best) in the list that Query ranks for meshes[i] among `meshes`. An unknown method, or a
// number out of range in one, is InvalidArgument naming it. Runs on one database (a sharded one
// is NotSupported: evaluate one database of the same meshes).
[[nodiscard]] Result<std::vector<float>> DistanceMatrix(const Database& db, const std::vector<MeshId>& meshes,
                                                        std::string_view method);

// CrossValidate: held-out evaluation of matching methods, with distinction, RTDs and likelihood
// models computed without the meshes scored.
// What each fold of a cross-validation is (CrossValidationOptions::protocol).
enum class FoldProtocol : unsigned char {
  // Each fold's meshes are new queries (as from their files) against the other folds' meshes,
  // with distinction computed on those alone.
  kHeldOut = 0,
  // A labeled reference set serving unlabeled inserts: each fold in turn is in the database
  // unlabeled beside the other folds' labeled meshes (in the lists, ranked, not scored, as a
  // database holds meshes inserted unclassified), and its meshes are queried by id among
  // themselves. A query whose class has no other member in its fold is left out.
  kUnlabeledFold,
  // kUnlabeledFold's baseline: the same queries among the same targets (their own fold) with
  // every mesh labeled, so that both rank the same targets.
  kLabeledFold,
};

// "held-out", "unlabeled-fold", "labeled-fold": the names front ends take and print.
[[nodiscard]] const char* FoldProtocolName(FoldProtocol protocol);
[[nodiscard]] Result<FoldProtocol> ParseFoldProtocol(std::string_view name);

struct CrossValidationOptions {
  // Per evaluated mesh (in the order given), its fold, 0 to #folds - 1 (StratifiedFolds makes
  // them): each fold's meshes are queries against the other folds' meshes, with distinction
  // computed on those alone. Empty (the default): nothing is held out, and every mesh is a
  // leave-one-out query against the others, with distinction computed under the classes given
  // (an evaluation against another classification than the stored one).
  std::vector<int> fold_of;
  // The distinction each fold computes: these build options' metric, mode and R (kKeep: the
  // database's), selection spacing and cap, and descriptor.
  BuildOptions build;
  // Every label hidden from distinction (leave-one-out, or folds queried among themselves):
  // distinction is unsupervised, as a database without classified meshes builds it
  // (BuildReport::unsupervised), and `classes` only score the lists. Held-out folds would have
  // nothing to train on but the same shapes.
  bool hide_labels = false;
  // What each fold is (with fold_of): held out (the default), or queried among itself,
  // unlabeled beside the other folds' labels or with every label. With kLabeledFold and
  // hide_labels, no mesh is labeled: the same queries with every label hidden.
  FoldProtocol protocol = FoldProtocol::kHeldOut;
  // Progress and cancellation, over the folds done.
  ProgressCallback progress;
};

// What CrossValidate returns.
struct CrossValidationResult {
  std::vector<std::string> methods;
  // Per method and evaluated mesh: the meshes it was ranked against (indices into the meshes
  // evaluated), best first; what EvaluateRankings scores.
  std::vector<std::vector<std::vector<int>>> ranked;
  std::vector<double> seconds;     // per method: the time its lists took, all folds
  double distinction_seconds = 0;  // all folds' distinction, RTDs and models
  int folds = 0;                   // 0: nothing held out
};

// Held-out evaluation of matching methods (all but local-l2 with reduced targets): for each of
// `meshes` (stored, no repeats) with its class in `classes` ("" for none), the ranked list the
// method gives it against the meshes of the other folds (options.fold_of), or of its own fold
// (options.protocol kUnlabeledFold, kLabeledFold: queried by id), or against all
// others when nothing is held out, with every fold's distinction, RTDs, selections and
// likelihood models computed in memory from that fold's training meshes under `classes`; the
// store is not changed. A held-out query is ranked as a query from a file would be: its lists
// and RTDs measured against the training meshes, its distinction predicted. Global descriptors
// have nothing to train: their lists are the leave-one-out order restricted to the training
// meshes. FailedPrecondition before the PCA bases are built; runs on one database.
[[nodiscard]] Result<CrossValidationResult> CrossValidate(const Database& db, const std::vector<MeshId>& meshes,
                                                          const std::vector<std::string>& classes,
                                                          const std::vector<std::string>& methods,
                                                          const CrossValidationOptions& options);

// N x N raw float32, native byte order, row-major.
[[nodiscard]] Status WriteDistanceMatrix(const std::string& path, const std::vector<float>& matrix);
[[nodiscard]] Result<std::vector<float>> ReadDistanceMatrix(const std::string& path, std::size_t n);

struct PrCurve {
  std::string label;
  std::vector<double> recall;     // fixed levels, ascending
  std::vector<double> precision;  // averaged precision at each level
};

// Precision at recall levels 1/levels ... 1, each query's curve linearly interpolated between
// its hits and averaged over queries (micro) or over class means (macro).
[[nodiscard]] Result<PrCurve> PrecisionRecall(const std::vector<float>& matrix, const Classification& cla,
                                              const std::string& label, bool macro = false, int levels = 20);
// "recall,<label>,..." then one row per level.
[[nodiscard]] std::string PrCurvesCsv(const std::vector<PrCurve>& curves);
// An SVG plot with axes, grid, legend and one curve per method.
[[nodiscard]] std::string PrCurvesSvg(const std::vector<PrCurve>& curves, const std::string& title);

// PNG of the tier image: black = the model or its nearest neighbour, red = first tier, blue =
// second tier; classes separated by grey lines.
[[nodiscard]] Status WriteTierImage(const std::string& path, const std::vector<float>& matrix,
                                    const Classification& cla);
// PNG of the distance image: darker = closer.
[[nodiscard]] Status WriteDistanceImage(const std::string& path, const std::vector<float>& matrix,
                                        const Classification& cla);
// PNG thumbnail of a mesh (software rendering, size x size pixels).
[[nodiscard]] Status WriteThumbnail(const std::string& path, const Mesh& mesh, int size = 128);
// dir/index.html and dir/matches/<model>.html: each query framed green, its best matches framed
// blue (same class) or red; thumbnails[i] is model i's image path relative to dir.
[[nodiscard]] Status WriteBestMatchPages(const std::string& dir, const std::string& method,
                                         const std::vector<float>& matrix, const Classification& cla,
                                         const std::vector<std::string>& thumbnails, int top = 16);

// One query of a results page (WriteQueryPages).
struct QueryPageEntry {
  std::string title;       // what was queried, e.g. its file name or "id 12"
  Mesh query;              // its geometry, for its thumbnail
  std::string query_file;  // the file it came from, which its picture links to ("": no link)
  Result<QueryResult> result = Status::Internal("no query was run");  // the answer, or why none
  // Matches of this class are framed blue and the others red; empty: the predicted class
  // (ClassifyMatches of the result) is the reference.
  std::string expected_class;
};

// dir/index.html and dir/thumbs/*.png (query<N>.png per entry, <id>.png per matched mesh): a
// legend, then per entry the query's thumbnail framed green, its predicted class, and its
// matches in rank order with matched correspondences and cost, each picture linked to the file
// its mesh came from (a file: URL); an entry without a result shows its error.
[[nodiscard]] Status WriteQueryPages(const std::string& dir, const std::string& title,
                                     const std::vector<QueryPageEntry>& entries, const Database& db);
// The page of one query (WriteQueryPages with one entry, the query's title as the page's).
[[nodiscard]] Status WriteQueryPage(const std::string& dir, const Mesh& query, const std::string& title,
                                    const QueryResult& result, const Database& db,
                                    const std::string& expected_class = "");

}  // namespace shapedb
SHAPEDB_API_END
