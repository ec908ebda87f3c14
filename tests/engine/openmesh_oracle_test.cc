// OpenMesh as an independent oracle: files OpenMesh writes are read identically by our
// readers, and files our writers produce are read identically by OpenMesh. OpenMesh's
// half-edge meshes cannot hold non-manifold soups, which is why shapedb parses files itself;
// a closed manifold ellipsoid is common ground.
#include <OpenMesh/Core/IO/MeshIO.hh>
#include <OpenMesh/Core/Mesh/TriMesh_ArrayKernelT.hh>

#include <algorithm>

#include <gtest/gtest.h>

#include "engine/generator/primitives.h"
#include "tests/test_util.h"

namespace shapedb {
namespace {

using OMesh = OpenMesh::TriMesh_ArrayKernelT<>;

Mesh Ellipsoid() {
  engine::MeshAssembler a;
  a.AddEllipsoid(Eigen::Vector3d(0.1, -0.2, 0.3), Eigen::Vector3d(1.0, 0.6, 0.4), Eigen::Matrix3d::Identity(), 10, 16);
  return a.Build();
}

OMesh ToOpenMesh(const Mesh& m) {
  OMesh om;
  std::vector<OMesh::VertexHandle> vh;
  for (Eigen::Index i = 0; i < m.V.rows(); ++i) {
    vh.push_back(om.add_vertex(
        OMesh::Point(static_cast<float>(m.V(i, 0)), static_cast<float>(m.V(i, 1)), static_cast<float>(m.V(i, 2)))));
  }
  for (Eigen::Index f = 0; f < m.F.rows(); ++f) om.add_face(vh[m.F(f, 0)], vh[m.F(f, 1)], vh[m.F(f, 2)]);
  return om;
}

// Corner positions of every face in face order (OpenMesh keeps face order but may start a
// face at another corner, and its ASCII writers print 6 significant digits).
std::vector<std::vector<Eigen::Vector3d>> Faces(const Mesh& m) {
  std::vector<std::vector<Eigen::Vector3d>> out;
  for (Eigen::Index f = 0; f < m.F.rows(); ++f) {
    out.push_back({m.V.row(m.F(f, 0)), m.V.row(m.F(f, 1)), m.V.row(m.F(f, 2))});
  }
  return out;
}

std::vector<std::vector<Eigen::Vector3d>> Faces(const OMesh& om) {
  std::vector<std::vector<Eigen::Vector3d>> out;
  for (const auto fh : om.faces()) {
    std::vector<Eigen::Vector3d> t;
    for (const auto vh : om.fv_range(fh)) {
      const OMesh::Point p = om.point(vh);
      t.emplace_back(p[0], p[1], p[2]);
    }
    out.push_back(t);
  }
  return out;
}

void ExpectSameFaces(const std::vector<std::vector<Eigen::Vector3d>>& a,
                     const std::vector<std::vector<Eigen::Vector3d>>& b) {
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t f = 0; f < a.size(); ++f) {
    ASSERT_EQ(a[f].size(), 3u);
    ASSERT_EQ(b[f].size(), 3u);
    for (const Eigen::Vector3d& p : a[f]) {
      const bool found =
          std::any_of(b[f].begin(), b[f].end(), [&](const Eigen::Vector3d& q) { return (p - q).norm() < 1e-5; });
      ASSERT_TRUE(found) << "face " << f << " corner " << p.transpose();
    }
  }
}

struct Case {
  const char* file;
  bool binary;
};

class OpenMeshOracleTest : public ::testing::TestWithParam<Case> {};

TEST_P(OpenMeshOracleTest, OurReaderReadsWhatOpenMeshWrites) {
  const Mesh mesh = Ellipsoid();
  const OMesh om = ToOpenMesh(mesh);
  ASSERT_EQ(om.n_faces(), static_cast<std::size_t>(mesh.F.rows()));
  testing::TempDir dir;
  const std::string path = dir.File(GetParam().file);
  OpenMesh::IO::Options opt;
  if (GetParam().binary) opt += OpenMesh::IO::Options::Binary;
  ASSERT_TRUE(OpenMesh::IO::write_mesh(om, path, opt));
  Result<ImportedMesh> ours = ReadMeshFile(path);
  ASSERT_TRUE(ours.ok()) << ours.status().ToString();
  ExpectSameFaces(Faces(ours->mesh), Faces(om));
}

TEST_P(OpenMeshOracleTest, OpenMeshReadsWhatOurWriterWrites) {
  const Mesh mesh = Ellipsoid();
  testing::TempDir dir;
  const std::string path = dir.File(GetParam().file);
  const std::string ext = std::filesystem::path(path).extension().string();
  const MeshFormat format = ext == ".off"   ? MeshFormat::kOff
                            : ext == ".obj" ? MeshFormat::kObj
                            : ext == ".ply" ? (GetParam().binary ? MeshFormat::kPlyBinary : MeshFormat::kPlyAscii)
                                            : (GetParam().binary ? MeshFormat::kStlBinary : MeshFormat::kStlAscii);
  ASSERT_OK(WriteMeshFile(path, mesh, format));
  OMesh om;
  OpenMesh::IO::Options opt;
  if (GetParam().binary) opt += OpenMesh::IO::Options::Binary;
  ASSERT_TRUE(OpenMesh::IO::read_mesh(om, path, opt));
  ExpectSameFaces(Faces(om), Faces(mesh));
}

INSTANTIATE_TEST_SUITE_P(Formats, OpenMeshOracleTest,
                         ::testing::Values(Case{"e.off", false}, Case{"e.obj", false}, Case{"e.ply", false},
                                           Case{"e.ply", true}, Case{"e.stl", false}, Case{"e.stl", true}),
                         [](const auto& param_info) {
                           std::string n = param_info.param.file;
                           n = n.substr(2) + (param_info.param.binary ? "_binary" : "_ascii");
                           return n;
                         });

}  // namespace
}  // namespace shapedb
