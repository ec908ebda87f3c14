// Simplification (engine/simplify): soups as half-edge meshes, the weighted quadric error
// against the formula, OpenMesh's ModQuadricT as the oracle of uniform weights, the effect of
// distinction weighting, and the validity of every result.
#include <OpenMesh/Tools/Decimater/DecimaterT.hh>

#include <algorithm>
#include <array>
#include <cmath>
#include <set>

#include <gtest/gtest.h>

#include "engine/generator/primitives.h"
#include "engine/mesh/mesh_builder.h"
#include "engine/simplify/distinction_quadric.h"
#include "engine/simplify/half_edge_mesh.h"
#include "engine/simplify/simplify.h"
#include "shapedb/generator.h"
#include "tests/test_util.h"

namespace shapedb::engine {
namespace {

Mesh Ellipsoid(int stacks = 24, int slices = 36) {
  MeshAssembler a;
  a.AddEllipsoid(Eigen::Vector3d::Zero(), Eigen::Vector3d(1.0, 0.8, 0.9), Eigen::Matrix3d::Identity(), stacks, slices);
  return a.Build();
}

// A unit sphere with bumps everywhere (the same detail in every region).
Mesh BumpySphere() {
  Mesh m = Ellipsoid(48, 72);
  for (Eigen::Index i = 0; i < m.V.rows(); ++i) {
    const Eigen::Vector3d p = m.V.row(i).normalized();
    const double bump = 0.04 * std::sin(9 * p.x()) * std::sin(9 * p.y()) * std::sin(9 * p.z() + 0.5);
    m.V.row(i) = (1.0 + bump) * p.transpose();
  }
  return m;
}

Mesh Soup(const std::vector<Eigen::Vector3d>& v, const std::vector<std::array<int, 3>>& f) {
  Mesh m;
  m.V.resize(static_cast<Eigen::Index>(v.size()), 3);
  for (std::size_t i = 0; i < v.size(); ++i) m.V.row(static_cast<Eigen::Index>(i)) = v[i].transpose();
  m.F.resize(static_cast<Eigen::Index>(f.size()), 3);
  for (std::size_t i = 0; i < f.size(); ++i) m.F.row(static_cast<Eigen::Index>(i)) << f[i][0], f[i][1], f[i][2];
  return m;
}

std::set<std::array<int, 3>> FaceSet(const Mesh& m) {
  std::set<std::array<int, 3>> s;
  for (Eigen::Index f = 0; f < m.F.rows(); ++f) {
    std::array<int, 3> t = {m.F(f, 0), m.F(f, 1), m.F(f, 2)};
    std::sort(t.begin(), t.end());
    s.insert(t);
  }
  return s;
}

// No degenerate face, no face twice, every index in range.
void ExpectValid(const Mesh& m) {
  ASSERT_GT(m.F.rows(), 0);
  EXPECT_EQ(FaceSet(m).size(), static_cast<std::size_t>(m.F.rows())) << "a face is repeated";
  for (Eigen::Index f = 0; f < m.F.rows(); ++f) {
    for (int k = 0; k < 3; ++k) ASSERT_TRUE(m.F(f, k) >= 0 && m.F(f, k) < m.V.rows());
    EXPECT_FALSE(IsDegenerateTriangle(m.V.row(m.F(f, 0)).transpose(), m.V.row(m.F(f, 1)).transpose(),
                                      m.V.row(m.F(f, 2)).transpose()))
        << "face " << f << " is degenerate";
  }
}

TEST(WeldTest, MergesEqualPositionsAndDropsDegenerateAndRepeatedFaces) {
  // Two triangles of a square given with separate corners, one repeated reversed, one
  // degenerate after welding.
  const Mesh m = Soup({{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 0, 0}, {1, 1, 0}, {0, 1, 0}, {1, 0, 0}},
                      {{0, 1, 2}, {3, 4, 5}, {2, 1, 0}, {1, 6, 2}});
  std::vector<int> remap;
  const Mesh w = WeldByPosition(m, &remap);
  EXPECT_EQ(w.V.rows(), 4);
  EXPECT_EQ(w.F.rows(), 2);
  EXPECT_EQ(remap[3], remap[0]);
  EXPECT_EQ(remap[6], remap[1]);
  const EdgeCounts e = CountEdges(w);
  EXPECT_EQ(e.edges, 5u);
  EXPECT_EQ(e.boundary, 4u);
  EXPECT_EQ(e.nonmanifold, 0u);
}

TEST(HalfEdgeMeshTest, EveryFaceOfANonManifoldSoupGetsIn) {
  // Three faces on the edge 0-1 (a fin) and two fans that meet only at vertex 5 (a bow tie).
  const Mesh m = Soup({{0, 0, 0},
                       {1, 0, 0},
                       {0.5, 1, 0},
                       {0.5, -1, 0},
                       {0.5, 0, 1},
                       {3, 0, 0},
                       {4, 1, 0},
                       {4, -1, 0},
                       {2, 1, 0},
                       {2, -1, 0}},
                      {{0, 1, 2}, {1, 0, 3}, {0, 1, 4}, {5, 6, 7}, {5, 8, 9}});
  EXPECT_EQ(CountEdges(m).nonmanifold, 1u);
  const HalfEdgeBuild b = ToHalfEdgeMesh(m);
  EXPECT_EQ(b.mesh.n_faces(), 5u);
  EXPECT_GE(b.split_vertices, 1u);
  ASSERT_EQ(b.source_vertex.size(), b.mesh.n_vertices());
  for (const auto v : b.mesh.vertices()) {
    const int s = b.source_vertex[static_cast<std::size_t>(v.idx())];
    ASSERT_GE(s, 0);
    const auto& p = b.mesh.point(v);
    EXPECT_EQ(Eigen::Vector3d(p[0], p[1], p[2]), m.V.row(s).transpose()) << "a copy stands where its vertex is";
  }
  // Back as a soup, the copies rejoin: the same faces on the same vertices.
  const Mesh back = FromHalfEdgeMesh(b.mesh);
  EXPECT_EQ(back.V.rows(), m.V.rows());
  EXPECT_EQ(back.F.rows(), m.F.rows());
  EXPECT_EQ(CountEdges(back).nonmanifold, 1u);
}

TEST(DistinctionQuadricTest, CollapseErrorIsTheWeightedSumOfTheTwoQuadrics) {
  const Mesh tet =
      Soup({{0, 0, 0}, {1.2, 0.1, 0}, {0.2, 0.9, 0.1}, {0.3, 0.2, 1.1}}, {{0, 2, 1}, {0, 1, 3}, {1, 2, 3}, {0, 3, 2}});
  HalfEdgeBuild b = ToHalfEdgeMesh(tet);
  HalfEdgeMesh& om = b.mesh;
  ASSERT_EQ(om.n_faces(), 4u);
  const std::array<double, 4> weight = {2.0, 3.0, 0.5, 1.0};
  OpenMesh::VPropHandleT<double> w;
  om.add_property(w);
  for (const auto v : om.vertices()) om.property(w, v) = weight[static_cast<std::size_t>(b.source_vertex[v.idx()])];
  OpenMesh::Decimater::DecimaterT<HalfEdgeMesh> decimater(om);
  ModDistinctionQuadricT<HalfEdgeMesh>::Handle h;
  decimater.add(h);
  decimater.module(h).set_weights(w);
  ASSERT_TRUE(decimater.initialize());
  // The quadric of vertex v by hand: sum over its faces of area x (n, d)(n, d)^T.
  const auto quadric = [&](int v) {
    Eigen::Matrix4d q = Eigen::Matrix4d::Zero();
    for (Eigen::Index f = 0; f < tet.F.rows(); ++f) {
      if (tet.F(f, 0) != v && tet.F(f, 1) != v && tet.F(f, 2) != v) continue;
      const Eigen::Vector3d a = tet.V.row(tet.F(f, 0)), bb = tet.V.row(tet.F(f, 1)), c = tet.V.row(tet.F(f, 2));
      const Eigen::Vector3d cross = (bb - a).cross(c - a);
      const Eigen::Vector3d n = cross.normalized();
      const Eigen::Vector4d plane(n.x(), n.y(), n.z(), -n.dot(a));
      q += 0.5 * cross.norm() * plane * plane.transpose();
    }
    return q;
  };
  const auto error = [](const Eigen::Matrix4d& q, const Eigen::Vector3d& p) {
    const Eigen::Vector4d x(p.x(), p.y(), p.z(), 1.0);
    return x.dot(q * x);
  };
  for (const auto heh : om.halfedges()) {
    OpenMesh::Decimater::CollapseInfoT<HalfEdgeMesh> ci(om, heh);
    const int s0 = b.source_vertex[ci.v0.idx()], s1 = b.source_vertex[ci.v1.idx()];
    const Eigen::Vector3d p1 = tet.V.row(s1).transpose();
    const double expected = weight[static_cast<std::size_t>(s0)] * error(quadric(s0), p1) +
                            weight[static_cast<std::size_t>(s1)] * error(quadric(s1), p1);
    EXPECT_NEAR(decimater.module(h).WeightedError(ci.v0, ci.v1, ci.p1), expected, 1e-12 * (1 + expected));
    EXPECT_FLOAT_EQ(decimater.module(h).collapse_priority(ci), static_cast<float>(expected));
  }
  // After a collapse v1 carries both quadrics and the larger weight.
  const auto heh = *om.halfedges().begin();
  OpenMesh::Decimater::CollapseInfoT<HalfEdgeMesh> ci(om, heh);
  const int s0 = b.source_vertex[ci.v0.idx()], s1 = b.source_vertex[ci.v1.idx()];
  decimater.module(h).postprocess_collapse(ci);
  EXPECT_EQ(om.property(w, ci.v1),
            std::max(weight[static_cast<std::size_t>(s0)], weight[static_cast<std::size_t>(s1)]));
  const Eigen::Vector3d x(0.3, -0.2, 0.7);
  EXPECT_NEAR(decimater.module(h).quadric(ci.v1)(OpenMesh::Vec3d(x.x(), x.y(), x.z())),
              error(quadric(s0) + quadric(s1), x), 1e-12);
}

TEST(SimplifyTest, UniformWeightsCollapseExactlyAsModQuadric) {
  const Mesh m = BumpySphere();
  SimplifyParams plain{.target_faces = 400, .weighting = QuadricWeighting::kNone};
  SimplifyParams uniform{.target_faces = 400,
                         .weighting = QuadricWeighting::kDistinction,
                         .vertex_weights = std::vector<double>(static_cast<std::size_t>(m.V.rows()), 1.0)};
  const SimplifiedMesh a = SimplifyByQuadrics(m, plain).value();
  const SimplifiedMesh b = SimplifyByQuadrics(m, uniform).value();
  EXPECT_EQ(a.mesh.V, b.mesh.V);
  EXPECT_EQ(a.mesh.F, b.mesh.F);
  EXPECT_EQ(a.stats.collapses, b.stats.collapses);
}

TEST(SimplifyTest, DistinctionWeightingKeepsMoreOfTheDistinctiveRegion) {
  const Mesh m = BumpySphere();
  // One distinctive region, the cap z > 0.6 (under a third of the vertices); nothing elsewhere.
  std::vector<double> distinction(static_cast<std::size_t>(m.V.rows()));
  std::size_t cap = 0;
  for (Eigen::Index i = 0; i < m.V.rows(); ++i) {
    distinction[static_cast<std::size_t>(i)] = m.V(i, 2) > 0.6 ? 1.0 : 0.0;
    cap += m.V(i, 2) > 0.6;
  }
  ASSERT_LT(cap, static_cast<std::size_t>(0.35 * static_cast<double>(m.V.rows())));
  const std::size_t target = static_cast<std::size_t>(m.F.rows()) / 10;
  const auto cap_vertices = [](const Mesh& s) {
    int n = 0;
    for (Eigen::Index i = 0; i < s.V.rows(); ++i) n += s.V(i, 2) > 0.6;
    return n;
  };
  const SimplifiedMesh plain = SimplifyByQuadrics(m, {.target_faces = target}).value();
  const SimplifiedMesh weighted = SimplifyByQuadrics(m, {.target_faces = target,
                                                         .weighting = QuadricWeighting::kDistinction,
                                                         .vertex_weights = DistinctionWeights(distinction)})
                                      .value();
  EXPECT_LE(static_cast<std::size_t>(plain.mesh.F.rows()), target);
  EXPECT_LE(static_cast<std::size_t>(weighted.mesh.F.rows()), target);
  const int kept_plain = cap_vertices(plain.mesh), kept_weighted = cap_vertices(weighted.mesh);
  EXPECT_GT(kept_weighted, 2 * kept_plain) << "plain " << kept_plain << ", weighted " << kept_weighted;
}

TEST(SimplifyTest, AClosedManifoldStaysClosedAndManifold) {
  const Mesh m = BumpySphere();
  ASSERT_EQ(CountEdges(m).boundary, 0u);
  for (const std::size_t target : {std::size_t{4000}, std::size_t{500}, std::size_t{40}}) {
    const SimplifiedMesh s = SimplifyByQuadrics(m, {.target_faces = target}).value();
    ExpectValid(s.mesh);
    EXPECT_LE(static_cast<std::size_t>(s.mesh.F.rows()), target);
    EXPECT_GE(static_cast<std::size_t>(s.mesh.F.rows()), target - 2) << "a closed sphere can reach the target";
    EXPECT_EQ(s.stats.edges_after.boundary, 0u);
    EXPECT_EQ(s.stats.edges_after.nonmanifold, 0u);
    EXPECT_EQ(s.stats.dropped_components, 0u);
  }
}

TEST(SimplifyTest, ASoupIsSimplifiedWithoutMakingItWorse) {
  // An ellipsoid, a fin on one of its edges, duplicate corners, and 30 isolated triangles far
  // away that no collapse can shrink.
  Mesh m = Ellipsoid();
  std::vector<Eigen::Vector3d> v;
  std::vector<std::array<int, 3>> f;
  for (Eigen::Index i = 0; i < m.V.rows(); ++i) v.push_back(m.V.row(i).transpose());
  for (Eigen::Index i = 0; i < m.F.rows(); ++i) f.push_back({m.F(i, 0), m.F(i, 1), m.F(i, 2)});
  const int a = m.F(0, 0), b = m.F(0, 1);
  v.push_back(Eigen::Vector3d(0, 0, 3));
  f.push_back({a, b, static_cast<int>(v.size()) - 1});
  for (int t = 0; t < 30; ++t) {
    const int base = static_cast<int>(v.size());
    const Eigen::Vector3d o(5.0 + t, 0, 0);
    v.push_back(o);
    v.push_back(o + Eigen::Vector3d(0.1, 0, 0));
    v.push_back(o + Eigen::Vector3d(0, 0.1, 0));
    f.push_back({base, base + 1, base + 2});
  }
  const Mesh soup = Soup(v, f);
  const EdgeCounts before = CountEdges(soup);
  ASSERT_EQ(before.nonmanifold, 1u);
  for (const std::size_t target : {std::size_t{600}, std::size_t{60}, std::size_t{20}}) {
    const SimplifiedMesh s = SimplifyByQuadrics(soup, {.target_faces = target}).value();
    ExpectValid(s.mesh);
    EXPECT_LE(static_cast<std::size_t>(s.mesh.F.rows()), target);
    EXPECT_LE(s.stats.edges_after.nonmanifold, before.nonmanifold);
    EXPECT_LE(s.stats.edges_after.boundary, before.boundary);
    if (target < 30) {
      EXPECT_GT(s.stats.dropped_components, 0u) << "the isolated triangles alone exceed the target";
    }
    for (std::size_t i = 0; i < s.source_vertex.size(); ++i) {
      EXPECT_EQ(s.mesh.V.row(static_cast<Eigen::Index>(i)), soup.V.row(s.source_vertex[i]));
    }
  }
}

TEST(SimplifyTest, TheBudgetComesFirstWhereTheGuardsStopCollapses) {
  // A procedural mug: body and handle meet on non-manifold seams, and at a quarter of its faces
  // the 90-degree flip guard stops every collapse left.
  const Mesh m = GenerateShape("mug", 3).value();
  const std::size_t target = static_cast<std::size_t>(m.F.rows()) / 4;
  const SimplifiedMesh s = SimplifyByQuadrics(m, {.target_faces = target}).value();
  EXPECT_TRUE(s.stats.relaxed_flip_guard);
  EXPECT_LE(static_cast<std::size_t>(s.mesh.F.rows()), target);
  ExpectValid(s.mesh);
  EXPECT_LE(s.stats.edges_after.nonmanifold, s.stats.edges_before.nonmanifold);
}

TEST(SimplifyTest, IsDeterministic) {
  const Mesh m = BumpySphere();
  std::vector<double> d(static_cast<std::size_t>(m.V.rows()));
  for (std::size_t i = 0; i < d.size(); ++i) d[i] = std::abs(m.V(static_cast<Eigen::Index>(i), 0));
  const SimplifyParams p{
      .target_faces = 300, .weighting = QuadricWeighting::kDistinction, .vertex_weights = DistinctionWeights(d)};
  const SimplifiedMesh a = SimplifyByQuadrics(m, p).value();
  const SimplifiedMesh b = SimplifyByQuadrics(m, p).value();
  EXPECT_EQ(a.mesh.V, b.mesh.V);
  EXPECT_EQ(a.mesh.F, b.mesh.F);
}

TEST(SimplifyTest, BadArgumentsAreClearErrors) {
  const Mesh m = Ellipsoid(8, 10);
  const auto faces = static_cast<std::size_t>(m.F.rows());
  Status s = SimplifyByQuadrics(m, {.target_faces = 3}).status();
  EXPECT_TRUE(s.IsInvalidArgument());
  EXPECT_NE(s.message().find("at least 4"), std::string::npos) << s.ToString();
  s = SimplifyByQuadrics(m, {.target_faces = faces}).status();
  EXPECT_TRUE(s.IsInvalidArgument());
  EXPECT_NE(s.message().find("not below the mesh's " + std::to_string(faces)), std::string::npos) << s.ToString();
  s = SimplifyByQuadrics(m, {.target_faces = 20, .weighting = QuadricWeighting::kDistinction}).status();
  EXPECT_TRUE(s.IsInvalidArgument());
  EXPECT_NE(s.message().find("one weight per vertex"), std::string::npos) << s.ToString();
  std::vector<double> w(static_cast<std::size_t>(m.V.rows()), 1.0);
  w[3] = -1;
  s = SimplifyByQuadrics(m, {.target_faces = 20, .weighting = QuadricWeighting::kDistinction, .vertex_weights = w})
          .status();
  EXPECT_TRUE(s.IsInvalidArgument());
  EXPECT_NE(s.message().find("vertex weight 3"), std::string::npos) << s.ToString();
}

TEST(DistinctionWeightsTest, FlattensTheLowerSixtyFivePercentAndFloorsAtFivePercentOfTheMaximum) {
  std::vector<double> d;
  for (int i = 0; i < 20; ++i) d.push_back(i);
  const std::vector<double> w = DistinctionWeights(d);
  ASSERT_EQ(w.size(), d.size());
  // The lowest 13 (65% of 20) take the minimum, 0, raised to the floor 0.05 x 19.
  for (int i = 0; i < 13; ++i) EXPECT_DOUBLE_EQ(w[static_cast<std::size_t>(i)], 0.05 * 19) << i;
  for (int i = 13; i < 20; ++i) EXPECT_DOUBLE_EQ(w[static_cast<std::size_t>(i)], i) << i;
  // Without any positive distinction every weight is 1.
  EXPECT_EQ(DistinctionWeights(std::vector<double>(5, 0.0)), std::vector<double>(5, 1.0));
}

}  // namespace
}  // namespace shapedb::engine
