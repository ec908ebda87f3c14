// STL, ASCII ("solid ... facet normal ... outer loop vertex ... endloop endfacet ... endsolid")
// and binary (80-byte header, facet count, 50 bytes per facet). STL repeats every corner, so
// corners with bit-identical coordinates are welded into one vertex.
#include <algorithm>
#include <bit>
#include <cctype>
#include <cmath>
#include <cstring>
#include <vector>

#include "engine/mesh/mesh_builder.h"
#include "engine/mesh/readers.h"
#include "engine/mesh/text_scanner.h"

namespace shapedb::engine {
namespace {

// Binary STL is little-endian whatever the host.
std::uint32_t LoadLE32(const char* p) {
  const auto* u = reinterpret_cast<const unsigned char*>(p);
  return std::uint32_t{u[0]} | std::uint32_t{u[1]} << 8 | std::uint32_t{u[2]} << 16 | std::uint32_t{u[3]} << 24;
}

bool EqualsIgnoreCase(std::string_view a, std::string_view b) {
  return a.size() == b.size() && std::equal(a.begin(), a.end(), b.begin(), [](char x, char y) {
           return std::tolower(static_cast<unsigned char>(x)) == std::tolower(static_cast<unsigned char>(y));
         });
}

bool StartsWithSolid(std::string_view bytes) {
  const std::size_t p = bytes.find_first_not_of(" \t\r\n");
  return p != std::string_view::npos && bytes.size() - p >= 5 && EqualsIgnoreCase(bytes.substr(p, 5), "solid");
}

Result<ImportedMesh> ReadBinaryStl(std::string_view bytes, std::string_view source, const ReadMeshOptions& options) {
  const std::string src(source);
  if (bytes.size() < 84) {
    return Status::InvalidArgument(src +
                                   ": unexpected end of file: a binary STL needs an 84-byte header, the file has " +
                                   std::to_string(bytes.size()) + " bytes");
  }
  const std::uint32_t count = LoadLE32(bytes.data() + 80);
  const std::uint64_t needed = 84 + 50ull * count;
  if (count > options.max_elements || needed > bytes.size()) {
    return Status::InvalidArgument(src + ": byte 80: the header declares " + std::to_string(count) +
                                   " facets, which need " + std::to_string(needed) + " bytes, but the file has " +
                                   std::to_string(bytes.size()) + " (truncated file or wrong count)");
  }
  if (needed < bytes.size()) {
    return Status::InvalidArgument(src + ": byte " + std::to_string(needed) + ": " +
                                   std::to_string(bytes.size() - needed) + " bytes after the " + std::to_string(count) +
                                   " facets the header declares: the count does not match the file");
  }
  MeshBuilder builder(source);
  builder.ReserveTriangles(count);
  builder.ReserveVertices(count / 2 + 3);
  VertexWelder welder(&builder);
  std::int32_t tri[3];
  for (std::uint32_t f = 0; f < count; ++f) {
    const char* rec = bytes.data() + 84 + 50ull * f;
    for (int c = 0; c < 3; ++c) {
      float xyz[3];
      for (int a = 0; a < 3; ++a) xyz[a] = std::bit_cast<float>(LoadLE32(rec + 12 + 12 * c + 4 * a));
      for (int a = 0; a < 3; ++a) {
        if (!std::isfinite(xyz[a])) {
          return Status::InvalidArgument(src + ": byte " + std::to_string(84 + 50ull * f + 12 + 12 * c + 4 * a) +
                                         ": coordinate " + std::string(1, static_cast<char>('x' + a)) + " of corner " +
                                         std::to_string(c) + " of facet " + std::to_string(f) + " is not finite");
        }
      }
      tri[c] = welder.Add(xyz[0], xyz[1], xyz[2]);
    }
    builder.AddPolygon(tri);
  }
  return builder.Finish(MeshFormat::kStlBinary);
}

Result<ImportedMesh> ReadAsciiStl(std::string_view bytes, std::string_view source, const ReadMeshOptions& options) {
  TextScanner in(bytes, source, /*comment=*/'\0');
  MeshBuilder builder(source);
  VertexWelder welder(&builder);
  std::vector<std::int32_t> polygon;
  std::uint64_t facets = 0;
  const auto expect = [&](std::string_view word) -> Status {
    const std::string_view t = in.Next();
    if (t.empty()) return in.Truncated("expected '" + std::string(word) + "'");
    if (!EqualsIgnoreCase(t, word)) {
      return in.Error("expected '" + std::string(word) + "', found " + TextScanner::Quote(t));
    }
    return Status::OK();
  };
  SHAPEDB_RETURN_IF_ERROR(expect("solid"));
  in.SkipLine();  // the solid's name
  for (;;) {
    const std::string_view t = in.Next();
    if (t.empty()) return in.Truncated("expected 'facet' or 'endsolid'");
    if (EqualsIgnoreCase(t, "endsolid")) {
      in.SkipLine();
      if (in.AtEnd()) break;
      SHAPEDB_RETURN_IF_ERROR(expect("solid"));  // several solids in one file
      in.SkipLine();
      continue;
    }
    if (!EqualsIgnoreCase(t, "facet")) {
      return in.Error("expected 'facet' or 'endsolid', found " + TextScanner::Quote(t));
    }
    if (facets >= options.max_elements) return in.Error("too many facets");
    SHAPEDB_RETURN_IF_ERROR(expect("normal"));
    for (int a = 0; a < 3; ++a) {
      // The stored normal is recomputed from the corners, so only its syntax matters.
      const std::string_view n = in.Next();
      double ignored = 0;
      if (n.empty()) return in.Truncated("expected the normal of facet " + std::to_string(facets));
      if (!ParseDouble(n, &ignored)) {
        return in.Error("normal of facet " + std::to_string(facets) + " is not a number: " + TextScanner::Quote(n));
      }
    }
    SHAPEDB_RETURN_IF_ERROR(expect("outer"));
    SHAPEDB_RETURN_IF_ERROR(expect("loop"));
    polygon.clear();
    for (;;) {
      const std::string_view w = in.Next();
      if (w.empty()) return in.Truncated("expected 'vertex' or 'endloop'");
      if (EqualsIgnoreCase(w, "endloop")) break;
      if (!EqualsIgnoreCase(w, "vertex")) {
        return in.Error("expected 'vertex' or 'endloop', found " + TextScanner::Quote(w));
      }
      double xyz[3];
      for (int a = 0; a < 3; ++a) {
        SHAPEDB_RETURN_IF_ERROR(in.ReadDouble(&xyz[a], [&] {
          return std::string(1, static_cast<char>('x' + a)) + " of corner " + std::to_string(polygon.size()) +
                 " of facet " + std::to_string(facets);
        }));
      }
      polygon.push_back(welder.Add(xyz[0], xyz[1], xyz[2]));
    }
    if (polygon.size() < 3) {
      return in.Error("facet " + std::to_string(facets) + " has " + std::to_string(polygon.size()) +
                      " corners; a facet needs at least 3");
    }
    SHAPEDB_RETURN_IF_ERROR(expect("endfacet"));
    builder.AddPolygon(polygon);
    ++facets;
  }
  return builder.Finish(MeshFormat::kStlAscii);
}

}  // namespace

Result<ImportedMesh> ReadStl(std::string_view bytes, std::string_view source, const ReadMeshOptions& options) {
  // "solid" also starts many binary files' free-form headers; the size formula decides.
  if (bytes.size() >= 84) {
    const std::uint32_t count = LoadLE32(bytes.data() + 80);
    if (84 + 50ull * count == bytes.size()) return ReadBinaryStl(bytes, source, options);
  }
  if (StartsWithSolid(bytes)) return ReadAsciiStl(bytes, source, options);
  return ReadBinaryStl(bytes, source, options);
}

}  // namespace shapedb::engine
