#include "frontend/json.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <filesystem>

namespace shapedb::frontend {
namespace {

nlohmann::json Vec(const Eigen::Vector3d& v) { return nlohmann::json::array({v.x(), v.y(), v.z()}); }
nlohmann::json ClassOrNull(const std::string& name) {
  return name.empty() ? nlohmann::json(nullptr) : nlohmann::json(name);
}

}  // namespace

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

nlohmann::json MeshJson(const MeshInfo& m) {
  nlohmann::json axes = nlohmann::json::array();
  for (int k = 0; k < 3; ++k) axes.push_back(Vec(m.stats.axes.col(k)));
  return {
      {"id", m.id},
      {"name", m.name},
      {"class", ClassOrNull(m.class_name)},
      {"source_path", m.source_path},
      {"source_format", m.source_format},
      {"vertices", m.vertex_count},
      {"triangles", m.triangle_count},
      {"dropped_degenerate", m.dropped_degenerate},
      {"area", m.stats.area},
      {"center", Vec(m.stats.center)},
      {"radius", m.stats.radius},
      {"axes", axes},
      {"axis_variances", Vec(m.stats.axis_variances)},
      {"bbox", {{"min", Vec(m.stats.bbox_min)}, {"max", Vec(m.stats.bbox_max)}}},
      {"inserted_unix_ms", m.inserted_unix_ms},
  };
}

nlohmann::json MeshSummaryJson(const MeshInfo& m) {
  return {{"id", m.id}, {"name", m.name}, {"class", ClassOrNull(m.class_name)}};
}

nlohmann::json MatchJson(const QueryMatch& m) {
  nlohmann::json pairs = nlohmann::json::array();
  for (const MatchedPair& p : m.pairs) {
    pairs.push_back({{"scale", p.scale},
                     {"query_point", p.query_point},
                     {"target_point", p.target_point},
                     {"query_position", Vec(p.query_position)},
                     {"target_position", Vec(p.target_position)},
                     {"cost", p.cost}});
  }
  return {{"id", m.id},     {"name", m.name},       {"class", ClassOrNull(m.class_name)},
          {"cost", m.cost}, {"matched", m.matched}, {"complete_scales", m.complete_scales},
          {"pairs", pairs}};
}

nlohmann::json QueryJson(const QueryResult& r) {
  nlohmann::json matches = nlohmann::json::array();
  for (const QueryMatch& m : r.matches) matches.push_back(MatchJson(m));
  return {{"matches", matches},
          {"stale", r.stale},
          {"targets", r.targets},
          {"candidates", r.candidates},
          {"searched", r.searched},
          {"seconds", r.seconds},
          {"describe_seconds", r.describe_seconds}};
}

nlohmann::json ClassifyJson(const ClassifyResult& r) {
  nlohmann::json classes = nlohmann::json::array();
  for (const ClassVote& v : r.classes) classes.push_back({{"class", v.class_name}, {"score", v.score}});
  nlohmann::json j = QueryJson(r.query);
  j["class"] = r.class_name;
  j["score"] = r.score;
  j["classes"] = classes;
  return j;
}

nlohmann::json ClassesJson(const std::vector<ClassInfo>& classes) {
  nlohmann::json out = nlohmann::json::array();
  for (const ClassInfo& c : classes) {
    out.push_back({{"name", c.name}, {"parent", ClassOrNull(c.parent)}, {"members", c.member_count}});
  }
  return out;
}

nlohmann::json DistinctionInfoJson(const DistinctionInfo& d) {
  return {{"generation", d.generation},
          {"complete", d.complete},
          {"metric", d.metric},
          {"truncation", d.truncation},
          {"maintained", d.maintained},
          {"descriptor", DescriptorTypeName(d.descriptor)},
          {"classified_meshes", d.classified_meshes},
          {"seconds", d.seconds}};
}

nlohmann::json CheckJson(const Status& status, const CheckReport& report) {
  return {{"ok", status.ok()},
          {"meshes", report.meshes},
          {"classes", report.classes},
          {"records", report.records},
          {"problems", report.problems},
          {"deep", report.deep},
          {"deep_recomputed", report.deep_recomputed},
          {"deep_records", report.deep_records}};
}

nlohmann::json ImportReportJson(const ImportReport& r, const char* key) {
  nlohmann::json failures = nlohmann::json::array();
  for (const auto& [what, error] : r.failures) failures.push_back({{key, what}, {"error", error}});
  return {{"inserted", r.inserted}, {"skipped_existing", r.skipped_existing}, {"failures", failures}};
}

nlohmann::json MeshDistinctionJson(const MeshDistinction& d) {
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
  return {{"generation", d.generation}, {"scales", scales}};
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
  const DescriptorOptions& d = db.descriptor_config();
  std::uint64_t classified = 0;
  for (const MeshInfo& m : meshes) classified += m.class_name.empty() ? 0 : 1;
  nlohmann::json types = nlohmann::json::array();
  if (d.sd) types.push_back("sd");
  if (d.hsd) types.push_back("hsd");
  if (d.fsd) types.push_back("fsd");
  return nlohmann::json{
      {"version", Version()},
      {"path", db.path()},
      {"read_only", db.read_only()},
      {"meshes", meshes.size()},
      {"classified", classified},
      {"classes", classes.size()},
      {"descriptors",
       {{"points", d.points},
        {"scales", d.scales},
        {"seed", d.seed},
        {"frame", DescriptorFrameName(d.frame)},
        {"types", types}}},
      {"pca", {{"generation", pca.generation}, {"complete", pca.complete}, {"bases", pca.bases.size()}}},
      {"distinction", DistinctionInfoJson(distinction)},
      {"disk_bytes", DirectoryBytes(db.path())}};
}

nlohmann::json ErrorJson(const Status& status) {
  return {{"error", {{"code", Status::CodeName(status.code())}, {"message", status.message()}}}};
}

std::string Dump(const nlohmann::json& j, int indent) {
  return j.dump(indent, ' ', false, nlohmann::json::error_handler_t::replace);
}

}  // namespace shapedb::frontend
