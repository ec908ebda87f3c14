// The per-format mesh parsers behind shapedb::ParseMesh. Each takes the whole file image.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "shapedb/mesh.h"

namespace shapedb::engine {

[[nodiscard]] Result<ImportedMesh> ReadOff(std::string_view bytes, std::string_view source,
                                           const ReadMeshOptions& options);
[[nodiscard]] Result<ImportedMesh> ReadObj(std::string_view bytes, std::string_view source,
                                           const ReadMeshOptions& options);
// Reads ASCII and binary (either byte order) PLY.
[[nodiscard]] Result<ImportedMesh> ReadPly(std::string_view bytes, std::string_view source,
                                           const ReadMeshOptions& options);
// Reads ASCII and binary STL, welding vertices with bit-identical positions.
[[nodiscard]] Result<ImportedMesh> ReadStl(std::string_view bytes, std::string_view source,
                                           const ReadMeshOptions& options);

// The format implied by a file name's extension, or kUnknown; PLY and STL map to their
// binary variant, which their readers refine from the content.
[[nodiscard]] MeshFormat FormatFromExtension(std::string_view path);
// The format recognized from the first bytes of a file, or kUnknown. Of the Assimp formats
// only GLB (its header) and binary FBX (its magic) are recognized; ParseMesh refuses to read
// those by sniffing, ReadMeshFile reads them.
[[nodiscard]] MeshFormat SniffFormat(std::string_view bytes);

// Writes mesh as binary PLY with one RGB colour per vertex (#V colours).
[[nodiscard]] Status WriteColoredPly(const std::string& path, const Mesh& mesh,
                                     const std::vector<std::array<std::uint8_t, 3>>& colors);

}  // namespace shapedb::engine
