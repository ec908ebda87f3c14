// glTF, GLB, 3MF, COLLADA and FBX through Assimp (engine/mesh/read_assimp.cc), on files the
// tests write themselves: hand-written glTF and GLB (buffers as data: URIs or separate .bin
// files), a hand-written 3MF package, and scenes written by Assimp's own exporters.
#include <assimp/Exporter.hpp>
#include <assimp/scene.h>

#include <algorithm>
#include <array>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "engine/mesh/readers.h"
#include "tests/test_util.h"

namespace shapedb {
namespace {

namespace fs = std::filesystem;
using Point = std::array<double, 3>;

// ---- hand-written glTF -----------------------------------------------------

std::string Base64(std::string_view bytes) {
  static constexpr char kAlphabet[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  for (std::size_t i = 0; i < bytes.size(); i += 3) {
    std::uint32_t n = static_cast<unsigned char>(bytes[i]) << 16;
    if (i + 1 < bytes.size()) n |= static_cast<unsigned char>(bytes[i + 1]) << 8;
    if (i + 2 < bytes.size()) n |= static_cast<unsigned char>(bytes[i + 2]);
    out += kAlphabet[(n >> 18) & 63];
    out += kAlphabet[(n >> 12) & 63];
    out += i + 1 < bytes.size() ? kAlphabet[(n >> 6) & 63] : '=';
    out += i + 2 < bytes.size() ? kAlphabet[n & 63] : '=';
  }
  return out;
}

struct GltfMesh {
  std::vector<float> positions;        // x y z per vertex
  std::vector<std::uint32_t> indices;  // per the primitive's mode
  int mode = 4;                        // 0 points, 1 lines, 4 triangles
};

struct GltfNode {
  int mesh = -1;           // -1: no mesh
  std::string transform;   // JSON members, e.g. "\"translation\":[1,2,3]", or empty
  std::vector<int> children;
};

struct Gltf {
  std::vector<GltfMesh> meshes;
  std::vector<GltfNode> nodes;
  std::vector<int> roots;

  // Each mesh's positions, then its indices; all 4-byte items, so every view stays aligned.
  [[nodiscard]] std::string Buffer() const {
    std::string b;
    for (const GltfMesh& m : meshes) {
      b.append(reinterpret_cast<const char*>(m.positions.data()), 4 * m.positions.size());
      b.append(reinterpret_cast<const char*>(m.indices.data()), 4 * m.indices.size());
    }
    return b;
  }

  // The JSON, with buffer 0 at `uri` (empty: a GLB's own BIN chunk).
  [[nodiscard]] std::string Json(const std::string& uri) const {
    std::string accessors, views, mesh_json, node_json;
    std::size_t offset = 0;
    for (std::size_t k = 0; k < meshes.size(); ++k) {
      const GltfMesh& m = meshes[k];
      std::array<float, 3> lo{1e30f, 1e30f, 1e30f}, hi{-1e30f, -1e30f, -1e30f};
      for (std::size_t i = 0; i < m.positions.size(); ++i) {
        lo[i % 3] = std::min(lo[i % 3], m.positions[i]);
        hi[i % 3] = std::max(hi[i % 3], m.positions[i]);
      }
      const std::size_t pos_bytes = 4 * m.positions.size(), idx_bytes = 4 * m.indices.size();
      if (k) accessors += ",", views += ",", mesh_json += ",";
      views += "{\"buffer\":0,\"byteOffset\":" + std::to_string(offset) + ",\"byteLength\":" +
               std::to_string(pos_bytes) + "},{\"buffer\":0,\"byteOffset\":" + std::to_string(offset + pos_bytes) +
               ",\"byteLength\":" + std::to_string(idx_bytes) + "}";
      auto num = [](float v) { return std::to_string(v); };
      accessors += "{\"bufferView\":" + std::to_string(2 * k) + ",\"componentType\":5126,\"count\":" +
                   std::to_string(m.positions.size() / 3) + ",\"type\":\"VEC3\",\"min\":[" + num(lo[0]) + "," +
                   num(lo[1]) + "," + num(lo[2]) + "],\"max\":[" + num(hi[0]) + "," + num(hi[1]) + "," + num(hi[2]) +
                   "]},{\"bufferView\":" + std::to_string(2 * k + 1) +
                   ",\"componentType\":5125,\"count\":" + std::to_string(m.indices.size()) + ",\"type\":\"SCALAR\"}";
      mesh_json += "{\"primitives\":[{\"attributes\":{\"POSITION\":" + std::to_string(2 * k) +
                   "},\"indices\":" + std::to_string(2 * k + 1) + ",\"mode\":" + std::to_string(m.mode) + "}]}";
      offset += pos_bytes + idx_bytes;
    }
    for (std::size_t n = 0; n < nodes.size(); ++n) {
      const GltfNode& node = nodes[n];
      std::string members;
      auto add = [&](const std::string& member) { members += (members.empty() ? "" : ",") + member; };
      if (node.mesh >= 0) add("\"mesh\":" + std::to_string(node.mesh));
      if (!node.transform.empty()) add(node.transform);
      if (!node.children.empty()) {
        std::string c;
        for (int child : node.children) c += (c.empty() ? "" : ",") + std::to_string(child);
        add("\"children\":[" + c + "]");
      }
      node_json += (n ? ",{" : "{") + members + "}";
    }
    std::string roots_json;
    for (int r : roots) roots_json += (roots_json.empty() ? "" : ",") + std::to_string(r);
    const std::string buffer = "{\"byteLength\":" + std::to_string(offset) +
                               (uri.empty() ? std::string() : ",\"uri\":\"" + uri + "\"") + "}";
    return "{\"asset\":{\"version\":\"2.0\"},\"scene\":0,\"scenes\":[{\"nodes\":[" + roots_json + "]}],\"nodes\":[" +
           node_json + "],\"meshes\":[" + mesh_json + "],\"accessors\":[" + accessors + "],\"bufferViews\":[" + views +
           "],\"buffers\":[" + buffer + "]}";
  }

  // A self-contained .gltf: the buffer as a base64 data: URI.
  [[nodiscard]] std::string Embedded() const {
    return Json("data:application/octet-stream;base64," + Base64(Buffer()));
  }

  // A .glb: 12-byte header, the JSON chunk (space-padded), the BIN chunk (zero-padded).
  [[nodiscard]] std::string Glb() const {
    std::string json = Json(""), bin = Buffer();
    json.append((4 - json.size() % 4) % 4, ' ');
    bin.append((4 - bin.size() % 4) % 4, '\0');
    std::string out;
    auto u32 = [&out](std::uint32_t v) { out.append(reinterpret_cast<const char*>(&v), 4); };
    out += "glTF";
    u32(2);
    u32(static_cast<std::uint32_t>(12 + 8 + json.size() + 8 + bin.size()));
    u32(static_cast<std::uint32_t>(json.size()));
    out += "JSON";
    out += json;
    u32(static_cast<std::uint32_t>(bin.size()));
    out += std::string("BIN\0", 4);
    out += bin;
    return out;
  }
};

GltfMesh Triangle() { return {{0, 0, 0, 1, 0, 0, 0, 1, 0}, {0, 1, 2}}; }

// One triangle, at the root: the smallest valid scene.
Gltf OneTriangle() { return {{Triangle()}, {{0, "", {}}}, {0}}; }

// The mesh's vertices, sorted, for comparisons that do not depend on the readers' order.
std::vector<Point> SortedVertices(const Mesh& m) {
  std::vector<Point> v;
  for (Eigen::Index i = 0; i < m.V.rows(); ++i) v.push_back({m.V(i, 0), m.V(i, 1), m.V(i, 2)});
  std::sort(v.begin(), v.end());
  return v;
}

bool HasVertex(const Mesh& m, const Point& p, double tolerance = 0) {
  for (Eigen::Index i = 0; i < m.V.rows(); ++i) {
    if (std::abs(m.V(i, 0) - p[0]) <= tolerance && std::abs(m.V(i, 1) - p[1]) <= tolerance &&
        std::abs(m.V(i, 2) - p[2]) <= tolerance) {
      return true;
    }
  }
  return false;
}

// An InvalidArgument that starts with `source` and contains every one of `parts`.
void ExpectRefused(const Result<ImportedMesh>& m, const std::string& source, std::initializer_list<std::string> parts) {
  ASSERT_FALSE(m.ok());
  EXPECT_TRUE(m.status().IsInvalidArgument()) << m.status().ToString();
  EXPECT_EQ(m.status().message().rfind(source, 0), 0u) << "must start with " << source << ": " << m.status().message();
  for (const std::string& part : parts) {
    EXPECT_NE(m.status().message().find(part), std::string::npos)
        << "message: " << m.status().message() << "\nexpected to contain: " << part;
  }
}

// ---- a hand-written 3MF package (a zip archive, stored) -------------------------------

std::uint32_t Crc32(std::string_view data) {
  std::uint32_t crc = 0xFFFFFFFFu;
  for (unsigned char c : data) {
    crc ^= c;
    for (int k = 0; k < 8; ++k) crc = (crc >> 1) ^ (0xEDB88320u & (0u - (crc & 1u)));
  }
  return ~crc;
}

std::string StoredZip(const std::vector<std::pair<std::string, std::string>>& files) {
  std::string out, directory;
  auto put = [](std::string* s, std::uint32_t v, int bytes) {
    for (int k = 0; k < bytes; ++k) s->push_back(static_cast<char>((v >> (8 * k)) & 0xff));
  };
  for (const auto& [name, data] : files) {
    const std::uint32_t offset = static_cast<std::uint32_t>(out.size()), crc = Crc32(data);
    const auto size = static_cast<std::uint32_t>(data.size());
    const auto name_size = static_cast<std::uint32_t>(name.size());
    put(&out, 0x04034b50, 4), put(&out, 20, 2), put(&out, 0, 2), put(&out, 0, 2), put(&out, 0, 4);
    put(&out, crc, 4), put(&out, size, 4), put(&out, size, 4), put(&out, name_size, 2), put(&out, 0, 2);
    out += name + data;
    put(&directory, 0x02014b50, 4), put(&directory, 20, 2), put(&directory, 20, 2), put(&directory, 0, 2);
    put(&directory, 0, 2), put(&directory, 0, 4), put(&directory, crc, 4), put(&directory, size, 4);
    put(&directory, size, 4), put(&directory, name_size, 2), put(&directory, 0, 2), put(&directory, 0, 2);
    put(&directory, 0, 2), put(&directory, 0, 2), put(&directory, 0, 4), put(&directory, offset, 4);
    directory += name;
  }
  const auto directory_offset = static_cast<std::uint32_t>(out.size());
  out += directory;
  const auto count = static_cast<std::uint32_t>(files.size());
  put(&out, 0x06054b50, 4), put(&out, 0, 2), put(&out, 0, 2), put(&out, count, 2), put(&out, count, 2);
  put(&out, static_cast<std::uint32_t>(directory.size()), 4), put(&out, directory_offset, 4), put(&out, 0, 2);
  return out;
}

std::string ThreeMf(const std::string& model_xml) {
  const std::string types =
      "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<Types "
      "xmlns=\"http://schemas.openxmlformats.org/package/2006/content-types\"><Default Extension=\"rels\" "
      "ContentType=\"application/vnd.openxmlformats-package.relationships+xml\"/><Default Extension=\"model\" "
      "ContentType=\"application/vnd.ms-package.3dmanufacturing-3dmodel+xml\"/></Types>";
  const std::string rels =
      "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<Relationships "
      "xmlns=\"http://schemas.openxmlformats.org/package/2006/relationships\"><Relationship "
      "Target=\"/3D/3dmodel.model\" Id=\"rel0\" "
      "Type=\"http://schemas.microsoft.com/3dmanufacturing/2013/01/3dmodel\"/></Relationships>";
  return StoredZip({{"[Content_Types].xml", types}, {"_rels/.rels", rels}, {"3D/3dmodel.model", model_xml}});
}

// ---- scenes for Assimp's exporters ------------------------------------------------

// A triangle (0,0,0) (1,0,0) (0,1,0) under a node scaled by 2 and moved by (10,20,30), and a
// unit quad (one 4-corner polygon) at x in [5,6], z = 1, under the root.
std::unique_ptr<aiScene> ExportScene() {
  auto scene = std::make_unique<aiScene>();
  scene->mNumMaterials = 1;
  scene->mMaterials = new aiMaterial*[1]{new aiMaterial};
  auto* tri = new aiMesh;
  tri->mName = "triangle";
  tri->mPrimitiveTypes = aiPrimitiveType_TRIANGLE;
  tri->mNumVertices = 3;
  tri->mVertices = new aiVector3D[3]{{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  tri->mNumFaces = 1;
  tri->mFaces = new aiFace[1];
  tri->mFaces[0].mNumIndices = 3;
  tri->mFaces[0].mIndices = new unsigned[3]{0, 1, 2};
  auto* quad = new aiMesh;
  quad->mName = "quad";
  quad->mPrimitiveTypes = aiPrimitiveType_POLYGON;
  quad->mNumVertices = 4;
  quad->mVertices = new aiVector3D[4]{{5, 0, 1}, {6, 0, 1}, {6, 1, 1}, {5, 1, 1}};
  quad->mNumFaces = 1;
  quad->mFaces = new aiFace[1];
  quad->mFaces[0].mNumIndices = 4;
  quad->mFaces[0].mIndices = new unsigned[4]{0, 1, 2, 3};
  scene->mNumMeshes = 2;
  scene->mMeshes = new aiMesh*[2]{tri, quad};
  scene->mRootNode = new aiNode("root");
  auto* moved = new aiNode("moved");
  moved->mTransformation = aiMatrix4x4(aiVector3D(2, 2, 2), aiQuaternion(), aiVector3D(10, 20, 30));
  moved->mNumMeshes = 1;
  moved->mMeshes = new unsigned[1]{0};
  auto* plain = new aiNode("plain");
  plain->mNumMeshes = 1;
  plain->mMeshes = new unsigned[1]{1};
  aiNode* children[2] = {moved, plain};
  scene->mRootNode->addChildren(2, children);
  return scene;
}

// What every reader of ExportScene must give back.
void ExpectExportScene(const Result<ImportedMesh>& m, MeshFormat format) {
  ASSERT_TRUE(m.ok()) << m.status().ToString();
  EXPECT_EQ(m->info.format, format);
  EXPECT_EQ(m->mesh.V.rows(), 7);
  EXPECT_EQ(m->mesh.F.rows(), 3);
  EXPECT_EQ(m->info.polygons, 2u);  // the triangle and the quad, before triangulation
  EXPECT_EQ(m->info.triangles, 3u);
  EXPECT_EQ(m->info.dropped_degenerate, 0u);
  for (const Point& p : std::vector<Point>{{10, 20, 30}, {12, 20, 30}, {10, 22, 30}, {5, 0, 1}, {6, 1, 1}}) {
    EXPECT_TRUE(HasVertex(m->mesh, p)) << p[0] << " " << p[1] << " " << p[2];
  }
}

class AssimpReaderTest : public ::testing::Test {
 protected:
  testing::TempDir dir_;
};

// ---- transforms, merging, what is dropped --------------------------------------------

TEST_F(AssimpReaderTest, GltfNodeTransformsAccumulate) {
  Gltf g;
  g.meshes = {Triangle()};
  g.nodes = {
      {-1, "\"translation\":[10,20,30]", {1, 2}},
      // Column-major: scale 2, then move by (1,2,3); with its parent's move: 2p + (11,22,33).
      {0, "\"matrix\":[2,0,0,0, 0,2,0,0, 0,0,2,0, 1,2,3,1]", {}},
      // A quarter turn about z: (x,y,z) -> (-y,x,z), then the parent's move.
      {0, "\"rotation\":[0,0,0.70710678118654752,0.70710678118654752]", {}},
  };
  g.roots = {0};
  const std::string path = dir_.File("scene.gltf");
  testing::WriteFile(path, g.Embedded());
  Result<ImportedMesh> m = ReadMeshFile(path);
  ASSERT_TRUE(m.ok()) << m.status().ToString();
  EXPECT_EQ(m->info.format, MeshFormat::kGltf);
  EXPECT_EQ(std::string(MeshFormatName(m->info.format)), "gltf");
  EXPECT_EQ(m->mesh.V.rows(), 6);
  EXPECT_EQ(m->mesh.F.rows(), 2);
  EXPECT_EQ(m->info.polygons, 2u);
  EXPECT_EQ(m->info.triangles, 2u);
  // Exact: scale and translation are exact in float, and the transforms compose in double.
  for (const Point& p : std::vector<Point>{{11, 22, 33}, {13, 22, 33}, {11, 24, 33}}) {
    EXPECT_TRUE(HasVertex(m->mesh, p)) << p[0] << " " << p[1] << " " << p[2];
  }
  for (const Point& p : std::vector<Point>{{10, 20, 30}, {10, 21, 30}, {9, 20, 30}}) {
    EXPECT_TRUE(HasVertex(m->mesh, p, 1e-6)) << p[0] << " " << p[1] << " " << p[2];
  }
}

TEST_F(AssimpReaderTest, GltfMeshesAreMergedAndPointsLinesAndDegenerateTrianglesDropped) {
  Gltf g;
  // A triangle and a collinear one (dropped and counted) ...
  g.meshes.push_back({{0, 0, 0, 1, 0, 0, 0, 1, 0, 2, 0, 0}, {0, 1, 2, 0, 1, 3}});
  // ... a unit square of two triangles at x in [5,6], with flat-shading duplicates of two
  // corners (welded: the same positions) ...
  g.meshes.push_back({{5, 0, 0, 6, 0, 0, 6, 1, 0, 5, 0, 0, 6, 1, 0, 5, 1, 0}, {0, 1, 2, 3, 4, 5}});
  // ... and points and lines far away, which leave nothing behind.
  g.meshes.push_back({{100, 100, 100, 101, 100, 100}, {0, 1}, 0});
  g.meshes.push_back({{200, 0, 0, 201, 0, 0}, {0, 1}, 1});
  g.nodes = {{-1, "", {1, 2, 3, 4}}, {0, "", {}}, {1, "", {}}, {2, "", {}}, {3, "", {}}};
  g.roots = {0};
  const std::string path = dir_.File("parts.gltf");
  testing::WriteFile(path, g.Embedded());
  Result<ImportedMesh> m = ReadMeshFile(path);
  ASSERT_TRUE(m.ok()) << m.status().ToString();
  EXPECT_EQ(m->mesh.V.rows(), 4 + 4);
  EXPECT_EQ(m->mesh.F.rows(), 3);
  EXPECT_EQ(m->info.polygons, 4u);
  EXPECT_EQ(m->info.triangles, 3u);
  EXPECT_EQ(m->info.dropped_degenerate, 1u);
  EXPECT_TRUE(HasVertex(m->mesh, {0, 1, 0}));
  EXPECT_TRUE(HasVertex(m->mesh, {5, 1, 0}));
  EXPECT_TRUE(HasVertex(m->mesh, {6, 1, 0}));
  EXPECT_LT(m->mesh.V.maxCoeff(), 10);  // no point or line vertex
  Mesh copy = m->mesh;
  EXPECT_TRUE(ValidateMesh(copy, "merged").ok());
}

TEST_F(AssimpReaderTest, EveryInstanceOfAMeshIsPlacedAndCountedAgainstTheLimit) {
  Gltf g;
  g.meshes = {Triangle()};
  g.nodes = {{-1, "", {1, 2, 3}},
             {0, "", {}},
             {0, "\"translation\":[0,0,1]", {}},
             {0, "\"translation\":[0,0,2]", {}}};
  g.roots = {0};
  const std::string path = dir_.File("instances.gltf");
  testing::WriteFile(path, g.Embedded());
  Result<ImportedMesh> m = ReadMeshFile(path);
  ASSERT_TRUE(m.ok()) << m.status().ToString();
  EXPECT_EQ(m->mesh.V.rows(), 9);
  EXPECT_EQ(m->mesh.F.rows(), 3);
  EXPECT_TRUE(HasVertex(m->mesh, {0, 1, 2}));
  ReadMeshOptions o;
  o.max_elements = 8;  // 9 vertices in the three instances, 3 in the file
  ExpectRefused(ReadMeshFile(path, o), path, {"more than 8 vertices", "max_elements"});
}

// ---- the other formats ---------------------------------------------------------------

TEST_F(AssimpReaderTest, GlbIsReadAndSniffedOnlyByReadMeshFile) {
  Gltf g = OneTriangle();
  g.nodes[0].transform = "\"translation\":[0,0,5]";
  const std::string glb = g.Glb();
  const std::string path = dir_.File("tri.glb");
  testing::WriteFile(path, glb);
  Result<ImportedMesh> m = ReadMeshFile(path);
  ASSERT_TRUE(m.ok()) << m.status().ToString();
  EXPECT_EQ(m->info.format, MeshFormat::kGlb);
  EXPECT_EQ(SortedVertices(m->mesh), (std::vector<Point>{{0, 0, 5}, {0, 1, 5}, {1, 0, 5}}));

  EXPECT_EQ(engine::SniffFormat(glb), MeshFormat::kGlb);
  // A file with no known extension is sniffed and read: the caller chose a local file ...
  const std::string odd = dir_.File("tri.bin");
  testing::WriteFile(odd, glb);
  Result<ImportedMesh> sniffed = ReadMeshFile(odd);
  ASSERT_TRUE(sniffed.ok()) << sniffed.status().ToString();
  EXPECT_EQ(sniffed->info.format, MeshFormat::kGlb);
  // ... but bytes (an upload, a fuzzer's input) reach Assimp only when the format is named.
  ExpectRefused(ParseMesh(glb, "upload tri.stl", MeshFormat::kUnknown), "upload tri.stl", {"looks like glb"});
  Result<ImportedMesh> named = ParseMesh(glb, "upload tri.glb", MeshFormat::kGlb);
  ASSERT_TRUE(named.ok()) << named.status().ToString();
  EXPECT_EQ(named->mesh.F.rows(), 1);
}

TEST_F(AssimpReaderTest, ThreeMfBuildItemsAndComponentsArePlaced) {
  // Object 1 is placed twice: by a build item's transform (scale 2, move (10,20,30)) and
  // through object 2's component (move z by 7); 3MF's transforms are 3 by 4, row vectors.
  const std::string model =
      "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<model unit=\"millimeter\" "
      "xmlns=\"http://schemas.microsoft.com/3dmanufacturing/core/2015/02\"><resources>"
      "<object id=\"1\" type=\"model\"><mesh><vertices><vertex x=\"0\" y=\"0\" z=\"0\"/><vertex x=\"1\" y=\"0\" "
      "z=\"0\"/><vertex x=\"0\" y=\"1\" z=\"0\"/></vertices><triangles><triangle v1=\"0\" v2=\"1\" "
      "v3=\"2\"/></triangles></mesh></object>"
      "<object id=\"2\" type=\"model\"><components><component objectid=\"1\" transform=\"1 0 0 0 1 0 0 0 1 0 0 "
      "7\"/></components></object></resources>"
      "<build><item objectid=\"1\" transform=\"2 0 0 0 2 0 0 0 2 10 20 30\"/><item objectid=\"2\"/></build></model>";
  const std::string path = dir_.File("part.3mf");
  testing::WriteFile(path, ThreeMf(model));
  Result<ImportedMesh> m = ReadMeshFile(path);
  ASSERT_TRUE(m.ok()) << m.status().ToString();
  EXPECT_EQ(m->info.format, MeshFormat::k3mf);
  EXPECT_EQ(SortedVertices(m->mesh),
            (std::vector<Point>{{0, 0, 7}, {0, 1, 7}, {1, 0, 7}, {10, 20, 30}, {10, 22, 30}, {12, 20, 30}}));
  EXPECT_EQ(m->mesh.F.rows(), 2);
}

// Assimp's exporters, where their output reads back in Assimp 5.2: COLLADA, ASCII FBX and 3MF
// (whose exporter writes no transforms, so only merging is checked). Binary FBX is left out:
// 5.2 cannot read back what its own binary FBX exporter writes ("block offset is out of range").
TEST_F(AssimpReaderTest, ColladaFromAssimpsExporter) {
  const std::string path = dir_.File("scene.dae");
  Assimp::Exporter exporter;
  ASSERT_EQ(exporter.Export(ExportScene().get(), "collada", path), aiReturn_SUCCESS) << exporter.GetErrorString();
  ExpectExportScene(ReadMeshFile(path), MeshFormat::kCollada);
}

TEST_F(AssimpReaderTest, AsciiFbxFromAssimpsExporter) {
  const std::string path = dir_.File("scene.fbx");
  Assimp::Exporter exporter;
  ASSERT_EQ(exporter.Export(ExportScene().get(), "fbxa", path), aiReturn_SUCCESS) << exporter.GetErrorString();
  ExpectExportScene(ReadMeshFile(path), MeshFormat::kFbx);
}

TEST_F(AssimpReaderTest, ThreeMfFromAssimpsExporterIsMerged) {
  const std::string path = dir_.File("scene.3mf");
  Assimp::Exporter exporter;
  ASSERT_EQ(exporter.Export(ExportScene().get(), "3mf", path), aiReturn_SUCCESS) << exporter.GetErrorString();
  Result<ImportedMesh> m = ReadMeshFile(path);
  ASSERT_TRUE(m.ok()) << m.status().ToString();
  EXPECT_EQ(m->info.format, MeshFormat::k3mf);
  // Assimp's 3MF exporter writes a polygon's first three corners only: the quad's fourth
  // corner is left unreferenced, and only corners of triangles become vertices.
  EXPECT_EQ(m->mesh.V.rows(), 6);
  EXPECT_EQ(m->mesh.F.rows(), 2);
  EXPECT_TRUE(HasVertex(m->mesh, {1, 0, 0}));
  EXPECT_TRUE(HasVertex(m->mesh, {6, 1, 1}));
  EXPECT_FALSE(HasVertex(m->mesh, {5, 1, 1}));
}

TEST_F(AssimpReaderTest, GltfAndGlbFromAssimpsExporter) {
  // The .gltf exporter writes its buffer to a .bin next to the file: a sibling read.
  for (const auto& [id, name] : {std::pair{"gltf2", "exported.gltf"}, std::pair{"glb2", "exported.glb"}}) {
    const std::string path = dir_.File(name);
    Assimp::Exporter exporter;
    ASSERT_EQ(exporter.Export(ExportScene().get(), id, path), aiReturn_SUCCESS) << exporter.GetErrorString();
    Result<ImportedMesh> m = ReadMeshFile(path);
    ASSERT_TRUE(m.ok()) << id << ": " << m.status().ToString();
    EXPECT_EQ(m->mesh.F.rows(), 3) << id;
    EXPECT_TRUE(HasVertex(m->mesh, {12, 20, 30})) << id;
    EXPECT_TRUE(HasVertex(m->mesh, {6, 1, 1})) << id;
  }
}

// ---- which files a model may open --------------------------------------------------

TEST_F(AssimpReaderTest, ExternalBufferInTheModelsFolderIsRead) {
  const Gltf g = OneTriangle();
  fs::create_directories(dir_.path() / "buffers");
  testing::WriteFile(dir_.File("tri.bin"), g.Buffer());
  testing::WriteFile(dir_.File("buffers/tri.bin"), g.Buffer());
  for (const char* uri : {"tri.bin", "buffers/tri.bin", "buffers/../tri.bin"}) {
    const std::string path = dir_.File("tri.gltf");
    testing::WriteFile(path, g.Json(uri));
    Result<ImportedMesh> m = ReadMeshFile(path);
    ASSERT_TRUE(m.ok()) << uri << ": " << m.status().ToString();
    EXPECT_EQ(m->mesh.F.rows(), 1);
  }
}

TEST_F(AssimpReaderTest, FilesOutsideTheModelsFolderAreRefused) {
  const Gltf g = OneTriangle();
  fs::create_directories(dir_.path() / "models");
  testing::WriteFile(dir_.File("outside.bin"), g.Buffer());
  const std::string path = dir_.File("models/scene.gltf");

  testing::WriteFile(path, g.Json("../outside.bin"));
  ExpectRefused(ReadMeshFile(path), path, {"refused to open", "../outside.bin", "outside the model's folder"});

  // An absolute path elsewhere: never read, whatever Assimp makes of it.
  testing::WriteFile(path, g.Json(dir_.File("outside.bin")));
  ExpectRefused(ReadMeshFile(path), path, {"outside.bin"});

  // A link in the folder that leads out of it.
  fs::create_symlink(dir_.path() / "outside.bin", dir_.path() / "models" / "link.bin");
  testing::WriteFile(path, g.Json("link.bin"));
  ExpectRefused(ReadMeshFile(path), path, {"refused to open", "link.bin", "outside the model's folder"});
}

TEST_F(AssimpReaderTest, ImagesAreNeverOpened) {
  // A texture outside the folder is not a refusal: the glTF reader keeps image paths as names.
  std::string json = OneTriangle().Embedded();
  json.pop_back();
  json += ",\"images\":[{\"uri\":\"../elsewhere.png\"}],\"textures\":[{\"source\":0}],\"materials\":[{"
          "\"pbrMetallicRoughness\":{\"baseColorTexture\":{\"index\":0}}}]}";
  const std::string path = dir_.File("textured.gltf");
  testing::WriteFile(path, json);
  Result<ImportedMesh> m = ReadMeshFile(path);
  ASSERT_TRUE(m.ok()) << m.status().ToString();
  EXPECT_EQ(m->mesh.F.rows(), 1);
}

TEST_F(AssimpReaderTest, SiblingFilesCanBeTurnedOffAndAreSizeLimited) {
  Gltf g = OneTriangle();
  std::string bin = g.Buffer();
  bin.append(4000, '\0');  // a buffer file may be longer than the buffer
  testing::WriteFile(dir_.File("tri.bin"), bin);
  const std::string path = dir_.File("tri.gltf");
  testing::WriteFile(path, g.Json("tri.bin"));
  ASSERT_TRUE(ReadMeshFile(path).ok());

  ReadMeshOptions off;
  off.read_sibling_files = false;
  ExpectRefused(ReadMeshFile(path, off), path, {"refused to open", "tri.bin", "read_sibling_files"});

  ReadMeshOptions small;
  small.max_file_bytes = 2000;  // the .gltf is smaller, the .bin larger
  ASSERT_LT(fs::file_size(path), small.max_file_bytes);
  ExpectRefused(ReadMeshFile(path, small), path, {"refused to open", "tri.bin", "exceed the limit of 2000"});
}

TEST_F(AssimpReaderTest, ParseMeshNeverOpensAFile) {
  const Gltf g = OneTriangle();
  // Self-contained: fine.
  Result<ImportedMesh> ok = ParseMesh(g.Embedded(), "upload tri.gltf", MeshFormat::kGltf);
  ASSERT_TRUE(ok.ok()) << ok.status().ToString();
  EXPECT_EQ(ok->info.format, MeshFormat::kGltf);
  // A buffer file, even one that exists in the working directory, or a path out of anywhere.
  struct WorkingDirectory {
    fs::path saved = fs::current_path();
    ~WorkingDirectory() { fs::current_path(saved); }
  } restore;
  fs::current_path(dir_.path());
  testing::WriteFile(dir_.File("tri.bin"), g.Buffer());
  ExpectRefused(ParseMesh(g.Json("tri.bin"), "upload tri.gltf", MeshFormat::kGltf), "upload tri.gltf",
                {"refused to open", "tri.bin", "in-memory"});
  ExpectRefused(ParseMesh(g.Json("../../../../etc/passwd"), "upload x.gltf", MeshFormat::kGltf), "upload x.gltf",
                {"refused to open", "etc/passwd"});
  ExpectRefused(ParseMesh(g.Json(dir_.File("tri.bin")), "upload y.gltf", MeshFormat::kGltf), "upload y.gltf",
                {"refused to open", "tri.bin"});
}

// ---- malformed files ------------------------------------------------------------

TEST_F(AssimpReaderTest, MalformedFilesAreInvalidArgumentsNamingTheFile) {
  Gltf bad_index = OneTriangle();
  bad_index.meshes[0].indices = {0, 1, 7};
  std::string bad_glb = OneTriangle().Glb();
  bad_glb.resize(bad_glb.size() - 8);  // the BIN chunk cut short; the header's length is now wrong
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"empty.gltf", ""},
      {"truncated.gltf", "{\"asset\":{\"version\":\"2.0\"},\"meshes\":["},
      {"not-json.gltf", "hello"},
      {"bad-index.gltf", bad_index.Embedded()},
      {"no-meshes.gltf", "{\"asset\":{\"version\":\"2.0\"}}"},
      {"short.glb", "glTF\x02"},
      {"cut.glb", bad_glb},
      {"text.dae", "this is not XML"},
      {"truncated.dae", "<?xml version=\"1.0\"?><COLLADA version=\"1.4.1\"><library_geometries><geometry>"},
      {"text.fbx", "hello"},
      {"text.3mf", "hello"},
      {"not-3mf.3mf", StoredZip({{"readme.txt", "hello"}})},
  };
  for (const auto& [name, bytes] : cases) {
    const std::string path = dir_.File(name);
    testing::WriteFile(path, bytes);
    SCOPED_TRACE(name);
    ExpectRefused(ReadMeshFile(path), path, {});
    ExpectRefused(ParseMesh(bytes, "upload " + name, engine::FormatFromExtension(name)), "upload " + name, {});
  }
}

TEST_F(AssimpReaderTest, ErrorsNameTheReader) {
  const std::string path = dir_.File("truncated.gltf");
  testing::WriteFile(path, "{\"asset\":{\"version\":\"2.0\"},\"meshes\":[");
  ExpectRefused(ReadMeshFile(path), path, {"glTF reader: "});
  ExpectRefused(ParseMesh("{", "upload a.dae", MeshFormat::kCollada), "upload a.dae", {"COLLADA reader: "});
}

// ---- formats, names, and the own readers --------------------------------------------

TEST(AssimpFormatsTest, NamesExtensionsAndWriting) {
  EXPECT_STREQ(MeshFormatName(MeshFormat::kGltf), "gltf");
  EXPECT_STREQ(MeshFormatName(MeshFormat::kGlb), "glb");
  EXPECT_STREQ(MeshFormatName(MeshFormat::k3mf), "3mf");
  EXPECT_STREQ(MeshFormatName(MeshFormat::kCollada), "dae");
  EXPECT_STREQ(MeshFormatName(MeshFormat::kFbx), "fbx");
  EXPECT_EQ(engine::FormatFromExtension("a/b.GLTF"), MeshFormat::kGltf);
  EXPECT_EQ(engine::FormatFromExtension("b.glb"), MeshFormat::kGlb);
  EXPECT_EQ(engine::FormatFromExtension("b.3mf"), MeshFormat::k3mf);
  EXPECT_EQ(engine::FormatFromExtension("b.Dae"), MeshFormat::kCollada);
  EXPECT_EQ(engine::FormatFromExtension("b.fbx"), MeshFormat::kFbx);
  EXPECT_EQ(engine::SniffFormat(std::string("Kaydara FBX Binary  \0\x1a\0", 23)), MeshFormat::kFbx);
  EXPECT_EQ(engine::SniffFormat("glTF but not a header"), MeshFormat::kUnknown);

  testing::TempDir dir;
  const Status s = WriteMeshFile(dir.File("cube.gltf"), testing::UnitCube());
  EXPECT_TRUE(s.IsInvalidArgument()) << s.ToString();
  EXPECT_NE(s.message().find("read only"), std::string::npos) << s.message();
  EXPECT_TRUE(WriteMeshFile(dir.File("cube.x"), testing::UnitCube(), MeshFormat::kFbx).IsInvalidArgument());

  const std::string odd = dir.File("thing.xyz");
  testing::WriteFile(odd, "hello world\n");
  ExpectRefused(ReadMeshFile(odd), odd, {"unknown mesh format", ".gltf, .glb, .3mf, .dae or .fbx"});
  // Sniffed content can only be one of the sniffed formats: the message names those alone.
  ExpectRefused(ParseMesh("hello", "upload", MeshFormat::kUnknown), "upload",
                {"unknown mesh format", "expected OFF, OBJ, PLY or STL content"});
}

// OFF, OBJ, PLY and STL keep shapedb's own readers: their file:line (or byte) messages show it.
TEST(AssimpFormatsTest, OwnFormatsNeverGoThroughAssimp) {
  testing::TempDir dir;
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"bad.off", "OFX\n3 1 0\n"},
      {"bad.obj", "v 0 0 0\nv NaN 0 0\n"},
      {"bad.ply", "plyx\n"},
      {"bad.stl", "solid a\nfacet normal 0 0 1\nouter loops\n"},
  };
  const std::vector<std::string> expected = {":1: not an OFF file", ":2: x of vertex 2 is not finite",
                                             ":1: not a PLY file", ":3: expected 'loop', found 'loops'"};
  for (std::size_t k = 0; k < cases.size(); ++k) {
    const std::string path = dir.File(cases[k].first);
    testing::WriteFile(path, cases[k].second);
    ExpectRefused(ReadMeshFile(path), path, {path + expected[k]});
  }
  // And a good file of each keeps its own format's name.
  const std::vector<std::pair<std::string, MeshFormat>> good = {
      {"c.off", MeshFormat::kOff}, {"c.obj", MeshFormat::kObj}, {"c.ply", MeshFormat::kPlyBinary},
      {"c.stl", MeshFormat::kStlBinary}};
  for (const auto& [name, format] : good) {
    ASSERT_OK(WriteMeshFile(dir.File(name), testing::UnitCube()));
    Result<ImportedMesh> m = ReadMeshFile(dir.File(name));
    ASSERT_TRUE(m.ok()) << m.status().ToString();
    EXPECT_EQ(m->info.format, format) << name;
  }
}

}  // namespace
}  // namespace shapedb
