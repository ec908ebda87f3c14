// Mesh writers. ASCII formats print the shortest decimal that reads back to the same double,
// so a write/read round trip is exact; binary STL is float32 by definition.
#include <Eigen/Geometry>
#include <bit>
#include <cerrno>
#include <charconv>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>

#include "engine/mesh/readers.h"

namespace shapedb {
namespace {

void AppendNumber(std::string* out, double v) {
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  out->append(buf, r.ptr);
}

void AppendRaw(std::string* out, const void* p, std::size_t n) { out->append(static_cast<const char*>(p), n); }

std::string OffText(const Mesh& m) {
  std::string s = "OFF\n" + std::to_string(m.V.rows()) + " " + std::to_string(m.F.rows()) + " 0\n";
  for (Eigen::Index i = 0; i < m.V.rows(); ++i) {
    for (int a = 0; a < 3; ++a) {
      if (a) s += ' ';
      AppendNumber(&s, m.V(i, a));
    }
    s += '\n';
  }
  for (Eigen::Index f = 0; f < m.F.rows(); ++f) {
    s += "3 " + std::to_string(m.F(f, 0)) + " " + std::to_string(m.F(f, 1)) + " " + std::to_string(m.F(f, 2)) + "\n";
  }
  return s;
}

std::string ObjText(const Mesh& m) {
  std::string s = "# written by shapedb\n";
  for (Eigen::Index i = 0; i < m.V.rows(); ++i) {
    s += "v";
    for (int a = 0; a < 3; ++a) {
      s += ' ';
      AppendNumber(&s, m.V(i, a));
    }
    s += '\n';
  }
  for (Eigen::Index f = 0; f < m.F.rows(); ++f) {
    s += "f " + std::to_string(m.F(f, 0) + 1) + " " + std::to_string(m.F(f, 1) + 1) + " " +
         std::to_string(m.F(f, 2) + 1) + "\n";
  }
  return s;
}

std::string PlyText(const Mesh& m, bool binary) {
  std::string s = "ply\nformat ";
  s += binary ? "binary_little_endian" : "ascii";
  s += " 1.0\ncomment written by shapedb\nelement vertex " + std::to_string(m.V.rows()) +
       "\nproperty double x\nproperty double y\nproperty double z\nelement face " + std::to_string(m.F.rows()) +
       "\nproperty list uchar int vertex_indices\nend_header\n";
  static_assert(std::endian::native == std::endian::little, "binary writers assume little-endian");
  for (Eigen::Index i = 0; i < m.V.rows(); ++i) {
    for (int a = 0; a < 3; ++a) {
      const double v = m.V(i, a);
      if (binary) {
        AppendRaw(&s, &v, 8);
      } else {
        if (a) s += ' ';
        AppendNumber(&s, v);
      }
    }
    if (!binary) s += '\n';
  }
  for (Eigen::Index f = 0; f < m.F.rows(); ++f) {
    if (binary) {
      const unsigned char three = 3;
      AppendRaw(&s, &three, 1);
      AppendRaw(&s, m.F.row(f).data(), 12);
    } else {
      s += "3 " + std::to_string(m.F(f, 0)) + " " + std::to_string(m.F(f, 1)) + " " + std::to_string(m.F(f, 2)) + "\n";
    }
  }
  return s;
}

std::string StlText(const Mesh& m, bool binary) {
  std::string s;
  if (binary) {
    char header[80] = {};
    std::strncpy(header, "binary STL written by shapedb", sizeof header - 1);
    AppendRaw(&s, header, 80);
    const auto n = static_cast<std::uint32_t>(m.F.rows());
    AppendRaw(&s, &n, 4);
  } else {
    s = "solid shapedb\n";
  }
  for (Eigen::Index f = 0; f < m.F.rows(); ++f) {
    const Eigen::Vector3d a = m.V.row(m.F(f, 0)), b = m.V.row(m.F(f, 1)), c = m.V.row(m.F(f, 2));
    Eigen::Vector3d n = (b - a).cross(c - a);
    if (n.norm() > 0) n.normalize();
    if (binary) {
      float rec[12];
      for (int k = 0; k < 3; ++k) {
        rec[k] = static_cast<float>(n[k]);
        rec[3 + k] = static_cast<float>(a[k]);
        rec[6 + k] = static_cast<float>(b[k]);
        rec[9 + k] = static_cast<float>(c[k]);
      }
      AppendRaw(&s, rec, sizeof rec);
      const std::uint16_t attr = 0;
      AppendRaw(&s, &attr, 2);
      continue;
    }
    s += "facet normal";
    for (int k = 0; k < 3; ++k) {
      s += ' ';
      AppendNumber(&s, n[k]);
    }
    s += "\n outer loop\n";
    for (const Eigen::Vector3d* p : {&a, &b, &c}) {
      s += "  vertex";
      for (int k = 0; k < 3; ++k) {
        s += ' ';
        AppendNumber(&s, (*p)[k]);
      }
      s += '\n';
    }
    s += " endloop\nendfacet\n";
  }
  if (!binary) s += "endsolid shapedb\n";
  return s;
}

// Writes bytes beside the target and renames, so a reader never sees half a file.
Status WriteAtomically(const std::string& path, const std::string& bytes) {
  const std::string tmp = path + ".tmp-shapedb";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) return Status::IOError(path + ": cannot create: " + std::strerror(errno));
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    out.flush();
    if (!out) {
      std::error_code ignored;
      std::filesystem::remove(tmp, ignored);
      return Status::IOError(path + ": write failed: " + std::strerror(errno));
    }
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    std::filesystem::remove(tmp, ec);
    return Status::IOError(path + ": cannot rename into place: " + ec.message());
  }
  return Status::OK();
}

}  // namespace

