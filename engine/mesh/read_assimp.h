// The mesh formats read through Assimp: glTF 2.0 (.gltf, .glb), 3MF, COLLADA and FBX. Only
// ParseMesh and ReadMeshFile call this; OFF, OBJ, PLY and STL never reach Assimp.
#pragma once

#include <string>
#include <string_view>

#include "shapedb/mesh.h"

namespace shapedb::engine {

// True for the formats read through Assimp (kGltf, kGlb, k3mf, kCollada, kFbx).
[[nodiscard]] bool IsAssimpFormat(MeshFormat format);

// Reads an image of a glTF, GLB, 3MF, COLLADA or FBX file into one triangle mesh: every mesh
// instance of the scene's node tree placed by its node's accumulated transform, polygons
// triangulated, points and lines dropped, degenerate triangles dropped and counted, corners
// at bit-identical positions welded. `source` names the input in errors. `file` is the
// model's path when ReadMeshFile read it from disk: files the model names may then be opened
// in that file's folder (or below it) if options.read_sibling_files allows. Null means an
// in-memory image (ParseMesh), which may open no other file at all.
[[nodiscard]] Result<ImportedMesh> ReadAssimp(std::string_view bytes, std::string_view source, MeshFormat format,
                                              const ReadMeshOptions& options, const std::string* file);

}  // namespace shapedb::engine
