// glTF 2.0, GLB, 3MF, COLLADA and FBX through Assimp (Debian's libassimp 5.2). Assimp is not
// hardened against malformed input, so these formats are for trusted files (docs/formats.md);
// what can be bounded from outside is bounded here:
//  - the Importer keeps only the one loader of the named format, so a file never falls
//    through to Assimp's signature detection over its seventy other loaders (which include
//    OFF, OBJ, PLY and STL readers that must not stand in for ours);
//  - every file Assimp opens goes through GuardedIOSystem, which serves the image we already
//    hold and refuses anything outside the model's folder (everything, for an in-memory image);
//  - nothing Assimp throws crosses this file.
#include "engine/mesh/read_assimp.h"

#include <assimp/BaseImporter.h>
#include <assimp/IOStream.hpp>
#include <assimp/IOSystem.hpp>
#include <assimp/Importer.hpp>
#include <assimp/config.h>
#include <assimp/importerdesc.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include <Eigen/Core>
#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <exception>
#include <filesystem>
#include <fstream>
#include <limits>
#include <memory>
#include <optional>
#include <set>
#include <unordered_set>
#include <utility>
#include <vector>

#include "engine/mesh/mesh_builder.h"

namespace shapedb::engine {
namespace {

namespace fs = std::filesystem;

struct AssimpFormat {
  const char* extension;    // the extension Assimp chooses its loader by, without the dot
  const char* loader;       // prefix of that loader's name (aiImporterDesc::mName)
  const char* reader_name;  // what error messages call the reader
};

// The glTF 1.0 loader claims .gltf and .glb as well; only glTF 2.0 is offered, so only the
// glTF2 loader is kept (the other would parse a 2.0 file with 1.0 rules first).
std::optional<AssimpFormat> Describe(MeshFormat format) {
  switch (format) {
    case MeshFormat::kGltf: return AssimpFormat{"gltf", "glTF2 ", "glTF"};
    case MeshFormat::kGlb: return AssimpFormat{"glb", "glTF2 ", "glTF"};
    case MeshFormat::k3mf: return AssimpFormat{"3mf", "", "3MF"};
    case MeshFormat::kCollada: return AssimpFormat{"dae", "", "COLLADA"};
    case MeshFormat::kFbx: return AssimpFormat{"fbx", "", "FBX"};
    default: return std::nullopt;
  }
}

// A whole file in memory: the image the caller gave us, or a sibling file read in full.
class MemoryStream final : public Assimp::IOStream {
 public:
  explicit MemoryStream(std::string_view view) : view_(view) {}
  explicit MemoryStream(std::string owned) : owned_(std::move(owned)), view_(owned_) {}

  // Whole items only, as fread counts them.
  size_t Read(void* buffer, size_t size, size_t count) override {
    if (size == 0 || count == 0) return 0;
    const size_t n = std::min(count, (view_.size() - pos_) / size);
    if (n > 0) std::memcpy(buffer, view_.data() + pos_, n * size);
    pos_ += n * size;
    return n;
  }
  size_t Write(const void*, size_t, size_t) override { return 0; }
  // aiOrigin_END counts back from the end, as Assimp's own memory stream does (the offset is
  // unsigned); seeking past the end fails.
  aiReturn Seek(size_t offset, aiOrigin origin) override {
    size_t target = 0;
    switch (origin) {
      case aiOrigin_SET: target = offset; break;
      case aiOrigin_CUR:
        if (offset > view_.size() - pos_) return aiReturn_FAILURE;
        target = pos_ + offset;
        break;
      case aiOrigin_END:
        if (offset > view_.size()) return aiReturn_FAILURE;
        target = view_.size() - offset;
        break;
      default: return aiReturn_FAILURE;
    }
    if (target > view_.size()) return aiReturn_FAILURE;
    pos_ = target;
    return aiReturn_SUCCESS;
  }
  size_t Tell() const override { return pos_; }
  size_t FileSize() const override { return view_.size(); }
  void Flush() override {}

