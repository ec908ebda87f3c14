#include "storage/codec.h"

#include <cstring>

#include "storage/capnp_util.h"

namespace shapedb::storage {
namespace {

void SetVec3(sc::Vec3::Builder b, const Eigen::Vector3d& v) {
  b.setX(v.x());
  b.setY(v.y());
  b.setZ(v.z());
}

Eigen::Vector3d GetVec3(sc::Vec3::Reader r) { return {r.getX(), r.getY(), r.getZ()}; }

}  // namespace

std::uint16_t CurrentSchemaVersion() { return sc::CURRENT_SCHEMA_VERSION; }

std::string EncodeMeta(const DatabaseMeta& meta) {
  capnp::MallocMessageBuilder message;
  auto b = message.initRoot<sc::DatabaseMeta>();
  b.setSchemaVersion(sc::CURRENT_SCHEMA_VERSION);
  b.setFormat(Text(meta.format));
  b.setNextMeshId(meta.next_mesh_id);
  b.setCreatedUnixMs(meta.created_unix_ms);
  b.setLibraryVersion(Text(meta.library_version));
  return ToBytes(message);
}

Result<DatabaseMeta> DecodeMeta(std::string_view bytes) {
  DatabaseMeta out;
  SHAPEDB_RETURN_IF_ERROR(Decode<sc::DatabaseMeta>(bytes, "meta", [&](sc::DatabaseMeta::Reader r) {
    out.schema_version = r.getSchemaVersion();
    out.format = Str(r.getFormat());
    out.next_mesh_id = r.getNextMeshId();
    out.created_unix_ms = r.getCreatedUnixMs();
    out.library_version = Str(r.getLibraryVersion());
    return Status::OK();
  }));
  return out;
}

std::string EncodeMesh(const MeshInfo& info) {
  capnp::MallocMessageBuilder message;
  auto b = message.initRoot<sc::MeshRecord>();
  b.setSchemaVersion(sc::CURRENT_SCHEMA_VERSION);
  b.setId(info.id);
  b.setName(Text(info.name));
  b.setSourcePath(Text(info.source_path));
  b.setClassName(Text(info.class_name));
  auto s = b.initStats();
  s.setArea(info.stats.area);
  SetVec3(s.initCenter(), info.stats.center);
  s.setRadius(info.stats.radius);
  auto axes = s.initAxes(9);
  for (unsigned i = 0; i < 9; ++i) axes.set(i, info.stats.axes.data()[i]);
  SetVec3(s.initAxisVariances(), info.stats.axis_variances);
  SetVec3(s.initBboxMin(), info.stats.bbox_min);
  SetVec3(s.initBboxMax(), info.stats.bbox_max);
  b.setVertexCount(info.vertex_count);
  b.setTriangleCount(info.triangle_count);
  b.setDroppedDegenerate(info.dropped_degenerate);
  b.setSourceFormat(Text(info.source_format));
  b.setInsertedUnixMs(info.inserted_unix_ms);
  return ToBytes(message);
}

Result<MeshInfo> DecodeMesh(std::string_view bytes) {
  MeshInfo out;
  SHAPEDB_RETURN_IF_ERROR(Decode<sc::MeshRecord>(bytes, "mesh", [&](sc::MeshRecord::Reader r) {
    out.id = r.getId();
    out.name = Str(r.getName());
    out.source_path = Str(r.getSourcePath());
    out.class_name = Str(r.getClassName());
    const auto s = r.getStats();
    out.stats.area = s.getArea();
    out.stats.center = GetVec3(s.getCenter());
    out.stats.radius = s.getRadius();
    const auto axes = s.getAxes();
    if (axes.size() != 9) {
      return Status::Corruption("mesh record " + std::to_string(out.id) + " has " + std::to_string(axes.size()) +
                                " axis entries, not 9");
    }
    for (unsigned i = 0; i < 9; ++i) out.stats.axes.data()[i] = axes[i];
    out.stats.axis_variances = GetVec3(s.getAxisVariances());
    out.stats.bbox_min = GetVec3(s.getBboxMin());
    out.stats.bbox_max = GetVec3(s.getBboxMax());
    out.vertex_count = r.getVertexCount();
    out.triangle_count = r.getTriangleCount();
    out.dropped_degenerate = r.getDroppedDegenerate();
    out.source_format = Str(r.getSourceFormat());
    out.inserted_unix_ms = r.getInsertedUnixMs();
    return Status::OK();
  }));
  return out;
}

std::string EncodeGeometry(const Mesh& mesh) {
  const auto nv = static_cast<std::size_t>(mesh.V.rows()), nt = static_cast<std::size_t>(mesh.F.rows());
  // One segment big enough for the whole record avoids a multi-segment message.
  capnp::MallocMessageBuilder message(static_cast<unsigned>(3 * nv + (3 * nt + 1) / 2 + 32));
  auto b = message.initRoot<sc::GeometryRecord>();
  b.setSchemaVersion(sc::CURRENT_SCHEMA_VERSION);
  auto v = b.initVertices(static_cast<unsigned>(3 * nv));
  for (std::size_t i = 0; i < 3 * nv; ++i) v.set(static_cast<unsigned>(i), mesh.V.data()[i]);
  auto t = b.initTriangles(static_cast<unsigned>(3 * nt));
  for (std::size_t i = 0; i < 3 * nt; ++i) {
    t.set(static_cast<unsigned>(i), static_cast<std::uint32_t>(mesh.F.data()[i]));
  }
  return ToBytes(message);
}

Result<Mesh> DecodeGeometry(std::string_view bytes) {
  Mesh out;
  SHAPEDB_RETURN_IF_ERROR(Decode<sc::GeometryRecord>(bytes, "geometry", [&](sc::GeometryRecord::Reader r) {
    const auto v = r.getVertices();
    const auto t = r.getTriangles();
    if (v.size() % 3 != 0 || t.size() % 3 != 0) {
      return Status::Corruption("geometry record lists are not multiples of 3");
    }
    out.V.resize(v.size() / 3, 3);
    for (unsigned i = 0; i < v.size(); ++i) out.V.data()[i] = v[i];
    out.F.resize(t.size() / 3, 3);
    for (unsigned i = 0; i < t.size(); ++i) {
      const std::uint32_t idx = t[i];
      if (idx >= v.size() / 3) {
        return Status::Corruption("geometry record has triangle index " + std::to_string(idx) + " beyond its " +
                                  std::to_string(v.size() / 3) + " vertices");
      }
      out.F.data()[i] = static_cast<std::int32_t>(idx);
    }
    return Status::OK();
  }));
  return out;
}

std::string EncodeClass(const ClassRecord& record) {
  capnp::MallocMessageBuilder message;
  auto b = message.initRoot<sc::ClassRecord>();
  b.setSchemaVersion(sc::CURRENT_SCHEMA_VERSION);
  b.setName(Text(record.name));
  b.setParent(Text(record.parent));
  b.setOrder(record.order);
  return ToBytes(message);
}

Result<ClassRecord> DecodeClass(std::string_view bytes) {
  ClassRecord out;
  SHAPEDB_RETURN_IF_ERROR(Decode<sc::ClassRecord>(bytes, "class", [&](sc::ClassRecord::Reader r) {
    out.name = Str(r.getName());
    out.parent = Str(r.getParent());
    out.order = r.getOrder();
    return Status::OK();
  }));
  return out;
}

}  // namespace shapedb::storage
