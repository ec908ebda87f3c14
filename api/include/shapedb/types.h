// The value types shared by the public API and the store beneath it: mesh ids and records,
// storage sizes and check reports. The store includes this header, never the facade.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "shapedb/export.h"
#include "shapedb/mesh.h"

SHAPEDB_API_BEGIN
namespace shapedb {

// Identifies a stored mesh; ids increase with every insert and are never reused.
using MeshId = std::uint64_t;

// Everything stored about a mesh except its geometry.
struct MeshInfo {
  MeshId id = 0;
  std::string name;         // unique within the database, e.g. "m1231"
  std::string source_path;  // the file it came from; empty for an in-memory mesh
  std::string class_name;   // leaf class; empty when unclassified
  MeshStats stats;
  std::uint64_t vertex_count = 0;
  std::uint64_t triangle_count = 0;
  std::uint64_t dropped_degenerate = 0;  // degenerate triangles dropped on import
  std::string source_format;             // "off", "ply-binary", ..., or "memory"
  std::int64_t inserted_unix_ms = 0;
};

// Bytes stored for one mesh, per kind of record.
struct StorageItem {
  std::string what;  // "geometry", "samples", "raw-hsd", "pca-fsd", ...
  std::uint64_t bytes = 0;
};

// What Check found.
struct CheckReport {
  std::uint64_t meshes = 0;
  std::uint64_t classes = 0;
  std::uint64_t records = 0;          // records decoded, over all column families
  std::vector<std::string> problems;  // empty when the store is consistent
  // CheckDeep only: whether distinction was recomputed (it is not while it is stale: there is
  // nothing current to compare), and how many stored distinction, RTD, selection and R-list
  // records were compared with the recomputation.
  bool deep = false;
  bool deep_recomputed = false;
  std::uint64_t deep_records = 0;
  // CheckDeep of approximate lists (DistinctionInfo::approximate_lists), which no computation
  // reproduces: the lists sampled and compared with exact ones, and their mean recall@R
  // (Options::min_list_recall bounds it). 0 lists and recall 1 where the lists are exact and
  // compared in full.
  std::uint64_t lists_sampled = 0;
  double list_recall = 1;
};

}  // namespace shapedb
SHAPEDB_API_END
