// Plain option structs of the public API; every field has a default.
#pragma once

#include <cstdint>
#include <functional>
#include <string>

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

}  // namespace shapedb
