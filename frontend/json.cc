#include "frontend/json.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <filesystem>

namespace shapedb::frontend {

namespace json_internal {

Status JsonTypeError(const std::string& where, const char* expected) {
  return Status::InvalidArgument((where.empty() ? std::string("value") : where) + " must be " + expected);
}

}  // namespace json_internal

Status StatusOf(const std::string& code, const std::string& message) {
  using C = Status::Code;
  for (C c : {C::kOk, C::kNotFound, C::kCorruption, C::kInvalidArgument, C::kIOError, C::kAlreadyExists, C::kCancelled,
              C::kFailedPrecondition, C::kNotSupported, C::kInternal, C::kUnauthenticated}) {
    if (code == Status::CodeName(c)) return Status::FromCode(c, message);
  }
  return Status::Internal(code + ": " + message);
}

Result<MeshId> ResolveMesh(const Database& db, const std::string& id_or_name) {
  if (!id_or_name.empty() &&
      std::all_of(id_or_name.begin(), id_or_name.end(), [](char c) { return c >= '0' && c <= '9'; })) {
    MeshId id = 0;
    const auto [end, ec] = std::from_chars(id_or_name.data(), id_or_name.data() + id_or_name.size(), id);
    if (ec != std::errc()) return Status::NotFound("no mesh with id " + id_or_name + " (beyond any id)");
    return id;
  }
  return db.FindByName(id_or_name);
}

nlohmann::json MeshSummaryJson(const MeshInfo& m) {
  const nlohmann::json all = ToJson(m);
  return {{"id", all["id"]}, {"name", all["name"]}, {"class", all["class"]}};
}

nlohmann::json MeshDistinctionSummaryJson(const MeshDistinction& d) {
  const auto mean = [](const std::vector<float>& v) -> nlohmann::json {
    double sum = 0;
    std::size_t n = 0;
    for (float x : v) {
      if (std::isfinite(x)) {
        sum += x;
        ++n;
      }
    }
    return n == 0 ? nlohmann::json(nullptr) : nlohmann::json(sum / static_cast<double>(n));
  };
  nlohmann::json scales = nlohmann::json::array();
  for (const ScaleDistinction& s : d.scales) {
    scales.push_back({{"scale", s.scale},
                      {"mean_distinction", mean(s.scores)},
                      {"mean_predicted", mean(s.predicted)},
                      {"selected", s.selected},
                      {"selected_by_prediction", s.selected_by_prediction}});
  }
  return {{"generation", d.generation}, {"scales", scales}, {"distinction_class", d.distinction_class}};
}

nlohmann::json CheckJson(const Status& status, const CheckReport& report) {
  nlohmann::json j = ToJson(report);
  j["ok"] = status.ok();
  return j;
}

std::uint64_t DirectoryBytes(const std::string& path) {
  std::uint64_t bytes = 0;
  std::error_code ec;
  for (const auto& e : std::filesystem::recursive_directory_iterator(path, ec)) {
    std::error_code size_ec;
    if (e.is_regular_file(size_ec)) {
      const std::uintmax_t n = e.file_size(size_ec);
      if (!size_ec) bytes += n;
    }
  }
  return bytes;
}

Result<nlohmann::json> DatabaseInfoJson(const Database& db) {
  SHAPEDB_ASSIGN_OR_RETURN(const std::vector<MeshInfo> meshes, db.List());
  SHAPEDB_ASSIGN_OR_RETURN(const std::vector<ClassInfo> classes, db.Classes());
  SHAPEDB_ASSIGN_OR_RETURN(const PcaInfo pca, db.GetPcaInfo());
  SHAPEDB_ASSIGN_OR_RETURN(const DistinctionInfo distinction, db.GetDistinctionInfo());
  std::uint64_t classified = 0;
  for (const MeshInfo& m : meshes) classified += m.class_name.empty() ? 0 : 1;
  return nlohmann::json{{"version", Version()},
                        {"path", db.path()},
                        {"read_only", db.read_only()},
                        {"meshes", meshes.size()},
                        {"classified", classified},
                        {"classes", classes.size()},
                        {"descriptors", ToJson(db.descriptor_config())},
                        {"pca", ToJson(pca)},
                        {"distinction", ToJson(distinction)},
                        {"disk_bytes", DirectoryBytes(db.path())}};
}

nlohmann::json ErrorJson(const Status& status) {
  return {{"error", {{"code", Status::CodeName(status.code())}, {"message", status.message()}}}};
}

std::string Dump(const nlohmann::json& j, int indent) {
  return j.dump(indent, ' ', false, nlohmann::json::error_handler_t::replace);
}

}  // namespace shapedb::frontend
