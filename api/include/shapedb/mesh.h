// Triangle meshes: the geometry shapedb stores, reads from files and describes.
#pragma once

#include <cstdint>
#include <string>

#include <Eigen/Core>

#include "shapedb/export.h"
#include "shapedb/status.h"

SHAPEDB_API_BEGIN
namespace shapedb {

// #V by 3 matrix of vertex positions, one row per vertex.
using Vertices = Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>;
// #F by 3 matrix of 0-based vertex indices, one row per triangle.
using Triangles = Eigen::Matrix<std::int32_t, Eigen::Dynamic, 3, Eigen::RowMajor>;

// A triangle soup with shared vertices; it need not be manifold, closed or connected.
struct Mesh {
  Vertices V;   // #V by 3 matrix of vertex positions
  Triangles F;  // #F by 3 matrix of vertex indices into V
};

// The mesh file formats shapedb reads and writes. OFF, OBJ, PLY and STL have shapedb's own
// readers and writers; the formats after them are read only, through Assimp, and meant for
// trusted files (docs/formats.md).
enum class MeshFormat : unsigned char {
  kUnknown = 0,
  kOff,        // Geometry Center OFF, ASCII
  kObj,        // Wavefront OBJ, ASCII
  kPlyAscii,   // Stanford PLY, ASCII
  kPlyBinary,  // Stanford PLY, binary (little- or big-endian on read; little-endian on write)
  kStlAscii,   // STL, ASCII
  kStlBinary,  // STL, binary
  kGltf,       // glTF 2.0, JSON (.gltf); read only, through Assimp
  kGlb,        // glTF 2.0, binary container (.glb); read only, through Assimp
  k3mf,        // 3D Manufacturing Format (.3mf, a zip package); read only, through Assimp
  kCollada,    // COLLADA (.dae); read only, through Assimp
  kFbx,        // Autodesk FBX, binary or ASCII (.fbx); read only, through Assimp
};

// A short lowercase name of format: "off", "obj", "ply-ascii", ..., "gltf", "glb", "3mf",
// "dae", "fbx".
[[nodiscard]] const char* MeshFormatName(MeshFormat format);

// What an import did to the file's polygons on the way to a triangle mesh.
struct ImportInfo {
  MeshFormat format = MeshFormat::kUnknown;  // the format the file was read as
  std::uint64_t polygons = 0;                // polygons (or facets) in the file
  std::uint64_t triangles = 0;               // triangles kept after fan triangulation
  std::uint64_t dropped_degenerate = 0;      // triangles dropped for repeated vertices or no area
};

// A mesh read from a file, with what the reader did to it.
struct ImportedMesh {
  Mesh mesh;
  ImportInfo info;
};

// Limits that keep a hostile or broken file from exhausting memory, and what a model may open.
struct ReadMeshOptions {
  // Files larger than this are refused before they are read; for the Assimp formats this
  // holds for every file the model opens too (a .gltf's .bin buffers).
  std::uint64_t max_file_bytes = std::uint64_t{4} << 30;
  // Header counts above this are refused before anything is allocated. For the Assimp
  // formats: the vertices, and the triangles, of all mesh instances of the scene together,
  // counted before the merged mesh is built (Assimp has parsed the file by then).
  std::uint64_t max_elements = std::uint64_t{1} << 28;
  // The format to read as; kUnknown picks it from the extension, then from the content.
  MeshFormat format = MeshFormat::kUnknown;
  // Whether a model that ReadMeshFile reads in an Assimp format (glTF, 3MF, COLLADA, FBX) may
  // open the other files it names (a .gltf's external .bin buffers) when they lie in the
  // model's own folder or below it. On by default: a .gltf with its .bin next to it is the
  // usual layout, and ReadMeshFile is meant for local, trusted files. Off, every file but
  // the model itself is refused. Files outside the model's folder (a path with ".." that
  // leaves it, an absolute path elsewhere, a symbolic link out of it) are always refused, and
  // ParseMesh never opens any file: an in-memory image is untrusted input.
  bool read_sibling_files = true;
};

// Reads a mesh file into one triangle mesh. OFF, OBJ, PLY and STL go through shapedb's own
// readers: polygons are fan-triangulated, degenerate triangles dropped and counted; any defect
// is an InvalidArgument naming file and line. glTF (.gltf, .glb), 3MF, COLLADA (.dae) and
// FBX go through Assimp, for trusted files only (docs/formats.md): every mesh instance of the
// scene is placed by its node's accumulated transform and all are merged, polygons
// triangulated, points and lines dropped, degenerate triangles dropped and counted; Assimp's
// errors and refused external files are InvalidArguments naming the file.
[[nodiscard]] Result<ImportedMesh> ReadMeshFile(const std::string& path, const ReadMeshOptions& options = {});

// Parses an in-memory file image as ReadMeshFile would; `source` names it in errors. The
// image is untrusted: an Assimp-format model that names any other file is refused, whatever
// options.read_sibling_files says. With kUnknown the format is sniffed from the content, and
// content that looks like an Assimp format is refused: those are read only when the caller
// names the format, so that untrusted bytes never reach Assimp by sniffing.
[[nodiscard]] Result<ImportedMesh> ParseMesh(std::string_view bytes, std::string_view source, MeshFormat format,
                                             const ReadMeshOptions& options = {});

// Writes mesh to path in format (kUnknown picks it from the extension: .off .obj .ply .stl,
// PLY and STL binary); coordinates are written with full double precision in ASCII formats.
// The Assimp formats are not written (InvalidArgument).
[[nodiscard]] Status WriteMeshFile(const std::string& path, const Mesh& mesh, MeshFormat format = MeshFormat::kUnknown);

// Checks that mesh is usable (finite coordinates, indices in range, positive area) and drops
// degenerate triangles from it; returns how many were dropped; errors name `source`.
[[nodiscard]] Result<std::uint64_t> ValidateMesh(Mesh& mesh, std::string_view source);

// Normalization statistics of a mesh surface (SPEC 1.2).
struct MeshStats {
  double area = 0;                                   // total surface area
  Eigen::Vector3d center = Eigen::Vector3d::Zero();  // area-weighted centre of mass of the surface
  double radius = 0;                                 // R: largest distance from center to the surface
  // 3 by 3 matrix whose columns are the principal axes (unit length, right-handed), in order
  // of decreasing variance of the surface about center.
  Eigen::Matrix3d axes = Eigen::Matrix3d::Identity();
  Eigen::Vector3d axis_variances = Eigen::Vector3d::Zero();  // variance along each axis
  Eigen::Vector3d bbox_min = Eigen::Vector3d::Zero();        // axis-aligned bounding box
  Eigen::Vector3d bbox_max = Eigen::Vector3d::Zero();
};

// Computes the statistics of a validated mesh; fails on an empty or zero-area mesh.
[[nodiscard]] Result<MeshStats> ComputeMeshStats(const Mesh& mesh);

}  // namespace shapedb
SHAPEDB_API_END
