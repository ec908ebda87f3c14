// What the front ends (the command line, the server) print: the JSON of the public API's
// values, one definition each, and the rule that names a stored mesh by id or by name.
#pragma once

#include <string>

#include <nlohmann/json.hpp>

#include "shapedb/shapedb.h"

namespace shapedb::frontend {

// A mesh named by its numeric id (all digits) or else by its name.
[[nodiscard]] Result<MeshId> ResolveMesh(const Database& db, const std::string& id_or_name);

// Everything stored about a mesh (its record and statistics).
[[nodiscard]] nlohmann::json MeshJson(const MeshInfo& info);
// id, name and class only (listings).
[[nodiscard]] nlohmann::json MeshSummaryJson(const MeshInfo& info);
[[nodiscard]] nlohmann::json MatchJson(const QueryMatch& match);
// {"matches": [...], "stale", "targets", "candidates", "searched", "seconds", "describe_seconds"}.
[[nodiscard]] nlohmann::json QueryJson(const QueryResult& result);
// {"class", "score", "classes": [{"class", "score"}], "matches": [...]}.
[[nodiscard]] nlohmann::json ClassifyJson(const ClassifyResult& result);
// [{"name", "parent", "members"}], in classification order.
[[nodiscard]] nlohmann::json ClassesJson(const std::vector<ClassInfo>& classes);
[[nodiscard]] nlohmann::json DistinctionInfoJson(const DistinctionInfo& info);
[[nodiscard]] nlohmann::json CheckJson(const Status& status, const CheckReport& report);
// {"inserted", "skipped_existing", "failures": [{"file" or "model", "error"}]}; `key` names
// what a failure's first member is ("model" for ImportCollection, "file" for ImportFolder).
[[nodiscard]] nlohmann::json ImportReportJson(const ImportReport& report, const char* key);
// Per scale: the mean stored (or predicted) distinction over the mesh's points and its
// selected features, {"generation", "scales": [{"scale", "mean_distinction", "mean_predicted",
// "selected", "selected_by_prediction"}]}.
[[nodiscard]] nlohmann::json MeshDistinctionJson(const MeshDistinction& distinction);
// Bytes of the regular files under path (a database directory), 0 where none can be read.
[[nodiscard]] std::uint64_t DirectoryBytes(const std::string& path);
// The state of a database: version, path, counts of meshes, classified meshes and classes,
// the descriptor configuration, PCA and distinction state, bytes on disk (what shapedb info
// and the server's /api/status print).
[[nodiscard]] Result<nlohmann::json> DatabaseInfoJson(const Database& db);
// {"error": {"code": "<Status code name>", "message": "..."}}: every error the front ends report
// as JSON has this shape.
[[nodiscard]] nlohmann::json ErrorJson(const Status& status);

// j as text; bytes that are not UTF-8 (a name may hold any non-space bytes) become U+FFFD
// rather than making the writer throw. indent < 0: one line.
[[nodiscard]] std::string Dump(const nlohmann::json& j, int indent = 2);

}  // namespace shapedb::frontend
