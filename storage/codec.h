// Cap'n Proto encoding of every stored record. kj exceptions never leave this file's
// implementation: damaged bytes decode to a Corruption status.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

#include "shapedb/mesh.h"
#include "shapedb/types.h"

namespace shapedb::storage {

// The schema version this code writes (records.capnp currentSchemaVersion).
[[nodiscard]] std::uint16_t CurrentSchemaVersion();

struct DatabaseMeta {
  std::uint16_t schema_version = 0;
  std::string format;  // "shapedb"
  std::uint64_t next_mesh_id = 1;
  std::int64_t created_unix_ms = 0;
  std::string library_version;
};

struct ClassRecord {
  std::string name;
  std::string parent;  // empty for top level
  std::uint32_t order = 0;
};

[[nodiscard]] std::string EncodeMeta(const DatabaseMeta& meta);
[[nodiscard]] Result<DatabaseMeta> DecodeMeta(std::string_view bytes);

[[nodiscard]] std::string EncodeMesh(const MeshInfo& info);
[[nodiscard]] Result<MeshInfo> DecodeMesh(std::string_view bytes);

// Geometry decoding also checks that every triangle index is within the vertex list.
[[nodiscard]] std::string EncodeGeometry(const Mesh& mesh);
[[nodiscard]] Result<Mesh> DecodeGeometry(std::string_view bytes);

[[nodiscard]] std::string EncodeClass(const ClassRecord& record);
[[nodiscard]] Result<ClassRecord> DecodeClass(std::string_view bytes);

}  // namespace shapedb::storage