 private:
  std::string owned_;  // empty when view_ points into the caller's image
  std::string_view view_;
  size_t pos_ = 0;
};

// What the IO system refused or could not open; the first entry explains a failed import.
struct OpenLog {
  struct Entry {
    std::string what;     // "refused to open 'x': why" or "cannot open 'x': why"
    bool opened = false;  // Open (a file the importer wanted), not only an Exists probe
  };
  std::vector<Entry> entries;

  // The entry to report: the first Open, else the first probe; null when there is none.
  [[nodiscard]] const Entry* First() const {
    for (const Entry& e : entries) {
      if (e.opened) return &e;
    }
    return entries.empty() ? nullptr : &entries.front();
  }
  [[nodiscard]] bool AnyOpened() const {
    return std::any_of(entries.begin(), entries.end(), [](const Entry& e) { return e.opened; });
  }
};

// The only way Assimp reaches files. The model's own image is served from memory under
// main_name (the name ReadFile was given). Any other name is refused unless `folder` is set:
// then it is resolved (relative names against the working directory, as Assimp built them
// from the model's path), symbolic links followed, and it must be a regular file inside the
// folder, of at most max_bytes. The Importer owns this object; `log` outlives the Importer.
class GuardedIOSystem final : public Assimp::IOSystem {
 public:
  GuardedIOSystem(std::string main_name, std::string_view main_bytes, std::optional<fs::path> folder,
                  std::string no_folder_reason, std::uint64_t max_bytes, OpenLog* log)
      : main_name_(std::move(main_name)),
        main_bytes_(main_bytes),
        folder_(std::move(folder)),
        no_folder_reason_(std::move(no_folder_reason)),
        max_bytes_(max_bytes),
        log_(log) {}

  using Assimp::IOSystem::Exists;
  using Assimp::IOSystem::Open;

  bool Exists(const char* file) const override {
    if (file == nullptr) return false;
    try {
      if (IsMain(file)) return true;
      std::string why;
      if (Resolve(file, &why)) return true;
      log_->entries.push_back({why, false});
    } catch (...) {  // bad_alloc, filesystem_error: a file we cannot vouch for does not exist
    }
    return false;
  }

  char getOsSeparator() const override { return '/'; }

  Assimp::IOStream* Open(const char* file, const char* mode) override {
    if (file == nullptr) return nullptr;
    try {
      const std::string name(file);
      const std::string_view m = mode == nullptr ? "rb" : mode;
      if (m.find_first_of("wa+") != std::string_view::npos) {
        log_->entries.push_back({"refused to open '" + name + "' for writing", true});
        return nullptr;
      }
      if (IsMain(name)) return new MemoryStream(main_bytes_);
      std::string why;
      std::optional<fs::path> real = Resolve(name, &why);
      if (!real) {
        log_->entries.push_back({why, true});
        return nullptr;
      }
      std::ifstream in(*real, std::ios::binary);
      if (!in) {
        log_->entries.push_back({"cannot open '" + name + "': " + std::strerror(errno), true});
        return nullptr;
      }
      // Read at most one byte over the limit, so that a file grown since Resolve is caught too.
      std::string bytes;
      char buffer[1 << 16];
      while (in) {
        in.read(buffer, sizeof buffer);
        bytes.append(buffer, static_cast<std::size_t>(in.gcount()));
        if (bytes.size() > max_bytes_) {
          log_->entries.push_back({TooLarge(name, std::nullopt), true});
          return nullptr;
        }
      }
      if (in.bad()) {
        log_->entries.push_back({"cannot read '" + name + "'", true});
        return nullptr;
      }
      return new MemoryStream(std::move(bytes));
    } catch (const std::exception& e) {
      log_->entries.push_back({std::string("cannot open '") + file + "': " + e.what(), true});
    } catch (...) {
      log_->entries.push_back({std::string("cannot open '") + file + "'", true});
    }
    return nullptr;
  }

  void Close(Assimp::IOStream* stream) override { delete stream; }

  // The base class would create, change to and delete directories and files; no importer
  // needs that, and a model must not be able to.
  bool CreateDirectory(const std::string&) override { return false; }
  bool ChangeDirectory(const std::string&) override { return false; }
  bool DeleteFile(const std::string&) override { return false; }

