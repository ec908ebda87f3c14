// Column families and key layouts. Integer key parts are big-endian so that RocksDB's
// bytewise order is numeric order and a prefix scan (scale, mesh id) comes out sorted.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

namespace shapedb::storage {

// Every column family; all are created on first open and always opened together.
enum class Family : int {
  kMeta = 0,     // "db" -> DatabaseMeta
  kMeshes,       // mesh id -> MeshRecord
  kGeometry,     // mesh id -> GeometryRecord
  kNames,        // mesh name -> mesh id (8 bytes)
  kClasses,      // class name -> ClassRecord
  kMembers,      // class name, 0, mesh id -> empty: the meshes of each class
  kSamples,      // reserved for sample points (descriptor issue)
  kDescriptors,  // reserved for shape descriptors
  kRtd,          // reserved for rank-to-difference mappings
  kDistinction,  // reserved for distinction scores
  kFeatures,     // reserved for selected features
  kReverse,      // reserved for reverse-neighbour lists
  kModels,       // reserved for fitted models (PCA bases, likelihood)
  kCount
};

inline constexpr const char* kFamilyNames[] = {"meta",     "meshes",  "geometry",    "names", "classes",
                                               "members",  "samples", "descriptors", "rtd",   "distinction",
                                               "features", "reverse", "models"};
static_assert(sizeof(kFamilyNames) / sizeof(kFamilyNames[0]) == static_cast<int>(Family::kCount));

[[nodiscard]] inline const char* FamilyName(Family f) { return kFamilyNames[static_cast<int>(f)]; }

inline constexpr std::string_view kMetaKey = "db";
// A shard's prepared change of a sharded write (mpi/): the encoded batch it commits once the
// coordinator's manifest says the change committed, or drops otherwise.
inline constexpr std::string_view kPendingKey = "pending";
// The generation of the last sharded commit a shard applied (8 bytes, big-endian): what a
// reader of every shard compares, so that it never pairs one shard's state with another's.
inline constexpr std::string_view kAppliedKey = "applied";

inline void AppendBigEndian64(std::string* out, std::uint64_t v) {
  for (int shift = 56; shift >= 0; shift -= 8) out->push_back(static_cast<char>((v >> shift) & 0xff));
}

[[nodiscard]] inline std::uint64_t ReadBigEndian64(std::string_view bytes) {
  std::uint64_t v = 0;
  for (int i = 0; i < 8; ++i) v = (v << 8) | static_cast<unsigned char>(bytes[static_cast<std::size_t>(i)]);
  return v;
}

[[nodiscard]] inline std::string MeshKey(std::uint64_t id) {
  std::string k;
  AppendBigEndian64(&k, id);
  return k;
}

[[nodiscard]] inline bool ParseMeshKey(std::string_view key, std::uint64_t* id) {
  if (key.size() != 8) return false;
  *id = ReadBigEndian64(key);
  return true;
}

// Class names never contain '\0', so it separates the class from the id.
[[nodiscard]] inline std::string MemberPrefix(std::string_view class_name) {
  std::string k(class_name);
  k.push_back('\0');
  return k;
}

[[nodiscard]] inline std::string MemberKey(std::string_view class_name, std::uint64_t id) {
  std::string k = MemberPrefix(class_name);
  AppendBigEndian64(&k, id);
  return k;
}

[[nodiscard]] inline bool ParseMemberKey(std::string_view key, std::string* class_name, std::uint64_t* id) {
  if (key.size() < 10 || key[key.size() - 9] != '\0') return false;
  *class_name = std::string(key.substr(0, key.size() - 9));
  if (class_name->find('\0') != std::string::npos) return false;
  *id = ReadBigEndian64(key.substr(key.size() - 8));
  return true;
}

}  // namespace shapedb::storage
