// Store::Check: every record decodes, and the families agree with one another.
#include <algorithm>
#include <map>
#include <set>
#include <unordered_map>

#include "storage/store.h"

namespace shapedb::storage {
namespace {

constexpr std::size_t kMaxProblems = 200;

std::string Printable(std::string_view key) {
  std::string out;
  for (char c : key.substr(0, 64)) {
    const auto u = static_cast<unsigned char>(c);
    if (u >= 32 && u < 127) {
      out += c;
    } else {
      static constexpr char kHex[] = "0123456789abcdef";
      out += "\\x";
      out += kHex[u >> 4];
      out += kHex[u & 15];
    }
  }
  return out;
}

}  // namespace

Status Store::Check(CheckReport* report, const std::function<bool(MeshId)>& elsewhere) const {
  CheckReport local;
  CheckReport& r = report ? *report : local;
  r = CheckReport{};
  const auto problem = [&](std::string p) {
    if (r.problems.size() < kMaxProblems) r.problems.push_back(std::move(p));
    return Status::OK();
  };
  const std::unique_ptr<Snapshot> snap = GetSnapshot();

  // meta
  std::uint64_t next_id = 0;
  {
    Result<DatabaseMeta> meta = ReadMeta(snap.get());
    if (!meta.ok()) {
      (void)problem("meta: " + meta.status().ToString());
    } else {
      ++r.records;
      next_id = meta->next_mesh_id;
      if (meta->format != "shapedb") (void)problem("meta: format is '" + meta->format + "'");
    }
  }
  Status io = ForEachRaw(snap.get(), Family::kMeta, [&](std::string_view key, std::string_view) {
    // A shard's prepared write waits there until it commits or the shard recovers, beside the
    // generation of the last one it applied (api/shards.h).
    if (key != kMetaKey && key != kPendingKey && key != kAppliedKey) {
      return problem("meta: unexpected key '" + Printable(key) + "'");
    }
    return Status::OK();
  });

  // classes
  std::map<std::string, ClassRecord> classes;
  if (io.ok()) {
    io = ForEachRaw(snap.get(), Family::kClasses, [&](std::string_view key, std::string_view value) {
      Result<ClassRecord> rec = DecodeClass(value);
      if (!rec.ok()) return problem("classes['" + Printable(key) + "']: " + rec.status().ToString());
      ++r.records;
      if (rec->name != key) return problem("classes['" + Printable(key) + "']: record names '" + rec->name + "'");
      classes.emplace(rec->name, *rec);
      return Status::OK();
    });
  }
  for (const auto& [name, rec] : classes) {
    if (!rec.parent.empty() && !classes.contains(rec.parent)) {
      (void)problem("classes['" + name + "']: parent '" + rec.parent + "' does not exist");
    }
  }
  r.classes = classes.size();

  // meshes, with their name, geometry and membership entries
  std::unordered_map<MeshId, MeshInfo> meshes;
  if (io.ok()) {
    io = ForEachRaw(snap.get(), Family::kMeshes, [&](std::string_view key, std::string_view value) {
      MeshId id = 0;
      if (!ParseMeshKey(key, &id)) return problem("meshes: malformed key '" + Printable(key) + "'");
      const std::string where = "meshes[" + std::to_string(id) + "]";
      Result<MeshInfo> info = DecodeMesh(value);
      if (!info.ok()) return problem(where + ": " + info.status().ToString());
      ++r.records;
      if (info->id != id) return problem(where + ": record has id " + std::to_string(info->id));
      if (id == 0 || id >= next_id) {
        (void)problem(where + ": id is not below the next id " + std::to_string(next_id));
      }
      if (!info->class_name.empty() && !classes.contains(info->class_name)) {
        (void)problem(where + ": class '" + info->class_name + "' does not exist");
      }
      meshes.emplace(id, std::move(info).value());
      return Status::OK();
    });
  }
  r.meshes = meshes.size();

  std::set<MeshId> with_geometry;
  if (io.ok()) {
    io = ForEachRaw(snap.get(), Family::kGeometry, [&](std::string_view key, std::string_view value) {
      MeshId id = 0;
      if (!ParseMeshKey(key, &id)) return problem("geometry: malformed key '" + Printable(key) + "'");
      const std::string where = "geometry[" + std::to_string(id) + "]";
      Result<Mesh> mesh = DecodeGeometry(value);
      if (!mesh.ok()) return problem(where + ": " + mesh.status().ToString());
      ++r.records;
      with_geometry.insert(id);
      const auto it = meshes.find(id);
      if (it == meshes.end()) return problem(where + ": orphaned (no mesh record)");
      if (static_cast<std::uint64_t>(mesh->V.rows()) != it->second.vertex_count ||
          static_cast<std::uint64_t>(mesh->F.rows()) != it->second.triangle_count) {
        (void)problem(where + ": " + std::to_string(mesh->V.rows()) + " vertices and " +
                      std::to_string(mesh->F.rows()) + " triangles, but the mesh record says " +
                      std::to_string(it->second.vertex_count) + " and " + std::to_string(it->second.triangle_count));
      }
      return Status::OK();
    });
  }

  std::unordered_map<MeshId, std::string> name_of;
  if (io.ok()) {
    io = ForEachRaw(snap.get(), Family::kNames, [&](std::string_view key, std::string_view value) {
      MeshId id = 0;
      const std::string where = "names['" + Printable(key) + "']";
      if (!ParseMeshKey(value, &id)) return problem(where + ": value is not an 8-byte mesh id");
      ++r.records;
      const auto it = meshes.find(id);
      if (it == meshes.end()) return problem(where + ": orphaned (mesh " + std::to_string(id) + " does not exist)");
      if (it->second.name != key)
        return problem(where + ": mesh " + std::to_string(id) + " is named '" + it->second.name + "'");
      name_of.emplace(id, std::string(key));
      return Status::OK();
    });
  }

  std::set<MeshId> with_member;
  if (io.ok()) {
    io = ForEachRaw(snap.get(), Family::kMembers, [&](std::string_view key, std::string_view value) {
      std::string cls;
      MeshId id = 0;
      if (!ParseMemberKey(key, &cls, &id)) return problem("members: malformed key '" + Printable(key) + "'");
      ++r.records;
      const std::string where = "members['" + cls + "', " + std::to_string(id) + "]";
      if (!value.empty()) (void)problem(where + ": value is not empty");
      if (!classes.contains(cls)) (void)problem(where + ": class does not exist");
      const auto it = meshes.find(id);
      if (it == meshes.end()) return problem(where + ": orphaned (mesh does not exist)");
      if (it->second.class_name != cls) {
        return problem(where + ": mesh's class is '" + it->second.class_name + "'");
      }
      with_member.insert(id);
      return Status::OK();
    });
  }
  if (!io.ok()) return io;

  for (const auto& [id, info] : meshes) {
    const std::string where = "meshes[" + std::to_string(id) + "]";
    if (!with_geometry.contains(id)) (void)problem(where + ": geometry record is missing");
    if (!name_of.contains(id)) (void)problem(where + ": name entry '" + info.name + "' is missing");
    if (!info.class_name.empty() && !with_member.contains(id)) {
      (void)problem(where + ": membership entry of class '" + info.class_name + "' is missing");
    }
  }

  std::vector<MeshId> ids;
  for (const auto& [id, info] : meshes) ids.push_back(id);
  std::sort(ids.begin(), ids.end());
  SHAPEDB_RETURN_IF_ERROR(CheckDescriptorFamilies(
      snap.get(), ids, [&](std::string p) { (void)problem(std::move(p)); }, &r));
  SHAPEDB_RETURN_IF_ERROR(CheckDistinctionFamilies(
      snap.get(), ids, elsewhere, [&](std::string p) { (void)problem(std::move(p)); }, &r));

  if (r.problems.empty()) return Status::OK();
  return Status::Corruption(std::to_string(r.problems.size()) + " problem(s) found, first: " + r.problems.front());
}

Result<std::string> Store::ReplicatedDigest(const Snapshot* snap) const {
  std::string out;
  const auto add = [&](std::string_view k, std::string_view v) {
    out += std::to_string(k.size()) + ":" + std::string(k) + std::to_string(v.size()) + ":" + std::string(v);
  };
  SHAPEDB_RETURN_IF_ERROR(ForEachRaw(snap, Family::kClasses, [&](std::string_view k, std::string_view v) {
    add(k, v);
    return Status::OK();
  }));
  SHAPEDB_RETURN_IF_ERROR(ForEachRaw(snap, Family::kModels, [&](std::string_view k, std::string_view v) {
    if (k == kPcaStateKey) {
      SHAPEDB_ASSIGN_OR_RETURN(PcaState s, DecodePcaState(v));
      s.started_unix_ms = s.completed_unix_ms = 0;
      add(k, EncodePcaState(s));
    } else if (k == kDistinctionStateKey) {
      SHAPEDB_ASSIGN_OR_RETURN(DistinctionState s, DecodeDistinctionState(v));
      s.built_unix_ms = 0;
      s.seconds = 0;
      add(k, EncodeDistinctionState(s));
    } else {
      add(k, v);
    }
    return Status::OK();
  }));
  return out;
}

}  // namespace shapedb::storage
