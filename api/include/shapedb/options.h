// Plain option structs of the public API; every field has a default.
#pragma once

#include <cstdint>
#include <functional>
#include <string>

#include "shapedb/descriptors.h"
#include "shapedb/mesh.h"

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
  // Limits applied to every mesh file read through the database.
  ReadMeshOptions read;
  // How meshes are described (points, scales, seed, GEDT sigma); used when the database is
  // created and stored in it; an existing database keeps the configuration it was created with.
  DescriptorOptions descriptors;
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
  // Leaf class; empty leaves the mesh unclassified. An unknown class is created at top level.
  std::string class_name;
  // Recorded as the mesh's source; InsertFile sets it to the file path when empty.
  std::string source_path;
  WriteOptions write;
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
};

// A rebuild of the derived state of the database (today: the PCA bases and every mesh's
// compressed descriptors).
struct BuildOptions {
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
  // Score only the first R meshes of each retrieval list (0: the full list, exact).
  int truncation = 0;
  // Keep R-truncated distinction live (SPEC 3): store every descriptor's R-list and update
  // lists, scores, RTD prefixes and selections in the same atomic write as each later insert,
  // remove or reclassification, instead of marking distinction stale. R = truncation (128
  // when 0). A build without it switches the database back to exact batch distinction.
  bool maintained = false;
  // Feature spacing for selection, as a multiple of the mesh's RAVG.
  double min_length = 0.3;
  // At most this many features per mesh and scale (0: as many as the spacing allows). The
  // spacing alone keeps ~45 of 128 on the PSB training set; the dissertation kept ~7; 15 gave
  // the best priority-driven search there (leave-one-out DCG 65.7% against 62.7% with 7 and
  // 63.1% with all ~45).
  int max_features = 15;
  // Descriptors that distinction, RTDs and priority-driven search use: kHsd (the base
  // configuration) or kFsd (the dissertation's best, ~10x the dimensions and time; needs
  // databases that describe FSDs, the default).
  DescriptorType descriptor = DescriptorType::kHsd;
};

// How a query is matched (priority-driven search, SPEC 2). Defaults are the base
// configuration of §5.2 (with the measured max_rank and feature count of this database).
struct QueryOptions {
  int top = 10;                // best matches to return (every target is searched, so that
                               // the order of these is exact)
  int k = 3;                   // feature correspondences per complete match
  std::vector<double> scales;  // scales to match at, costs summed; empty: all of the database's
  bool fast = false;           // match only the query's most distinctive features by predicted
                               // distinction (§7) instead of all of them
  int fast_features = 16;      // query features per scale in fast mode
  bool use_rank = true;        // rank cost C_rank (false: L2 descriptor distance)
  bool distinct = true;        // targets reduced to their selected features (false: all points)
  double max_rank = 256;       // threshold on C_rank (0: none)
  double alpha_rank = 0.01, gamma_rank = 4;
  double max_radius = 0.25, max_normal = 0.25, max_length = 0.25, max_orientation = 0.25;
  double min_length = 0.3;  // x RAVG between features of one object
};

}  // namespace shapedb
