// Mesh simplification by quadric-error edge collapse (Garland and Heckbert, on OpenMesh's
// Decimater), plain or weighted by distinction (§8.1).
#pragma once

#include <cstddef>
#include <vector>

#include "engine/simplify/half_edge_mesh.h"
#include "shapedb/mesh.h"
#include "shapedb/status.h"

namespace shapedb::engine {

enum class QuadricWeighting : unsigned char {
  kNone,         // OpenMesh's ModQuadricT: geometric error only
  kDistinction,  // ModDistinctionQuadricT with the given vertex weights
};

struct SimplifyParams {
  // The result has at most this many faces: at least 4, and fewer than the mesh has.
  std::size_t target_faces = 0;
  QuadricWeighting weighting = QuadricWeighting::kNone;
  // kDistinction: #V weights D(v) > 0, one per vertex of the input (DistinctionWeights).
  std::vector<double> vertex_weights;
};

struct SimplifyStats {
  std::size_t input_faces = 0;
  std::size_t output_faces = 0;
  std::size_t output_vertices = 0;
  std::size_t split_vertices = 0;      // vertex copies that let non-manifold faces in
  std::size_t collapses = 0;           // edge collapses made
  bool relaxed_flip_guard = false;     // the 90-degree flip guard kept the mesh above the
                                       // target, so a second pass allowed 170 degrees
  bool unlocked_seams = false;         // the locked seams kept the mesh above the target, so
                                       // they were freed to collapse too (and may have torn)
  std::size_t dropped_components = 0;  // whole pieces removed where collapses could not reach the
  std::size_t dropped_faces = 0;       // budget (isolated triangles, tiny closed parts), least
                                       // area x weight first
  EdgeCounts edges_before;             // of the input welded by position
  EdgeCounts edges_after;              // of the output (welded by position)
  double seconds = 0;
};

struct SimplifiedMesh {
  Mesh mesh;
  // Per output vertex: the input vertex it is (collapses keep positions of the input).
  std::vector<int> source_vertex;
  SimplifyStats stats;
};

// Simplifies mesh (#V by 3 V, #F by 3 F; any soup) to at most params.target_faces faces. The
// vertices of non-manifold seams (those ToHalfEdgeMesh copied) do not move, so the seams come
// back whole and no edge is torn open, unless only moving them reaches the target (then
// stats.unlocked_seams). Whole pieces that still exceed it are dropped. The result has no
// degenerate or repeated faces. InvalidArgument for a target below 4 or not below
// the face count, or weights that are missing, of the wrong count, or not positive and finite.
[[nodiscard]] Result<SimplifiedMesh> SimplifyByQuadrics(const Mesh& mesh, const SimplifyParams& params);

// The share of vertices whose distinction is raised to the minimum (§8.1: "the lower 65%").
inline constexpr double kFlattenedFraction = 0.65;
// The floor of every weight, as a share of the largest distinction: a vertex whose distinction
// is near zero still keeps a quadric (5% of the maximum), so flat regions are not collapsed
// without regard to geometry.
inline constexpr double kWeightFloorFraction = 0.05;

// Weights from per-vertex distinction (#V): the lower kFlattenedFraction of vertices set to the
// minimum, then everything floored at kWeightFloorFraction x the maximum. All equal (1) when the
// distinction has no positive maximum.
[[nodiscard]] std::vector<double> DistinctionWeights(const std::vector<double>& vertex_distinction);

}  // namespace shapedb::engine
