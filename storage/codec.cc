#include "storage/codec.h"

#include <cstring>

#include <capnp/message.h>
#include <capnp/serialize.h>
#include <kj/exception.h>

#include "storage/schema/records.capnp.h"

namespace shapedb::storage {
namespace {

namespace sc = ::shapedb::storage::schema;

std::string ToBytes(capnp::MessageBuilder& message) {
  const kj::Array<capnp::word> words = capnp::messageToFlatArray(message);
  const kj::ArrayPtr<const kj::byte> bytes = words.asBytes();
  return std::string(reinterpret_cast<const char*>(bytes.begin()), bytes.size());
}

// Decodes `bytes` as a message with root T and hands its reader to `read`, bounding the work
// a damaged or hostile message can cause; every kj exception becomes Corruption.
template <typename T, typename Fn>
Status Decode(std::string_view bytes, const char* what, Fn&& read) {
  if (bytes.empty() || bytes.size() % sizeof(capnp::word) != 0) {
    return Status::Corruption(std::string(what) + " record of " + std::to_string(bytes.size()) +
                              " bytes is not a whole number of Cap'n Proto words");
  }
  // Copy into word-aligned memory: RocksDB values carry no alignment guarantee.
  kj::Array<capnp::word> words = kj::heapArray<capnp::word>(bytes.size() / sizeof(capnp::word));
  std::memcpy(words.begin(), bytes.data(), bytes.size());
  capnp::ReaderOptions limits;
  // A valid message is traversed about once; a damaged one with looping or overlapping
  // pointers is cut off after twice its size.
  limits.traversalLimitInWords = 2 * words.size() + 64;
  limits.nestingLimit = 16;
  Status status;
  kj::Maybe<kj::Exception> error = kj::runCatchingExceptions([&] {
    capnp::FlatArrayMessageReader message(words.asPtr(), limits);
    const typename T::Reader root = message.getRoot<T>();
    const std::uint16_t version = root.getSchemaVersion();
    if (version == 0) {
      status = Status::Corruption(std::string(what) + " record has no schema version");
    } else if (version > sc::CURRENT_SCHEMA_VERSION) {
      status = Status::NotSupported(std::string(what) + " record has schema version " +
                                    std::to_string(version) + ", newer than this library's " +
                                    std::to_string(sc::CURRENT_SCHEMA_VERSION));
    } else {
      status = read(root);
    }
  });
  KJ_IF_MAYBE(e, error) {
    return Status::Corruption(std::string(what) + " record does not decode: " +
                              std::string(e->getDescription().cStr()));
  }
  return status;
}

void SetVec3(sc::Vec3::Builder b, const Eigen::Vector3d& v) {
  b.setX(v.x());
  b.setY(v.y());
  b.setZ(v.z());
}

Eigen::Vector3d GetVec3(sc::Vec3::Reader r) { return {r.getX(), r.getY(), r.getZ()}; }

std::string Str(capnp::Text::Reader t) { return std::string(t.begin(), t.size()); }
capnp::Text::Reader Text(const std::string& s) { return capnp::Text::Reader(s.c_str(), s.size()); }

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
      return Status::Corruption("mesh record " + std::to_string(out.id) + " has " +
                                std::to_string(axes.size()) + " axis entries, not 9");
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
        return Status::Corruption("geometry record has triangle index " + std::to_string(idx) +
                                  " beyond its " + std::to_string(v.size() / 3) + " vertices");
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