 private:
  bool IsMain(const std::string& name) const {
    return name == main_name_ || fs::path(name).lexically_normal() == fs::path(main_name_).lexically_normal();
  }

  // `size` is the file's size, or nullopt when it grew past the limit while being read.
  std::string TooLarge(const std::string& name, std::optional<std::uintmax_t> size) const {
    return "refused to open '" + name + "': " + (size ? "its " + std::to_string(*size) : std::string("more than")) +
           " bytes exceed the limit of " + std::to_string(max_bytes_) + " (ReadMeshOptions::max_file_bytes)";
  }

  // The file `name` stands for if the policy allows it; otherwise nullopt and *why is set.
  std::optional<fs::path> Resolve(const std::string& name, std::string* why) const {
    if (!folder_) {
      *why = "refused to open '" + name + "': " + no_folder_reason_;
      return std::nullopt;
    }
    std::error_code ec;
    const fs::path absolute = fs::absolute(fs::path(name), ec).lexically_normal();
    if (ec) {
      *why = "cannot open '" + name + "': " + ec.message();
      return std::nullopt;
    }
    // Following links first: a link inside the folder that points out of it is outside.
    const fs::path real = fs::weakly_canonical(absolute, ec);
    if (ec) {
      *why = "cannot open '" + name + "': " + ec.message();
      return std::nullopt;
    }
    const auto [folder_end, unused] = std::mismatch(folder_->begin(), folder_->end(), real.begin(), real.end());
    if (folder_end != folder_->end() || real == *folder_) {
      *why = "refused to open '" + name + "': it is outside the model's folder " + folder_->string();
      return std::nullopt;
    }
    const fs::file_status status = fs::status(real, ec);
    if (ec || !fs::exists(status)) {
      *why = "cannot open '" + name + "': no such file";
      return std::nullopt;
    }
    if (!fs::is_regular_file(status)) {
      *why = "refused to open '" + name + "': not a regular file";
      return std::nullopt;
    }
    const std::uintmax_t size = fs::file_size(real, ec);
    if (ec) {
      *why = "cannot open '" + name + "': " + ec.message();
      return std::nullopt;
    }
    if (size > max_bytes_) {
      *why = TooLarge(name, size);
      return std::nullopt;
    }
    return real;
  }

