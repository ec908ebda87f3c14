// Records of the describing pipeline: the descriptor configuration, sample points,
// descriptor matrices (raw, compressed, global), PCA bases and the PCA build state.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "engine/descriptors/pca.h"
#include "shapedb/descriptors.h"
#include "shapedb/status.h"

namespace shapedb::storage {

// What a descriptor record holds; the first byte of its key.
enum class DescriptorKind : std::uint8_t {
  kRawHsd = 0,   // uncompressed HSD (float16), per scale; SD is its l = 0 column
  kPcaSd = 1,    // PCA-compressed SD (float32), per scale
  kPcaHsd = 2,   // PCA-compressed HSD, per scale
  kPcaFsd = 3,   // PCA-compressed FSD, per scale (FSD itself is recomputed, never stored raw)
  kGhsd = 16,    // global HSD (float32), scale index 0
  kD2 = 17,      // D2 shape distribution
  kShells = 18,  // Shells histogram
};

[[nodiscard]] bool IsKnownKind(std::uint8_t kind);
[[nodiscard]] DescriptorKind PcaKind(DescriptorType type);
[[nodiscard]] const char* KindName(DescriptorKind kind);

// Key layout: kind, scale index, mesh id (big-endian): one prefix scan per (kind, scale)
// yields every mesh in id order.
[[nodiscard]] std::string DescriptorKey(DescriptorKind kind, std::uint8_t scale, std::uint64_t mesh);
[[nodiscard]] std::string DescriptorPrefix(DescriptorKind kind, std::uint8_t scale);
[[nodiscard]] bool ParseDescriptorKey(std::string_view key, std::uint8_t* kind, std::uint8_t* scale,
                                      std::uint64_t* mesh);

inline constexpr std::string_view kDescriptorConfigKey = "config/descriptors";
inline constexpr std::string_view kPcaStateKey = "pca/state";
[[nodiscard]] std::string PcaKey(DescriptorType type, std::uint8_t scale);

struct DescriptorConfig {
  DescriptorOptions options;  // points, scales, seed, sigma (the type switches are unused)
  std::string normalization = "unit-l2-hsd";
  double pca_fraction = 0.1;
};

struct SampleRecord {
  PointMatrix positions;
  PointMatrix normals;
  double mean_distance = 0;
  double radius = 0;
};

struct DescriptorBlock {
  DescriptorMatrix values;
  bool half = false;  // stored as float16
  std::uint64_t pca_generation = 0;
};

struct PcaRecord {
  std::uint64_t generation = 0;
  DescriptorType type = DescriptorType::kHsd;
  std::uint8_t scale_index = 0;
  engine::PcaModel model;
  std::uint64_t fitted_rows = 0;
  std::uint64_t fitted_meshes = 0;
};

struct PcaState {
  std::uint64_t generation = 0;
  bool complete = false;
  std::int64_t started_unix_ms = 0;
  std::int64_t completed_unix_ms = 0;
};

[[nodiscard]] std::string EncodeDescriptorConfig(const DescriptorConfig& c);
[[nodiscard]] Result<DescriptorConfig> DecodeDescriptorConfig(std::string_view bytes);
[[nodiscard]] std::string EncodeSamples(const SampleRecord& s);
[[nodiscard]] Result<SampleRecord> DecodeSamples(std::string_view bytes);
[[nodiscard]] std::string EncodeDescriptorBlock(const DescriptorBlock& b);
[[nodiscard]] Result<DescriptorBlock> DecodeDescriptorBlock(std::string_view bytes);
[[nodiscard]] std::string EncodePca(const PcaRecord& p);
[[nodiscard]] Result<PcaRecord> DecodePca(std::string_view bytes);
[[nodiscard]] std::string EncodePcaState(const PcaState& s);
[[nodiscard]] Result<PcaState> DecodePcaState(std::string_view bytes);

}  // namespace shapedb::storage
