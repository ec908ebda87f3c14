#include "frontend/json.h"

#include <algorithm>
#include <charconv>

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
          {"problems", report.problems}};
}

nlohmann::json ErrorJson(const Status& status) {
  return {{"error", {{"code", Status::CodeName(status.code())}, {"message", status.message()}}}};
}

std::string Dump(const nlohmann::json& j, int indent) {
  return j.dump(indent, ' ', false, nlohmann::json::error_handler_t::replace);
}

}  // namespace shapedb::frontend
