#include "engine/generator/primitives.h"

#include <cmath>
#include <numbers>

namespace shapedb::engine {

Eigen::Matrix3d FrameAlong(const Eigen::Vector3d& axis) {
  const Eigen::Vector3d w = axis.normalized();
  const Eigen::Vector3d helper = std::abs(w.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  const Eigen::Vector3d u = w.cross(helper).normalized();
  const Eigen::Vector3d v = w.cross(u);
  Eigen::Matrix3d f;
  f << u, v, w;
  return f;
}

int MeshAssembler::AddVertex(const Eigen::Vector3d& p) {
  verts_.push_back(p);
  return static_cast<int>(verts_.size()) - 1;
}

void MeshAssembler::AddBox(const Eigen::Vector3d& center, const Eigen::Vector3d& half,
                           const Eigen::Matrix3d& rotation) {
  int v[8];
  for (int i = 0; i < 8; ++i) {
    const Eigen::Vector3d corner((i & 1) ? half.x() : -half.x(), (i & 2) ? half.y() : -half.y(),
                                 (i & 4) ? half.z() : -half.z());
    v[i] = AddVertex(center + rotation * corner);
  }
  AddQuad(v[0], v[2], v[3], v[1]);  // -z
  AddQuad(v[4], v[5], v[7], v[6]);  // +z
  AddQuad(v[0], v[1], v[5], v[4]);  // -y
  AddQuad(v[2], v[6], v[7], v[3]);  // +y
  AddQuad(v[0], v[4], v[6], v[2]);  // -x
  AddQuad(v[1], v[3], v[7], v[5]);  // +x
}

void MeshAssembler::AddFrustum(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1, double r0, double r1, int segments,
                               bool caps) {
  const Eigen::Matrix3d f = FrameAlong(p1 - p0);
  // A zero radius is a cone's apex: one vertex, not a ring of coincident ones (which would
  // only make degenerate triangles).
  const auto ring = [&](const Eigen::Vector3d& c, double r) {
    const int first = static_cast<int>(verts_.size());
    if (r == 0) {
      AddVertex(c);
      return first;
    }
    for (int s = 0; s < segments; ++s) {
      const double a = 2 * std::numbers::pi * s / segments;
      AddVertex(c + r * (std::cos(a) * f.col(0) + std::sin(a) * f.col(1)));
    }
    return first;
  };
  const int b0 = ring(p0, r0), b1 = ring(p1, r1);
  const auto at = [&](int base, double r, int s) { return r == 0 ? base : base + (s % segments); };
  for (int s = 0; s < segments; ++s) {
    const int a0 = at(b0, r0, s), a1 = at(b0, r0, s + 1), c0 = at(b1, r1, s), c1 = at(b1, r1, s + 1);
    if (r0 != 0) AddTriangle(a0, a1, c1);
    if (r1 != 0) AddTriangle(a0, c1, c0);
  }
  if (!caps) return;
  if (r0 != 0) {
    const int c = AddVertex(p0);
    for (int s = 0; s < segments; ++s) AddTriangle(c, at(b0, r0, s + 1), at(b0, r0, s));
  }
  if (r1 != 0) {
    const int c = AddVertex(p1);
    for (int s = 0; s < segments; ++s) AddTriangle(c, at(b1, r1, s), at(b1, r1, s + 1));
  }
}

void MeshAssembler::AddEllipsoid(const Eigen::Vector3d& center, const Eigen::Vector3d& radii,
                                 const Eigen::Matrix3d& rotation, int stacks, int slices) {
  const int top = AddVertex(center + rotation * Eigen::Vector3d(0, 0, radii.z()));
  const int first = static_cast<int>(verts_.size());
  for (int i = 1; i < stacks; ++i) {
    const double theta = std::numbers::pi * i / stacks;
    for (int j = 0; j < slices; ++j) {
      const double phi = 2 * std::numbers::pi * j / slices;
      const Eigen::Vector3d unit(std::sin(theta) * std::cos(phi), std::sin(theta) * std::sin(phi), std::cos(theta));
      AddVertex(center + rotation * unit.cwiseProduct(radii));
    }
  }
  const int bottom = AddVertex(center + rotation * Eigen::Vector3d(0, 0, -radii.z()));
  const auto at = [&](int ring, int j) { return first + ring * slices + (j % slices); };
  for (int j = 0; j < slices; ++j) {
    AddTriangle(top, at(0, j), at(0, j + 1));
    AddTriangle(bottom, at(stacks - 2, j + 1), at(stacks - 2, j));
  }
  for (int i = 0; i + 1 < stacks - 1; ++i) {
    for (int j = 0; j < slices; ++j) AddQuad(at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1));
  }
}

void MeshAssembler::AddTorus(const Eigen::Vector3d& center, const Eigen::Vector3d& axis, double R, double r,
                             int ring_segments, int tube_segments) {
  const Eigen::Matrix3d f = FrameAlong(axis);
  const int first = static_cast<int>(verts_.size());
  for (int i = 0; i < ring_segments; ++i) {
    const double a = 2 * std::numbers::pi * i / ring_segments;
    const Eigen::Vector3d dir = std::cos(a) * f.col(0) + std::sin(a) * f.col(1);
    for (int j = 0; j < tube_segments; ++j) {
      const double b = 2 * std::numbers::pi * j / tube_segments;
      AddVertex(center + (R + r * std::cos(b)) * dir + r * std::sin(b) * f.col(2));
    }
  }
  const auto at = [&](int i, int j) { return first + (i % ring_segments) * tube_segments + (j % tube_segments); };
  for (int i = 0; i < ring_segments; ++i) {
    for (int j = 0; j < tube_segments; ++j) AddQuad(at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1));
  }
}

void MeshAssembler::AddTorusArc(const Eigen::Vector3d& center, const Eigen::Vector3d& u, const Eigen::Vector3d& v,
                                double R, double r, double a0, double a1, int ring_segments, int tube_segments) {
  const Eigen::Vector3d w = u.cross(v).normalized();
  const int first = static_cast<int>(verts_.size());
  for (int i = 0; i <= ring_segments; ++i) {
    const double a = a0 + (a1 - a0) * i / ring_segments;
    const Eigen::Vector3d dir = std::cos(a) * u + std::sin(a) * v;
    for (int j = 0; j < tube_segments; ++j) {
      const double b = 2 * std::numbers::pi * j / tube_segments;
      AddVertex(center + (R + r * std::cos(b)) * dir + r * std::sin(b) * w);
    }
  }
  const auto at = [&](int i, int j) { return first + i * tube_segments + (j % tube_segments); };
  for (int i = 0; i < ring_segments; ++i) {
    for (int j = 0; j < tube_segments; ++j) AddQuad(at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1));
  }
}

void MeshAssembler::Transform(const Eigen::Matrix3d& rotation, double scale, const Eigen::Vector3d& translation) {
  for (Eigen::Vector3d& p : verts_) p = scale * (rotation * p) + translation;
}

Mesh MeshAssembler::Build() const {
  Mesh m;
  m.V.resize(static_cast<Eigen::Index>(verts_.size()), 3);
  for (std::size_t i = 0; i < verts_.size(); ++i) m.V.row(static_cast<Eigen::Index>(i)) = verts_[i];
  m.F.resize(static_cast<Eigen::Index>(tris_.size()), 3);
  for (std::size_t i = 0; i < tris_.size(); ++i) m.F.row(static_cast<Eigen::Index>(i)) = tris_[i];
  return m;
}

}  // namespace shapedb::engine