namespace engine {

Status WriteColoredPly(const std::string& path, const Mesh& m, const std::vector<std::array<std::uint8_t, 3>>& colors) {
  if (colors.size() != static_cast<std::size_t>(m.V.rows())) {
    return Status::InvalidArgument(path + ": " + std::to_string(colors.size()) + " colours for " +
                                   std::to_string(m.V.rows()) + " vertices");
  }
  std::string s =
      "ply\nformat binary_little_endian 1.0\ncomment distinction heat map written by shapedb\nelement vertex " +
      std::to_string(m.V.rows()) +
      "\nproperty float x\nproperty float y\nproperty float z\nproperty uchar red\nproperty uchar green\n"
      "property uchar blue\nelement face " +
      std::to_string(m.F.rows()) + "\nproperty list uchar int vertex_indices\nend_header\n";
  for (Eigen::Index i = 0; i < m.V.rows(); ++i) {
    for (int a = 0; a < 3; ++a) {
      const auto v = static_cast<float>(m.V(i, a));
      AppendRaw(&s, &v, 4);
    }
    AppendRaw(&s, colors[static_cast<std::size_t>(i)].data(), 3);
  }
  for (Eigen::Index f = 0; f < m.F.rows(); ++f) {
    const unsigned char three = 3;
    AppendRaw(&s, &three, 1);
    AppendRaw(&s, m.F.row(f).data(), 12);
  }
  return WriteAtomically(path, s);
}

}  // namespace engine

Status WriteMeshFile(const std::string& path, const Mesh& mesh, MeshFormat format) {
  if (format == MeshFormat::kUnknown) format = engine::FormatFromExtension(path);
  std::string bytes;
  switch (format) {
    case MeshFormat::kOff: bytes = OffText(mesh); break;
    case MeshFormat::kObj: bytes = ObjText(mesh); break;
    case MeshFormat::kPlyAscii: bytes = PlyText(mesh, false); break;
    case MeshFormat::kPlyBinary: bytes = PlyText(mesh, true); break;
    case MeshFormat::kStlAscii: bytes = StlText(mesh, false); break;
    case MeshFormat::kStlBinary: bytes = StlText(mesh, true); break;
    case MeshFormat::kGltf:
    case MeshFormat::kGlb:
    case MeshFormat::k3mf:
    case MeshFormat::kCollada:
    case MeshFormat::kFbx:
      return Status::InvalidArgument(path + ": " + MeshFormatName(format) +
                                     " is read only: meshes are written as .off, .obj, .ply or .stl");
    case MeshFormat::kUnknown:
      return Status::InvalidArgument(path +
                                     ": cannot tell the mesh format from the extension (use .off, .obj, .ply or .stl)");
  }
  return WriteAtomically(path, bytes);
}

}  // namespace shapedb
