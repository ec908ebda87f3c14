// Shared back end of the mesh readers: collects vertices and polygons, fan-triangulates,
// drops degenerate triangles and refuses meshes with nothing usable left.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <string_view>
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

}  // namespace shapedb::engine
