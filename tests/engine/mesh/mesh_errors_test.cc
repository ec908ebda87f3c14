// Every kind of bad input is refused with an InvalidArgument that names the file, the line
// (or byte) and what is wrong.
#include <chrono>
#include <cstring>

#include <gtest/gtest.h>

#include "tests/test_util.h"

namespace shapedb {
namespace {

struct BadInput {
  const char* name;
  MeshFormat format;
  std::string bytes;
  std::string expected;  // substring of the error message
};

void PrintTo(const BadInput& b, std::ostream* os) { *os << b.name; }

std::string BinaryStl(std::uint32_t declared, std::uint32_t actual, float poison = 0) {
  std::string s(80, 'h');
  for (int k = 0; k < 4; ++k) s.push_back(static_cast<char>((declared >> (8 * k)) & 0xff));
  for (std::uint32_t f = 0; f < actual; ++f) {
    float rec[12] = {0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1, poison};
    s.append(reinterpret_cast<const char*>(rec), sizeof rec);
    s.append(2, '\0');
  }
  return s;
}

std::string BinaryPlyHeader(int nv, int nf) {
  return "ply\nformat binary_little_endian 1.0\nelement vertex " + std::to_string(nv) +
         "\nproperty float x\nproperty float y\nproperty float z\nelement face " + std::to_string(nf) +
         "\nproperty list uchar int vertex_indices\nend_header\n";
}

std::vector<BadInput> Cases() {
  const std::string tri = "0 0 0\n1 0 0\n0 1 0\n";
  return {
      // OFF
      {"off_truncated_vertices", MeshFormat::kOff,
       "OFF\n3 1 0\n0.000000 0.000000 0.000000\n1.000000 0.000000 0.000000\n",
       "bad.off:5: unexpected end of file: expected vertex 2 of 3"},
      {"off_truncated_faces", MeshFormat::kOff,
       "OFF\n3 2 0\n0.000000 0.000000 0.000000\n1.000000 0.000000 0.000000\n0.000000 1.000000 0.000000\n3 0 1 2\n",
       "bad.off:7: unexpected end of file: expected face 1 of 2"},
      {"off_truncated_detected_from_size", MeshFormat::kOff, "OFF\n3 2 0\n" + tri,
       "bad.off:2: header declares 3 vertices and 2 faces, more than the remaining"},
      {"off_too_many_lines", MeshFormat::kOff, "OFF\n3 1 0\n" + tri + "3 0 1 2\n3 0 1 2\n",
       "bad.off:7: unexpected data after the 1 faces"},
      {"off_index_out_of_range", MeshFormat::kOff, "OFF\n3 1 0\n" + tri + "3 0 1 3\n",
       "bad.off:6: vertex index 2 of face 0 is 3, out of range [0, 2]"},
      {"off_negative_index", MeshFormat::kOff, "OFF\n3 1 0\n" + tri + "3 0 -1 2\n",
       "bad.off:6: vertex index 1 of face 0 is -1, out of range"},
      {"off_nan", MeshFormat::kOff, "OFF\n3 1 0\n0 0 0\n1 nan 0\n0 1 0\n3 0 1 2\n",
       "bad.off:4: y of vertex 1 is not finite"},
      {"off_inf", MeshFormat::kOff, "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 -inf\n3 0 1 2\n",
       "bad.off:5: z of vertex 2 is not finite"},
      {"off_not_a_number", MeshFormat::kOff, "OFF\n3 1 0\n0 0 0\n1 0 zero\n0 1 0\n3 0 1 2\n",
       "bad.off:4: z of vertex 1 is not a number: 'zero'"},
      {"off_missing_coordinate", MeshFormat::kOff, "OFF\n3 1 0\n0 0 0\n1 0\n0 1 0\n3 0 1 2\n",
       "bad.off:4: missing z of vertex 1"},
      {"off_absurd_counts", MeshFormat::kOff, "OFF\n2000000000 2000000000 0\n" + tri,
       "bad.off:2: vertex count is 2000000000, out of range"},
      {"off_counts_beyond_file", MeshFormat::kOff, "OFF\n100000 1 0\n" + tri, "more than the remaining"},
      {"off_face_too_small", MeshFormat::kOff, "OFF\n3 1 0\n" + tri + "2 0 1\n",
       "bad.off:6: vertex count of face 0 is 2, out of range"},
      {"off_zero_area", MeshFormat::kOff, "OFF\n3 1 0\n0 0 0\n1 0 0\n2 0 0\n3 0 1 2\n",
       "zero-area mesh: all 1 triangles are degenerate"},
      {"off_empty", MeshFormat::kOff, "OFF\n0 0 0\n", "empty mesh"},
      {"off_no_faces", MeshFormat::kOff, "OFF\n3 0 0\n" + tri, "empty mesh: the file has no faces"},
      {"off_bad_header", MeshFormat::kOff, "OFX\n3 1 0\n", "bad.off:1: not an OFF file"},
      {"off_binary", MeshFormat::kOff, "OFF BINARY\n", "binary OFF is not supported"},
      {"off_empty_file", MeshFormat::kOff, "", "unexpected end of file"},
      // OBJ
      {"obj_index_out_of_range", MeshFormat::kObj, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n",
       "bad.obj:4: vertex index 4 is out of range: the file defines 3 vertices"},
      {"obj_zero_index", MeshFormat::kObj, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n",
       "bad.obj:4: face 1 has an invalid vertex reference '0'"},
      {"obj_relative_before_start", MeshFormat::kObj, "v 0 0 0\nf -1 -2 -3\n",
       "bad.obj:2: face 1 refers to vertex -2 before the first vertex"},
      {"obj_nan", MeshFormat::kObj, "v 0 0 0\nv NaN 0 0\n", "bad.obj:2: x of vertex 2 is not finite"},
      {"obj_missing_coordinate", MeshFormat::kObj, "v 0 0\nv 1 0 0\n", "bad.obj:1: missing z of vertex 1"},
      {"obj_truncated", MeshFormat::kObj, "v 0 0 0\nv 1 0",
       "bad.obj:2: unexpected end of file: expected z of vertex 2"},
      {"obj_face_too_small", MeshFormat::kObj, "v 0 0 0\nv 1 0 0\nf 1 2\n", "bad.obj:3: face 1 has 2 vertices"},
      {"obj_empty", MeshFormat::kObj, "# nothing\n", "empty mesh"},
      // PLY
      {"ply_truncated_binary", MeshFormat::kPlyBinary,
       BinaryPlyHeader(3, 1) + std::string(36, '\0') + std::string("\x03\0\0\0\0", 5),
       "unexpected end of file: expected item 1 of property 'vertex_indices' of face 0"},
      {"ply_truncated_detected_from_size", MeshFormat::kPlyBinary, BinaryPlyHeader(3, 1) + std::string(20, '\0'),
       "bad.ply:3: element 'vertex' declares 3 items, more than the 20 bytes"},
      {"ply_truncated_ascii", MeshFormat::kPlyAscii,
       "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face "
       "1\nproperty list uchar int vertex_indices\nend_header\n" +
           tri,
       "bad.ply:13: unexpected end of file: expected list length of property 'vertex_indices' of face 0"},
      {"ply_extra_data", MeshFormat::kPlyAscii,
       "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face "
       "1\nproperty list uchar int vertex_indices\nend_header\n" +
           tri + "3 0 1 2\n3 0 1 2\n",
       "bad.ply:14: unexpected data after the last element"},
      {"ply_index_out_of_range", MeshFormat::kPlyAscii,
       "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face "
       "1\nproperty list uchar int vertex_indices\nend_header\n" +
           tri + "3 0 1 5\n",
       "bad.ply:13: vertex index 2 of face 0 is 5"},
      {"ply_nan", MeshFormat::kPlyAscii,
       "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face "
       "1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 nan\n0 1 0\n3 0 1 2\n",
       "bad.ply:11: z of vertex 1 is not finite"},
      {"ply_absurd_count", MeshFormat::kPlyBinary, BinaryPlyHeader(100000000, 1),
       "bad.ply:3: element 'vertex' declares 100000000 items, more than the 0 bytes"},
      {"ply_count_over_limit", MeshFormat::kPlyBinary, BinaryPlyHeader(2147483647, 1),
       "bad.ply:3: count of element 'vertex' is 2147483647, out of range"},
      {"ply_no_end_header", MeshFormat::kPlyAscii, "ply\nformat ascii 1.0\nelement vertex 3\n",
       "the header has no 'end_header' line"},
      {"ply_unknown_type", MeshFormat::kPlyAscii,
       "ply\nformat ascii 1.0\nelement vertex 3\nproperty float128 x\nend_header\n",
       "bad.ply:4: unknown property type 'float128'"},
      {"ply_no_xyz", MeshFormat::kPlyAscii,
       "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nend_header\n0\n",
       "bad.ply:3: the vertex element lacks an x, y or z property"},
      {"ply_not_ply", MeshFormat::kPlyAscii, "plyx\n", "bad.ply:1: not a PLY file"},
      // STL
      {"stl_binary_truncated", MeshFormat::kStlBinary, BinaryStl(3, 2),
       "bad.stl: byte 80: the header declares 3 facets, which need 234 bytes, but the file has 184"},
      {"stl_binary_extra", MeshFormat::kStlBinary, BinaryStl(1, 2), "bad.stl: byte 134: 50 bytes after the 1 facets"},
      {"stl_binary_absurd", MeshFormat::kStlBinary, BinaryStl(0xFFFFFFFFu, 1), "the header declares 4294967295 facets"},
      {"stl_binary_nan", MeshFormat::kStlBinary, BinaryStl(1, 1, std::numeric_limits<float>::quiet_NaN()),
       "coordinate z of corner 2 of facet 0 is not finite"},
      {"stl_binary_short", MeshFormat::kStlBinary, std::string(40, 'x'), "a binary STL needs an 84-byte header"},
      {"stl_ascii_truncated", MeshFormat::kStlAscii,
       "solid a\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\n",
       "bad.stl:6: unexpected end of file: expected 'vertex' or 'endloop'"},
      {"stl_ascii_bad_keyword", MeshFormat::kStlAscii, "solid a\nfacet normal 0 0 1\nouter loops\n",
       "bad.stl:3: expected 'loop', found 'loops'"},
      {"stl_ascii_inf", MeshFormat::kStlAscii,
       "solid a\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex inf 0 0\nvertex 0 1 "
       "0\nendloop\nendfacet\nendsolid\n",
       "bad.stl:5: x of corner 1 of facet 0 is not finite"},
      {"stl_ascii_two_corners", MeshFormat::kStlAscii,
       "solid a\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nendloop\nendfacet\nendsolid\n",
       "bad.stl:6: facet 0 has 2 corners"},
      {"stl_ascii_empty", MeshFormat::kStlAscii, "solid a\nendsolid a\n", "empty mesh"},
  };
}

class BadInputTest : public ::testing::TestWithParam<BadInput> {};

TEST_P(BadInputTest, IsRefusedWithAClearMessage) {
  const BadInput& c = GetParam();
  const char* ext = c.format == MeshFormat::kOff                                                ? "off"
                    : c.format == MeshFormat::kObj                                              ? "obj"
                    : (c.format == MeshFormat::kPlyAscii || c.format == MeshFormat::kPlyBinary) ? "ply"
                                                                                                : "stl";
  Result<ImportedMesh> m = ParseMesh(c.bytes, std::string("bad.") + ext, c.format);
  ASSERT_FALSE(m.ok());
  EXPECT_TRUE(m.status().IsInvalidArgument()) << m.status().ToString();
  EXPECT_NE(m.status().message().find(c.expected), std::string::npos)
      << "message: " << m.status().message() << "\nexpected to contain: " << c.expected;
  EXPECT_EQ(m.status().message().rfind(std::string("bad.") + ext, 0), 0u)
      << "the message must start with the file name";
}

INSTANTIATE_TEST_SUITE_P(AllFormats, BadInputTest, ::testing::ValuesIn(Cases()),
                         [](const auto& param_info) { return std::string(param_info.param.name); });

TEST(BadInputFileTest, UnknownFormatAndMissingFile) {
  testing::TempDir dir;
  const std::string path = dir.File("thing.xyz");
  testing::WriteFile(path, "hello world\n");
  Result<ImportedMesh> m = ReadMeshFile(path);
  ASSERT_FALSE(m.ok());
  EXPECT_NE(m.status().message().find("thing.xyz: unknown mesh format (extension '.xyz'"), std::string::npos)
      << m.status().message();
  Result<ImportedMesh> missing = ReadMeshFile(dir.File("nope.off"));
  EXPECT_TRUE(missing.status().IsNotFound());
  Result<ImportedMesh> folder = ReadMeshFile(dir.path().string());
  EXPECT_TRUE(folder.status().IsInvalidArgument());
}

TEST(BadInputFileTest, FileSizeLimitIsCheckedBeforeReading) {
  testing::TempDir dir;
  const std::string path = dir.File("big.off");
  testing::WriteFile(path, "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n");
  ReadMeshOptions o;
  o.max_file_bytes = 10;
  Result<ImportedMesh> m = ReadMeshFile(path, o);
  ASSERT_FALSE(m.ok());
  EXPECT_NE(m.status().message().find("exceeds the limit of 10"), std::string::npos);
}

TEST(BadInputFileTest, AbsurdCountsAreRefusedWithoutAllocating) {
  // A 40-byte file that claims a quarter billion vertices must fail at once.
  const std::string off = "OFF\n268435455 268435455 0\n0 0 0\n";
  const auto start = std::chrono::steady_clock::now();
  Result<ImportedMesh> m = ParseMesh(off, "huge.off", MeshFormat::kOff);
  const auto elapsed = std::chrono::steady_clock::now() - start;
  ASSERT_FALSE(m.ok());
  EXPECT_NE(m.status().message().find("more than the remaining"), std::string::npos) << m.status().message();
  // Not a speed assertion: a reader that allocated 268M vertices would take far over a second.
  EXPECT_LT(elapsed, std::chrono::seconds(5));
}

TEST(ValidateMeshTest, RefusesBadInMemoryMeshes) {
  Mesh m = testing::UnitCube();
  m.V(3, 1) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_NE(ValidateMesh(m, "mem").status().message().find("mem: vertex 3 has a non-finite y coordinate"),
            std::string::npos);
  m = testing::UnitCube();
  m.F(5, 2) = 8;
  EXPECT_NE(ValidateMesh(m, "mem").status().message().find("triangle 5 has vertex index 8, out of range [0, 7]"),
            std::string::npos);
  m = testing::UnitCube();
  m.F.resize(0, 3);
  EXPECT_NE(ValidateMesh(m, "mem").status().message().find("no triangles"), std::string::npos);
  m = testing::UnitCube();
  m.F.row(0) << 1, 1, 2;
  Result<std::uint64_t> dropped = ValidateMesh(m, "mem");
  ASSERT_TRUE(dropped.ok());
  EXPECT_EQ(*dropped, 1u);
  EXPECT_EQ(m.F.rows(), 11);
}

}  // namespace
}  // namespace shapedb
