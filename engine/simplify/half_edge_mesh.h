// Triangle soups as OpenMesh half-edge meshes, for the algorithms that need adjacency
// (simplification). A soup (the benchmark's models rarely are manifold) is welded by position,
// and every face OpenMesh would refuse gets copies of just enough of its vertices to be
// accepted, so that no face of an importable mesh is lost.
#pragma once

#include <OpenMesh/Core/Mesh/TriMesh_ArrayKernelT.hh>

#include <cstddef>
#include <vector>

#include "shapedb/mesh.h"

namespace shapedb::engine {

struct HalfEdgeTraits : public OpenMesh::DefaultTraits {
  using Point = OpenMesh::Vec3d;
  using Normal = OpenMesh::Vec3d;
  VertexAttributes(OpenMesh::Attributes::Status);
  EdgeAttributes(OpenMesh::Attributes::Status);
  HalfedgeAttributes(OpenMesh::Attributes::Status);
  FaceAttributes(OpenMesh::Attributes::Status | OpenMesh::Attributes::Normal);
};
using HalfEdgeMesh = OpenMesh::TriMesh_ArrayKernelT<HalfEdgeTraits>;

// Vertices with bit-identical positions merged: #V' by 3 positions, and for each input vertex
// its index among them (`remap`, #V). Faces are mapped, and those left with a repeated vertex
// are dropped, as are repeats of a face already kept (the same three vertices in any order).
[[nodiscard]] Mesh WeldByPosition(const Mesh& mesh, std::vector<int>* remap = nullptr);

// Edges of an indexed triangle mesh by the number of faces on them.
struct EdgeCounts {
  std::size_t edges = 0;
  std::size_t boundary = 0;     // on one face
  std::size_t nonmanifold = 0;  // on three or more faces
};
[[nodiscard]] EdgeCounts CountEdges(const Mesh& mesh);

struct HalfEdgeBuild {
  HalfEdgeMesh mesh;
  std::vector<int> source_vertex;  // per half-edge vertex: the input vertex it stands for
  std::size_t split_vertices = 0;  // copies made so that non-manifold faces could be added
  std::size_t dropped_faces = 0;   // degenerate or repeated faces of the welded soup
};

// The welded soup as a half-edge mesh. A face is added as it is if OpenMesh accepts it; else
// with a fresh copy of one of its vertices, then of two, then of all three (the first that is
// accepted), which splits the non-manifold edges and vertices it would have made.
[[nodiscard]] HalfEdgeBuild ToHalfEdgeMesh(const Mesh& mesh);

// The live (not deleted) faces of a half-edge mesh as a soup, vertices welded by position again
// (the copies made for non-manifold faces rejoin where they still coincide); `source_vertex`
// (optional) is mapped to the welded vertices (the first half-edge vertex of each position).
[[nodiscard]] Mesh FromHalfEdgeMesh(const HalfEdgeMesh& mesh, const std::vector<int>* source_vertex = nullptr,
                                    std::vector<int>* welded_source = nullptr);

}  // namespace shapedb::engine
