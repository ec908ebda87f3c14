// Shared back end of the mesh readers: collects vertices and polygons, fan-triangulates,
// drops degenerate triangles and refuses meshes with nothing usable left.
#pragma once

#include <array>
#include <bit>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

#include "shapedb/mesh.h"

namespace shapedb::engine {

// True when triangle (a, b, c) has a repeated vertex or no area to machine precision.
[[nodiscard]] bool IsDegenerateTriangle(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c);

class MeshBuilder {
 public:
  // `source` names the input in error messages (usually the file path).
  explicit MeshBuilder(std::string_view source) : source_(source) {}

  void ReserveVertices(std::size_t n) { vertices_.reserve(3 * n); }
  void ReserveTriangles(std::size_t n) { triangles_.reserve(3 * n); }

  // Appends a vertex; the reader has already checked that the coordinates are finite.
  void AddVertex(double x, double y, double z) {
    vertices_.push_back(x);
    vertices_.push_back(y);
    vertices_.push_back(z);
  }
  [[nodiscard]] std::size_t vertex_count() const { return vertices_.size() / 3; }

  // Appends a polygon of 0-based indices already checked against the vertex range, as a fan
  // (v0, vi, vi+1); polygons with a repeated index are fanned too and their slivers dropped.
  void AddPolygon(std::span<const std::int32_t> indices);

  // Builds the mesh: drops degenerate triangles, fails if no vertex or no positive-area
  // triangle is left. The builder is empty afterwards.
  [[nodiscard]] Result<ImportedMesh> Finish(MeshFormat format);

 private:
  std::string source_;
  std::vector<double> vertices_;
  std::vector<std::int32_t> triangles_;
  std::uint64_t polygons_ = 0;
};

// Welds corners by exact position (with -0 treated as +0): STL repeats every corner, and
// the Assimp formats split vertices at normal and texture seams, which a shape does not have.
class VertexWelder {
 public:
  explicit VertexWelder(MeshBuilder* builder) : builder_(builder) {}
  std::int32_t Add(double x, double y, double z) {
    const Key key{Bits(x), Bits(y), Bits(z)};
    const auto [it, inserted] = index_.try_emplace(key, static_cast<std::int32_t>(builder_->vertex_count()));
    if (inserted) builder_->AddVertex(x, y, z);
    return it->second;
  }

 private:
  using Key = std::array<std::uint64_t, 3>;
  struct KeyHash {
    std::size_t operator()(const Key& k) const {
      std::uint64_t h = k[0] * 0x9E3779B97F4A7C15ull;
      h ^= k[1] + 0x632BE59BD9B4E019ull + (h << 6) + (h >> 2);
      h ^= k[2] + 0x85EBCA77C2B2AE63ull + (h << 6) + (h >> 2);
      return static_cast<std::size_t>(h);
    }
  };
  static std::uint64_t Bits(double v) { return std::bit_cast<std::uint64_t>(v == 0.0 ? 0.0 : v); }
  MeshBuilder* builder_;
  std::unordered_map<Key, std::int32_t, KeyHash> index_;
};

}  // namespace shapedb::engine