  std::string main_name_;
  std::string_view main_bytes_;
  std::optional<fs::path> folder_;  // canonical; nullopt: no file but the image may be opened
  std::string no_folder_reason_;    // why, when folder_ is nullopt
  std::uint64_t max_bytes_;
  OpenLog* log_;
};

// Assimp's messages can quote the file's bytes: keep them printable, short, and naming our
// source rather than the name we gave Assimp.
std::string CleanMessage(std::string message, const std::string& main_name, std::string_view source) {
  if (!main_name.empty()) {
    for (std::size_t p = message.find(main_name); p != std::string::npos;
         p = message.find(main_name, p + source.size())) {
      message.replace(p, main_name.size(), source);
    }
  }
  while (!message.empty() && (message.back() == '\n' || message.back() == ' ')) message.pop_back();
  for (char& c : message) {
    if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) c = ' ';
  }
  constexpr std::size_t kMax = 400;
  if (message.size() > kMax) message = message.substr(0, kMax) + "...";
  return message.empty() ? "unknown error" : message;
}

// A name from the file, for a message.
std::string Name(const aiString& name) { return name.length == 0 ? std::string() : CleanMessage(name.C_Str(), "", ""); }

Eigen::Matrix4d ToEigen(const aiMatrix4x4& m) {
  Eigen::Matrix4d out;
  for (unsigned r = 0; r < 4; ++r) {
    for (unsigned c = 0; c < 4; ++c) out(r, c) = static_cast<double>(m[r][c]);
  }
  return out;
}

// Calls visit(mesh index, accumulated transform) for every mesh reference of every node, in
// depth-first order, with an explicit stack (a hostile file can nest nodes deeply).
template <typename Visit>
Status ForEachInstance(const aiScene& scene, std::string_view source, Visit&& visit) {
  if (scene.mRootNode == nullptr) return Status::OK();
  std::vector<std::pair<const aiNode*, Eigen::Matrix4d>> stack;
  stack.emplace_back(scene.mRootNode, ToEigen(scene.mRootNode->mTransformation));
  std::unordered_set<const aiNode*> seen;
  while (!stack.empty()) {
    auto [node, transform] = std::move(stack.back());
    stack.pop_back();
    // Assimp builds a tree; a node reached twice would make the walk endless.
    if (!seen.insert(node).second) {
      return Status::InvalidArgument(std::string(source) + ": the scene's node graph has a cycle");
    }
    for (unsigned k = 0; k < node->mNumMeshes; ++k) {
      const unsigned index = node->mMeshes[k];
      if (index >= scene.mNumMeshes || scene.mMeshes[index] == nullptr) {
        return Status::InvalidArgument(std::string(source) + ": node '" + Name(node->mName) + "' names mesh " +
                                       std::to_string(index) + " of " + std::to_string(scene.mNumMeshes));
      }
      SHAPEDB_RETURN_IF_ERROR(visit(index, transform));
    }
    for (unsigned c = node->mNumChildren; c-- > 0;) {  // reversed: children are visited in order
      const aiNode* child = node->mChildren[c];
      if (child != nullptr) stack.emplace_back(child, transform * ToEigen(child->mTransformation));
    }
  }
  return Status::OK();
}

std::uint64_t TriangleCount(const aiMesh& mesh) {
  std::uint64_t n = 0;
  for (unsigned f = 0; f < mesh.mNumFaces; ++f) n += mesh.mFaces[f].mNumIndices == 3;
  return n;
}

// Merges the (triangulated) scene. polygons[i] is mesh i's polygon count before triangulation.
Result<ImportedMesh> BuildMesh(const aiScene& scene, const std::vector<std::uint64_t>& polygons,
                               std::string_view source, MeshFormat format, const ReadMeshOptions& options) {
  const std::string src(source);
  // Counted before anything is built: instancing can multiply a small file's geometry.
  std::vector<std::uint64_t> triangles_of(scene.mNumMeshes, 0);
  for (unsigned i = 0; i < scene.mNumMeshes; ++i) {
    if (scene.mMeshes[i] != nullptr) triangles_of[i] = TriangleCount(*scene.mMeshes[i]);
  }
  std::uint64_t vertices = 0, triangles = 0, polygon_total = 0;
  const std::uint64_t limit = std::min<std::uint64_t>(options.max_elements, std::numeric_limits<std::int32_t>::max());
  SHAPEDB_RETURN_IF_ERROR(ForEachInstance(scene, source, [&](unsigned index, const Eigen::Matrix4d&) -> Status {
    vertices += scene.mMeshes[index]->mNumVertices;
    triangles += triangles_of[index];
    polygon_total += index < polygons.size() ? polygons[index] : 0;
    if (vertices > limit || triangles > limit) {
      return Status::InvalidArgument(src + ": the scene's mesh instances have more than " + std::to_string(limit) +
                                     (vertices > limit ? " vertices" : " triangles") +
                                     " (ReadMeshOptions::max_elements)");
    }
    return Status::OK();
  }));
  if (triangles == 0) {
    return Status::InvalidArgument(src + ": empty mesh: the scene has no triangles (points and lines are not read)");
  }

  MeshBuilder builder(source);
  builder.ReserveTriangles(triangles);
  VertexWelder welder(&builder);
  std::vector<std::int32_t> welded;
  SHAPEDB_RETURN_IF_ERROR(ForEachInstance(scene, source, [&](unsigned index, const Eigen::Matrix4d& t) -> Status {
    const aiMesh& mesh = *scene.mMeshes[index];
    // Assimp's validation has checked these; a null array would still be no geometry.
    if (mesh.mVertices == nullptr || mesh.mFaces == nullptr) return Status::OK();
    // Only corners of triangles become vertices: points and lines leave nothing behind.
    welded.assign(mesh.mNumVertices, -1);
    for (unsigned f = 0; f < mesh.mNumFaces; ++f) {
      const aiFace& face = mesh.mFaces[f];
      if (face.mNumIndices != 3 || face.mIndices == nullptr) continue;
      std::int32_t tri[3];
      for (int c = 0; c < 3; ++c) {
        const unsigned v = face.mIndices[c];
        if (v >= mesh.mNumVertices) {
          return Status::InvalidArgument(src + ": face " + std::to_string(f) + " of mesh '" + Name(mesh.mName) +
                                         "' names vertex " + std::to_string(v) + " of " +
                                         std::to_string(mesh.mNumVertices));
        }
        if (welded[v] < 0) {
          const aiVector3D& p = mesh.mVertices[v];
          const Eigen::Vector4d q =
              t * Eigen::Vector4d(static_cast<double>(p.x), static_cast<double>(p.y), static_cast<double>(p.z), 1.0);
          // An affine node transform has w = 1; a projective one is divided out.
          const Eigen::Vector3d xyz = q.w() == 1.0 ? Eigen::Vector3d(q.head<3>()) : Eigen::Vector3d(q.head<3>() / q.w());
          if (!xyz.allFinite()) {
            return Status::InvalidArgument(src + ": vertex " + std::to_string(v) + " of mesh '" + Name(mesh.mName) +
                                           "' is not finite (after its node's transform)");
          }
          welded[v] = welder.Add(xyz.x(), xyz.y(), xyz.z());
        }
        tri[c] = welded[v];
      }
      builder.AddPolygon(tri);
    }
    return Status::OK();
  }));
  Result<ImportedMesh> out = builder.Finish(format);
  if (out.ok()) out->info.polygons = polygon_total;
  return out;
}

Result<ImportedMesh> Import(std::string_view bytes, std::string_view source, MeshFormat format,
                            const AssimpFormat& desc, const ReadMeshOptions& options, const std::string* file) {
  const std::string src(source);
  // The name Assimp is given: the file's own path, so that the names it builds for the files
  // the model refers to are the ones the OS would open; with the format's extension added if
  // the file lacks it, because Assimp chooses the loader by extension. An in-memory image
  // gets a bare name, so that what it refers to is reported as written in it.
  std::string main_name;
  std::optional<fs::path> folder;
  std::string no_folder_reason;
  if (file != nullptr) {
    main_name = *file;
    std::string ext = fs::path(*file).extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(),
                   [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    if (ext != std::string(".") + desc.extension) main_name += std::string(".") + desc.extension;
    if (options.read_sibling_files) {
      std::error_code ec;
      fs::path dir = fs::weakly_canonical(fs::absolute(fs::path(*file), ec).parent_path(), ec);
      if (ec) return Status::IOError(src + ": cannot resolve the file's folder: " + ec.message());
      folder = std::move(dir);
    } else {
      no_folder_reason = "other files are off (ReadMeshOptions::read_sibling_files is false)";
    }
  } else {
    main_name = std::string("shapedb-in-memory-image.") + desc.extension;
    no_folder_reason = "an in-memory image may not open other files";
  }

  OpenLog log;
  Assimp::Importer importer;
  // Only the named format's loader stays registered (see the top of this file). Unregistered
  // loaders are ours to delete.
  std::vector<std::unique_ptr<Assimp::BaseImporter>> removed;
  bool kept = false;
  for (std::size_t i = importer.GetImporterCount(); i-- > 0;) {
    Assimp::BaseImporter* loader = importer.GetImporter(i);
    const aiImporterDesc* info = importer.GetImporterInfo(i);
    std::set<std::string> extensions;
    loader->GetExtensionList(extensions);
    const bool wanted = extensions.count(desc.extension) && info != nullptr && info->mName != nullptr &&
                        std::string_view(info->mName).starts_with(desc.loader);
    if (wanted) {
      kept = true;
      continue;
    }
    if (importer.UnregisterLoader(loader) != aiReturn_SUCCESS) {
      return Status::Internal(src + ": cannot restrict Assimp to its " + desc.reader_name + " reader");
    }
    removed.emplace_back(loader);
  }
  if (!kept) return Status::NotSupported(src + ": this Assimp has no " + desc.reader_name + " reader");

  // Geometry only: skipping what shapedb does not use also skips code that could fail on it.
  importer.SetPropertyBool(AI_CONFIG_IMPORT_FBX_READ_MATERIALS, false);
  importer.SetPropertyBool(AI_CONFIG_IMPORT_FBX_READ_TEXTURES, false);
  importer.SetPropertyBool(AI_CONFIG_IMPORT_FBX_READ_CAMERAS, false);
  importer.SetPropertyBool(AI_CONFIG_IMPORT_FBX_READ_LIGHTS, false);
  importer.SetPropertyBool(AI_CONFIG_IMPORT_FBX_READ_ANIMATIONS, false);
  importer.SetPropertyBool(AI_CONFIG_IMPORT_FBX_READ_WEIGHTS, false);
  // No stand-in meshes for scenes that only have skeletons.
  importer.SetPropertyBool(AI_CONFIG_IMPORT_NO_SKELETON_MESHES, true);
  // Coordinates as written, as with the other formats: COLLADA's up axis would rotate them.
  importer.SetPropertyBool(AI_CONFIG_IMPORT_COLLADA_IGNORE_UP_DIRECTION, true);
  importer.SetIOHandler(new GuardedIOSystem(main_name, bytes, folder, no_folder_reason, options.max_file_bytes, &log));

  const std::string reader = std::string(desc.reader_name) + " reader: ";
  const auto failure = [&]() -> Status {
    const std::string error = CleanMessage(importer.GetErrorString(), main_name, source);
    if (const OpenLog::Entry* e = log.First()) {
      return Status::InvalidArgument(src + ": " + e->what + " (" + reader + error + ")");
    }
    return Status::InvalidArgument(src + ": " + reader + error);
  };
  // Polygons are counted before Assimp triangulates them, as the other readers count them.
  const aiScene* scene = importer.ReadFile(main_name, aiProcess_ValidateDataStructure);
  if (scene == nullptr) return failure();
  // A file the importer wanted and did not get: even if it went on without it, the result
  // is not the model the file describes.
  if (log.AnyOpened()) return Status::InvalidArgument(src + ": " + log.First()->what);
  std::vector<std::uint64_t> polygons(scene->mNumMeshes, 0);
  for (unsigned i = 0; i < scene->mNumMeshes; ++i) {
    const aiMesh* mesh = scene->mMeshes[i];
    if (mesh == nullptr) continue;
    for (unsigned f = 0; f < mesh->mNumFaces; ++f) polygons[i] += mesh->mFaces[f].mNumIndices >= 3;
  }
  scene = importer.ApplyPostProcessing(aiProcess_Triangulate);
  if (scene == nullptr) return failure();
  return BuildMesh(*scene, polygons, source, format, options);
}

}  // namespace

bool IsAssimpFormat(MeshFormat format) { return Describe(format).has_value(); }

Result<ImportedMesh> ReadAssimp(std::string_view bytes, std::string_view source, MeshFormat format,
                                const ReadMeshOptions& options, const std::string* file) {
  const std::optional<AssimpFormat> desc = Describe(format);
  if (!desc) return Status::InvalidArgument(std::string(source) + ": not an Assimp format");
  if (bytes.size() > options.max_file_bytes) {
    return Status::InvalidArgument(std::string(source) + ": file of " + std::to_string(bytes.size()) +
                                   " bytes exceeds the limit of " + std::to_string(options.max_file_bytes));
  }
  // Assimp reports errors by exceptions inside and catches most of them itself; whatever
  // escapes it (bad_alloc in post-processing, a loader's own exception type) stops here.
  try {
    return Import(bytes, source, format, *desc, options, file);
  } catch (const std::bad_alloc&) {
    return Status::InvalidArgument(std::string(source) + ": " + desc->reader_name + " reader: out of memory");
  } catch (const std::exception& e) {
    return Status::InvalidArgument(std::string(source) + ": " + desc->reader_name +
                                   " reader: " + CleanMessage(e.what(), "", source));
  } catch (...) {
    return Status::InvalidArgument(std::string(source) + ": " + desc->reader_name + " reader: unknown error");
  }
}

}  // namespace shapedb::engine
