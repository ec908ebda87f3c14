// Entry points of mesh import: reading the file, choosing the format, dispatching.
#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>

#include "engine/mesh/read_assimp.h"
#include "engine/mesh/readers.h"
#include "shapedb/fields.h"

namespace shapedb {

// The names are fields.h's table (literals, so their data are terminated strings).
const char* MeshFormatName(MeshFormat format) { return fields::NameOf(format).data(); }

namespace engine {

MeshFormat FormatFromExtension(std::string_view path) {
  std::string ext = std::filesystem::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (ext == ".off") return MeshFormat::kOff;
  if (ext == ".obj") return MeshFormat::kObj;
  if (ext == ".ply") return MeshFormat::kPlyBinary;
  if (ext == ".stl") return MeshFormat::kStlBinary;
  if (ext == ".gltf") return MeshFormat::kGltf;
  if (ext == ".glb") return MeshFormat::kGlb;
  if (ext == ".3mf") return MeshFormat::k3mf;
  if (ext == ".dae") return MeshFormat::kCollada;
  if (ext == ".fbx") return MeshFormat::kFbx;
  return MeshFormat::kUnknown;
}

MeshFormat SniffFormat(std::string_view bytes) {
  const std::size_t p = bytes.find_first_not_of(" \t\r\n");
  if (p == std::string_view::npos) return MeshFormat::kUnknown;
  const std::string_view head = bytes.substr(p, 64);
  if (head.starts_with("ply")) return MeshFormat::kPlyBinary;
  const std::string_view first = head.substr(0, head.find_first_of(" \t\r\n"));
  if (first.ends_with("OFF")) return MeshFormat::kOff;
  std::string lower(head.substr(0, 5));
  for (char& c : lower) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (lower == "solid") return MeshFormat::kStlAscii;
  if (bytes.size() >= 84) {
    std::uint32_t count = 0;
    std::memcpy(&count, bytes.data() + 80, 4);
    if (84 + 50ull * count == bytes.size()) return MeshFormat::kStlBinary;
  }
  if (head.starts_with("v ") || head.starts_with("#") || head.starts_with("o ") || head.starts_with("g ") ||
      head.starts_with("mtllib")) {
    return MeshFormat::kObj;
  }
  // Only unmistakable magic numbers, tried after the formats above so that nothing they
  // recognized changes: a GLB header (magic, version 2, the file's own length) and binary FBX.
  if (bytes.size() >= 12 && bytes.starts_with("glTF")) {
    std::uint32_t version = 0, length = 0;
    std::memcpy(&version, bytes.data() + 4, 4);
    std::memcpy(&length, bytes.data() + 8, 4);
    if (version == 2 && length == bytes.size()) return MeshFormat::kGlb;
  }
  if (bytes.starts_with(std::string_view("Kaydara FBX Binary  \0", 21))) return MeshFormat::kFbx;
  return MeshFormat::kUnknown;
}

}  // namespace engine

namespace {

// For "unknown mesh format" messages.
constexpr const char* kFormatList = "OFF, OBJ, PLY, STL, glTF (.gltf, .glb), 3MF, COLLADA (.dae) or FBX";
constexpr const char* kExtensionList = ".off, .obj, .ply, .stl, .gltf, .glb, .3mf, .dae or .fbx";

Result<ImportedMesh> Parse(std::string_view bytes, std::string_view source, MeshFormat format,
                           const ReadMeshOptions& options, const std::string* file) {
  switch (format) {
    case MeshFormat::kOff: return engine::ReadOff(bytes, source, options);
    case MeshFormat::kObj: return engine::ReadObj(bytes, source, options);
    case MeshFormat::kPlyAscii:
    case MeshFormat::kPlyBinary: return engine::ReadPly(bytes, source, options);
    case MeshFormat::kStlAscii:
    case MeshFormat::kStlBinary: return engine::ReadStl(bytes, source, options);
    case MeshFormat::kGltf:
    case MeshFormat::kGlb:
    case MeshFormat::k3mf:
    case MeshFormat::kCollada:
    case MeshFormat::kFbx: return engine::ReadAssimp(bytes, source, format, options, file);
    case MeshFormat::kUnknown: break;
  }
  return Status::InvalidArgument(std::string(source) + ": unknown mesh format (expected " + kFormatList + ")");
}

}  // namespace

Result<ImportedMesh> ParseMesh(std::string_view bytes, std::string_view source, MeshFormat format,
                               const ReadMeshOptions& options) {
  if (format == MeshFormat::kUnknown) {
    format = engine::SniffFormat(bytes);
    // Sniffing serves untrusted bytes (the server's .ply and .stl uploads, the fuzzers): it
    // must not hand them to Assimp, which is not hardened against malformed input.
    if (engine::IsAssimpFormat(format)) {
      return Status::InvalidArgument(std::string(source) + ": the content looks like " + MeshFormatName(format) +
                                     ", which is read only when the format is named (ReadMeshOptions::format or "
                                     "ParseMesh's format), not from sniffed content");
    }
    // Only the formats sniffing recognizes can be meant here (a server upload refused for its
    // content once listed glTF, 3MF and FBX, which the server does not take).
    if (format == MeshFormat::kUnknown) {
      return Status::InvalidArgument(std::string(source) +
                                     ": unknown mesh format (expected OFF, OBJ, PLY or STL content)");
    }
  }
  return Parse(bytes, source, format, options, /*file=*/nullptr);
}

Result<ImportedMesh> ReadMeshFile(const std::string& path, const ReadMeshOptions& options) {
  std::error_code ec;
  const auto status = std::filesystem::status(path, ec);
  if (ec || !std::filesystem::exists(status)) {
    return Status::NotFound(path + ": no such file");
  }
  if (!std::filesystem::is_regular_file(status)) {
    return Status::InvalidArgument(path + ": not a regular file");
  }
  MeshFormat format = options.format;
  if (format == MeshFormat::kUnknown) format = engine::FormatFromExtension(path);
  const std::string ext = std::filesystem::path(path).extension().string();
  const auto size = std::filesystem::file_size(path, ec);
  if (ec) return Status::IOError(path + ": cannot read size: " + ec.message());
  if (size > options.max_file_bytes) {
    return Status::InvalidArgument(path + ": file of " + std::to_string(size) + " bytes exceeds the limit of " +
                                   std::to_string(options.max_file_bytes));
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) return Status::IOError(path + ": cannot open: " + std::strerror(errno));
  std::string bytes(size, '\0');
  in.read(bytes.data(), static_cast<std::streamsize>(size));
  if (static_cast<std::uint64_t>(in.gcount()) != size) {
    return Status::IOError(path + ": read " + std::to_string(in.gcount()) + " of " + std::to_string(size) + " bytes");
  }
  if (format == MeshFormat::kUnknown) {
    format = engine::SniffFormat(bytes);
    if (format == MeshFormat::kUnknown) {
      return Status::InvalidArgument(path + ": unknown mesh format (extension '" + ext + "'; expected " +
                                     kExtensionList + ")");
    }
  }
  // A local file may read its sibling files (ReadMeshOptions::read_sibling_files), and the
  // caller chose it, so a sniffed Assimp format is read here, unlike in ParseMesh.
  return Parse(bytes, path, format, options, &path);
}

}  // namespace shapedb
