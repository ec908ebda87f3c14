// The decimation module of distinction-weighted simplification (§8.1): Garland and Heckbert's
// plane quadrics, with each vertex's quadric scaled by its distinction D(v).
//
// For the collapse of v0 into v1 (OpenMesh collapses half-edges: v1 keeps its position p1) the
// error is E = D(v0) Q(v0)(p1) + D(v1) Q(v1)(p1). Afterwards v1 carries Q(v0) + Q(v1) and
// max(D(v0), D(v1)), so that a distinctive region keeps its weight instead of averaging it away
// with its neighbours. With D = 1 everywhere this is OpenMesh's ModQuadricT exactly (same
// area-weighted quadrics, same priorities), which the tests use as the oracle.
#pragma once

// QuadricT.hh needs vector_traits declared before it.
// clang-format off
#include <OpenMesh/Core/Utils/vector_cast.hh>
#include <OpenMesh/Core/Utils/vector_traits.hh>
#include <OpenMesh/Core/Geometry/QuadricT.hh>
#include <OpenMesh/Tools/Decimater/ModBaseT.hh>
// clang-format on

#include <algorithm>
#include <cfloat>

namespace shapedb::engine {

template <class MeshT>
class ModDistinctionQuadricT : public OpenMesh::Decimater::ModBaseT<MeshT> {
 public:
  DECIMATING_MODULE(ModDistinctionQuadricT, MeshT, DistinctionQuadric);

  using Quadric = OpenMesh::Geometry::QuadricT<double>;

  // weight: a vertex property of the mesh holding D(v) > 0, set before initialize().
  ModDistinctionQuadricT(MeshT& mesh) : Base(mesh, /*is_binary=*/false) { mesh.add_property(quadrics_); }
  ~ModDistinctionQuadricT() override { Base::mesh().remove_property(quadrics_); }
  ModDistinctionQuadricT(const ModDistinctionQuadricT&) = delete;
  ModDistinctionQuadricT& operator=(const ModDistinctionQuadricT&) = delete;

  void set_weights(OpenMesh::VPropHandleT<double> weight) { weight_ = weight; }

  // Each face's plane quadric, times its area, added to its three vertices (as ModQuadricT).
  void initialize() override {
    MeshT& m = Base::mesh();
    for (const auto v : m.vertices()) m.property(quadrics_, v).clear();
    for (const auto f : m.faces()) {
      auto fv = m.fv_iter(f);
      const auto h0 = *fv;
      const auto h1 = *++fv;
      const auto h2 = *++fv;
      const OpenMesh::Vec3d p0 = OpenMesh::vector_cast<OpenMesh::Vec3d>(m.point(h0));
      const OpenMesh::Vec3d p1 = OpenMesh::vector_cast<OpenMesh::Vec3d>(m.point(h1));
      const OpenMesh::Vec3d p2 = OpenMesh::vector_cast<OpenMesh::Vec3d>(m.point(h2));
      OpenMesh::Vec3d n = (p1 - p0) % (p2 - p0);
      double area = n.norm();
      if (area > FLT_MIN) {
        n /= area;
        area *= 0.5;
      }
      Quadric q(n[0], n[1], n[2], -(p0 | n));
      q *= area;
      m.property(quadrics_, h0) += q;
      m.property(quadrics_, h1) += q;
      m.property(quadrics_, h2) += q;
    }
  }

  float collapse_priority(const typename Base::CollapseInfo& ci) override {
    return static_cast<float>(WeightedError(ci.v0, ci.v1, ci.p1));
  }

  void postprocess_collapse(const typename Base::CollapseInfo& ci) override {
    MeshT& m = Base::mesh();
    m.property(quadrics_, ci.v1) += m.property(quadrics_, ci.v0);
    double& d1 = m.property(weight_, ci.v1);
    d1 = std::max(d1, m.property(weight_, ci.v0));
  }

  // D(v0) Q(v0)(p) + D(v1) Q(v1)(p).
  [[nodiscard]] double WeightedError(typename MeshT::VertexHandle v0, typename MeshT::VertexHandle v1,
                                     const typename MeshT::Point& p) {
    const MeshT& m = Base::mesh();
    const OpenMesh::Vec3d x = OpenMesh::vector_cast<OpenMesh::Vec3d>(p);
    return m.property(weight_, v0) * m.property(quadrics_, v0)(x) +
           m.property(weight_, v1) * m.property(quadrics_, v1)(x);
  }
  [[nodiscard]] const Quadric& quadric(typename MeshT::VertexHandle v) { return Base::mesh().property(quadrics_, v); }

 private:
  OpenMesh::VPropHandleT<Quadric> quadrics_;
  OpenMesh::VPropHandleT<double> weight_;
};

}  // namespace shapedb::engine
