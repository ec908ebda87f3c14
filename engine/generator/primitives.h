// Closed triangulated primitives appended to one growing mesh (parts may overlap).
#pragma once

#include <vector>

#include <Eigen/Geometry>

#include "shapedb/mesh.h"

namespace shapedb::engine {

class MeshAssembler {
 public:
  // A box of half-extents `half` centred at `center`, rotated by `rotation`.
  void AddBox(const Eigen::Vector3d& center, const Eigen::Vector3d& half,
              const Eigen::Matrix3d& rotation = Eigen::Matrix3d::Identity());
  // A frustum from p0 (radius r0) to p1 (radius r1); closed with caps unless open.
  // r0 == r1 gives a cylinder, a zero radius a cone.
  void AddFrustum(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1, double r0, double r1, int segments = 24,
                  bool caps = true);
  // An ellipsoid with semi-axes `radii` along the rotated x, y, z axes.
  void AddEllipsoid(const Eigen::Vector3d& center, const Eigen::Vector3d& radii,
                    const Eigen::Matrix3d& rotation = Eigen::Matrix3d::Identity(), int stacks = 12, int slices = 20);
  // A torus around `axis` through `center`: ring radius R, tube radius r.
  void AddTorus(const Eigen::Vector3d& center, const Eigen::Vector3d& axis, double R, double r, int ring_segments = 24,
                int tube_segments = 12);
  // An arc of a torus from angle a0 to a1 (radians) in the plane spanned by u and v.
  void AddTorusArc(const Eigen::Vector3d& center, const Eigen::Vector3d& u, const Eigen::Vector3d& v, double R,
                   double r, double a0, double a1, int ring_segments = 16, int tube_segments = 10);

  // Applies x -> scale * rotation * x + translation to everything added so far.
  void Transform(const Eigen::Matrix3d& rotation, double scale, const Eigen::Vector3d& translation);

  [[nodiscard]] Mesh Build() const;

 private:
  int AddVertex(const Eigen::Vector3d& p);
  void AddTriangle(int a, int b, int c) { tris_.push_back({a, b, c}); }
  void AddQuad(int a, int b, int c, int d) {
    AddTriangle(a, b, c);
    AddTriangle(a, c, d);
  }
  std::vector<Eigen::Vector3d> verts_;
  std::vector<Eigen::Vector3i> tris_;
};

// An orthonormal frame whose third column is `axis` normalized.
[[nodiscard]] Eigen::Matrix3d FrameAlong(const Eigen::Vector3d& axis);

}  // namespace shapedb::engine
