// Round trips through every format and the features of each reader.
#include <bit>
#include <cmath>
#include <cstring>
#include <map>

#include <gtest/gtest.h>
#include <Eigen/Geometry>

#include "engine/mesh/readers.h"
#include "tests/test_util.h"

namespace shapedb {
namespace {

using testing::TempDir;
using testing::UnitCube;
using testing::WriteFile;

double Area(const Mesh& m) {
  double a = 0;
  for (Eigen::Index f = 0; f < m.F.rows(); ++f) {
    const Eigen::Vector3d p = m.V.row(m.F(f, 0)), q = m.V.row(m.F(f, 1)), r = m.V.row(m.F(f, 2));
    a += 0.5 * (q - p).cross(r - p).norm();
  }
  return a;
}

// Triangles as sorted triples of corner positions, so meshes with renumbered vertices compare.
std::multiset<std::vector<double>> TriangleSet(const Mesh& m, bool round_to_float) {
  std::multiset<std::vector<double>> out;
  for (Eigen::Index f = 0; f < m.F.rows(); ++f) {
    std::vector<std::vector<double>> corners;
    for (int k = 0; k < 3; ++k) {
      std::vector<double> c;
      for (int a = 0; a < 3; ++a) {
        const double v = m.V(m.F(f, k), a);
        c.push_back(round_to_float ? static_cast<double>(static_cast<float>(v)) : v);
      }
      corners.push_back(c);
    }
    // Rotate so the smallest corner is first: keeps orientation, ignores starting vertex.
    const auto first = std::min_element(corners.begin(), corners.end());
    std::rotate(corners.begin(), first, corners.end());
    std::vector<double> flat;
    for (const auto& c : corners) flat.insert(flat.end(), c.begin(), c.end());
    out.insert(flat);
  }
  return out;
}

Mesh Procedural() { return GenerateShape("airplane", 7).value(); }

struct FormatCase {
  const char* ext;
  MeshFormat format;
  bool exact_indices;  // STL welds vertices, so only the triangle set survives
  bool float_precision;
};

class RoundTripTest : public ::testing::TestWithParam<FormatCase> {};

TEST_P(RoundTripTest, WriteThenReadGivesTheSameMesh) {
  const FormatCase& c = GetParam();
  TempDir dir;
  for (const Mesh& original : {UnitCube(), Procedural()}) {
    const std::string path = dir.File(std::string("mesh") + c.ext);
    ASSERT_OK(WriteMeshFile(path, original, c.format));
    Result<ImportedMesh> back = ReadMeshFile(path);
    ASSERT_TRUE(back.ok()) << back.status().ToString();
    EXPECT_EQ(back->info.format, c.format);
    EXPECT_EQ(back->info.dropped_degenerate, 0u);
    EXPECT_EQ(back->mesh.F.rows(), original.F.rows());
    if (c.exact_indices) {
      EXPECT_EQ(back->mesh.V, original.V);
      EXPECT_EQ(back->mesh.F, original.F);
    }
    EXPECT_EQ(TriangleSet(back->mesh, c.float_precision), TriangleSet(original, c.float_precision));
  }
}

INSTANTIATE_TEST_SUITE_P(AllFormats, RoundTripTest,
                         ::testing::Values(FormatCase{".off", MeshFormat::kOff, true, false},
                                           FormatCase{".obj", MeshFormat::kObj, true, false},
                                           FormatCase{".ply", MeshFormat::kPlyAscii, true, false},
                                           FormatCase{".ply", MeshFormat::kPlyBinary, true, false},
                                           FormatCase{".stl", MeshFormat::kStlAscii, false, false},
                                           FormatCase{".stl", MeshFormat::kStlBinary, false, true}),
                         [](const auto& param_info) {
                           std::string n = MeshFormatName(param_info.param.format);
                           std::replace(n.begin(), n.end(), '-', '_');
                           return n;
                         });

TEST(OffReaderTest, FanTriangulatesPolygonsAndPreservesArea) {
  // A planar regular hexagon of side 1 and a unit square, as polygons.
  std::string off = "OFF\n10 2 0\n";
  for (int i = 0; i < 6; ++i) {
    off += std::to_string(std::cos(i * M_PI / 3)) + " " + std::to_string(std::sin(i * M_PI / 3)) + " 0\n";
  }
  off += "5 0 0\n6 0 0\n6 1 0\n5 1 0\n";
  off += "6 0 1 2 3 4 5\n4 6 7 8 9\n";
  Result<ImportedMesh> m = ParseMesh(off, "hex.off", MeshFormat::kOff);
  ASSERT_TRUE(m.ok()) << m.status().ToString();
  EXPECT_EQ(m->info.polygons, 2u);
  EXPECT_EQ(m->mesh.F.rows(), 4 + 2);
  EXPECT_NEAR(Area(m->mesh), 3 * std::sqrt(3.0) / 2 + 1.0, 1e-5);
}

TEST(OffReaderTest, AcceptsCountsOnTheHeaderLineCommentsAndColours) {
  const std::string off =
      "# leading comment\nCOFF 4 2 0 # counts here\n"
      "0 0 0 255 0 0 255\n1 0 0 0 255 0 255\n0 1 0 0 0 255 255\n0 0 1 1 1 1 1\n"
      "3 0 1 2 0.5 0.5 0.5\n3 0 1 3\n";
  Result<ImportedMesh> m = ParseMesh(off, "c.off", MeshFormat::kOff);
  ASSERT_TRUE(m.ok()) << m.status().ToString();
  EXPECT_EQ(m->mesh.V.rows(), 4);
  EXPECT_EQ(m->mesh.F.rows(), 2);
}

TEST(OffReaderTest, DropsAndCountsDegenerateTriangles) {
  const std::string off =
      "OFF\n5 4 0\n0 0 0\n1 0 0\n0 1 0\n2 0 0\n0 0 0\n"
      "3 0 1 2\n3 0 0 1\n3 0 1 3\n3 0 4 1\n";  // repeated index, collinear, coincident corners
  Result<ImportedMesh> m = ParseMesh(off, "d.off", MeshFormat::kOff);
  ASSERT_TRUE(m.ok()) << m.status().ToString();
  EXPECT_EQ(m->mesh.F.rows(), 1);
  EXPECT_EQ(m->info.dropped_degenerate, 3u);
  EXPECT_NEAR(Area(m->mesh), 0.5, 1e-15);
}

TEST(ObjReaderTest, ReadsSlashedAndRelativeIndicesAndIgnoresOtherStatements) {
  const std::string obj =
      "mtllib x.mtl\no thing\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0 1.0\nvt 0 0\nvn 0 0 1\n"
      "usemtl m\ns off\ng group\nf 1/1/1 2/1/1 3/1/1\nf -4//1 -2//1 -1//1\nf 1 2 3 4\nl 1 2\n";
  Result<ImportedMesh> m = ParseMesh(obj, "q.obj", MeshFormat::kObj);
  ASSERT_TRUE(m.ok()) << m.status().ToString();
  EXPECT_EQ(m->mesh.V.rows(), 4);
  EXPECT_EQ(m->mesh.F.rows(), 1 + 1 + 2);
  EXPECT_EQ(m->mesh.F(1, 0), 0);
  EXPECT_EQ(m->mesh.F(1, 1), 2);
  EXPECT_EQ(m->mesh.F(1, 2), 3);
  EXPECT_NEAR(Area(m->mesh), 0.5 + 0.5 + 1.0, 1e-12);
}

std::string BigEndianPly() {
  std::string s =
      "ply\nformat binary_big_endian 1.0\ncomment big\nelement vertex 3\nproperty float x\n"
      "property float y\nproperty float z\nproperty uchar red\nelement face 1\n"
      "property list uchar uint vertex_indices\nproperty int flags\nelement edge 1\n"
      "property int vertex1\nproperty int vertex2\nend_header\n";
  const auto put32 = [&](std::uint32_t v) {
    for (int sh = 24; sh >= 0; sh -= 8) s.push_back(static_cast<char>((v >> sh) & 0xff));
  };
  const float coords[9] = {0, 0, 0, 2, 0, 0, 0, 2, 0};
  for (int v = 0; v < 3; ++v) {
    for (int a = 0; a < 3; ++a) put32(std::bit_cast<std::uint32_t>(coords[3 * v + a]));
    s.push_back(static_cast<char>(200));
  }
  s.push_back(3);
  put32(0);
  put32(1);
  put32(2);
  put32(7);
  put32(0);
  put32(1);
  return s;
}

TEST(PlyReaderTest, ReadsBigEndianWithExtraPropertiesAndElements) {
  Result<ImportedMesh> m = ParseMesh(BigEndianPly(), "be.ply", MeshFormat::kUnknown);
  ASSERT_TRUE(m.ok()) << m.status().ToString();
  EXPECT_EQ(m->info.format, MeshFormat::kPlyBinary);
  EXPECT_EQ(m->mesh.V.rows(), 3);
  EXPECT_EQ(m->mesh.V(1, 0), 2.0);
  EXPECT_NEAR(Area(m->mesh), 2.0, 1e-12);
}

TEST(PlyReaderTest, ReadsAsciiQuadsWithVertexIndexName) {
  const std::string ply =
      "ply\nformat ascii 1.0\nobj_info test\nelement vertex 4\nproperty double x\nproperty double y\n"
      "property double z\nelement face 1\nproperty list uchar int vertex_index\nend_header\n"
      "0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3\n";
  Result<ImportedMesh> m = ParseMesh(ply, "a.ply", MeshFormat::kPlyAscii);
  ASSERT_TRUE(m.ok()) << m.status().ToString();
  EXPECT_EQ(m->info.format, MeshFormat::kPlyAscii);
  EXPECT_EQ(m->mesh.F.rows(), 2);
  EXPECT_NEAR(Area(m->mesh), 1.0, 1e-12);
}

TEST(StlReaderTest, ReadsUppercaseAsciiWithSeveralSolidsAndWeldsCorners) {
  const std::string stl =
      "SOLID a\nFACET NORMAL 0 0 1\nOUTER LOOP\nVERTEX 0 0 0\nVERTEX 1 0 0\nVERTEX 0 1 0\nENDLOOP\nENDFACET\n"
      "ENDSOLID a\nsolid b\nfacet normal nan nan nan\nouter loop\nvertex 1 0 0\nvertex 1 1 0\nvertex 0 1 0\n"
      "endloop\nendfacet\nendsolid b\n";
  Result<ImportedMesh> m = ParseMesh(stl, "s.stl", MeshFormat::kUnknown);
  ASSERT_TRUE(m.ok()) << m.status().ToString();
  EXPECT_EQ(m->info.format, MeshFormat::kStlAscii);
  EXPECT_EQ(m->mesh.V.rows(), 4);  // 6 corners, two shared
  EXPECT_EQ(m->mesh.F.rows(), 2);
}

TEST(StlReaderTest, BinaryFileWhoseHeaderStartsWithSolidIsReadAsBinary) {
  TempDir dir;
  const std::string path = dir.File("b.stl");
  ASSERT_OK(WriteMeshFile(path, UnitCube(), MeshFormat::kStlBinary));
  std::string bytes = testing::ReadFile(path);
  std::memcpy(bytes.data(), "solid pretending", 16);
  Result<ImportedMesh> m = ParseMesh(bytes, "b.stl", MeshFormat::kUnknown);
  ASSERT_TRUE(m.ok()) << m.status().ToString();
  EXPECT_EQ(m->info.format, MeshFormat::kStlBinary);
  EXPECT_EQ(m->mesh.V.rows(), 8);
  EXPECT_NEAR(Area(m->mesh), 6.0, 1e-6);
}

TEST(FormatDetectionTest, ExtensionIsCaseInsensitiveAndContentDecidesOtherwise) {
  EXPECT_EQ(engine::FormatFromExtension("a/B.OFF"), MeshFormat::kOff);
  EXPECT_EQ(engine::FormatFromExtension("x.Ply"), MeshFormat::kPlyBinary);
  EXPECT_EQ(engine::FormatFromExtension("x.mesh"), MeshFormat::kUnknown);
  EXPECT_EQ(engine::SniffFormat("OFF\n3 1 0\n"), MeshFormat::kOff);
  EXPECT_EQ(engine::SniffFormat("ply\nformat ascii 1.0\n"), MeshFormat::kPlyBinary);
  EXPECT_EQ(engine::SniffFormat("solid x\n"), MeshFormat::kStlAscii);
  EXPECT_EQ(engine::SniffFormat("v 1 2 3\n"), MeshFormat::kObj);
  EXPECT_EQ(engine::SniffFormat("hello"), MeshFormat::kUnknown);
  TempDir dir;
  const std::string path = dir.File("cube.data");
  ASSERT_OK(WriteMeshFile(path, UnitCube(), MeshFormat::kOff));
  Result<ImportedMesh> m = ReadMeshFile(path);
  ASSERT_TRUE(m.ok()) << m.status().ToString();
  EXPECT_EQ(m->info.format, MeshFormat::kOff);
}

}  // namespace
}  // namespace shapedb
