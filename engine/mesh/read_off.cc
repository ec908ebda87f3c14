// OFF: "OFF" (optionally with ST/C/N prefixes), counts, one vertex per line, one polygon per
// line. Extra values on a vertex or face line (colours, normals) are ignored.
#include <limits>
#include <vector>

#include "engine/mesh/mesh_builder.h"
#include "engine/mesh/readers.h"
#include "engine/mesh/text_scanner.h"

namespace shapedb::engine {
namespace {

// True for OFF, COFF, NOFF, CNOFF, STOFF, STCNOFF, ...: the vertex lines start with x y z.
bool IsPlainOffKeyword(std::string_view k) {
  if (k.size() < 3 || k.substr(k.size() - 3) != "OFF") return false;
  k.remove_suffix(3);
  if (k.starts_with("ST")) k.remove_prefix(2);
  if (k.starts_with("C")) k.remove_prefix(1);
  if (k.starts_with("N")) k.remove_prefix(1);
  return k.empty();
}

}  // namespace

Result<ImportedMesh> ReadOff(std::string_view bytes, std::string_view source, const ReadMeshOptions& options) {
  TextScanner in(bytes, source);
  const std::string_view keyword = in.Next();
  if (keyword.empty()) return in.Truncated("expected the OFF header");
  if (!IsPlainOffKeyword(keyword)) {
    if (keyword.ends_with("OFF")) {
      return in.Error("OFF variant '" + std::string(keyword) +
                      "' is not supported (4OFF and nOFF carry non-3D coordinates)");
    }
    return in.Error("not an OFF file: the header keyword is missing");
  }
  std::int64_t nv = 0, nf = 0, ne = 0;
  // Counts may follow the keyword on its line or come on the next line.
  const std::string_view count = in.Next();
  if (count == "BINARY") return in.Error("binary OFF is not supported");
  if (count.empty()) return in.Truncated("expected the vertex count");
  if (!ParseInt(count, &nv)) return in.Error("vertex count is not an integer");
  const auto max = static_cast<std::int64_t>(options.max_elements);
  if (nv < 0 || nv > max) {
    return in.Error("vertex count is " + std::to_string(nv) + ", out of range [0, " + std::to_string(max) + "]");
  }
  SHAPEDB_RETURN_IF_ERROR(in.ReadInt(&nf, 0, max, "face count", /*same_line=*/true));
  if (!in.AtEndOfLine()) {
    SHAPEDB_RETURN_IF_ERROR(
        in.ReadInt(&ne, 0, std::numeric_limits<std::int64_t>::max(), "edge count", /*same_line=*/true));
  }
  // Smallest possible text: "0 0 0\n" per vertex and "3 0 1 2\n" per face.
  const double needed = 6.0 * static_cast<double>(nv) + 8.0 * static_cast<double>(nf) - 1;
  if (needed > static_cast<double>(in.remaining())) {
    return in.Error("header declares " + std::to_string(nv) + " vertices and " + std::to_string(nf) +
                    " faces, more than the remaining " + std::to_string(in.remaining()) +
                    " bytes of the file can hold (truncated file or wrong counts)");
  }
  in.SkipLine();

  MeshBuilder builder(source);
  builder.ReserveVertices(static_cast<std::size_t>(nv));
  builder.ReserveTriangles(static_cast<std::size_t>(nf));
  for (std::int64_t i = 0; i < nv; ++i) {
    double xyz[3];
    static constexpr const char* kAxis[3] = {"x", "y", "z"};
    for (int a = 0; a < 3; ++a) {
      if (a == 0 && in.AtEnd()) {
        return in.Truncated("expected vertex " + std::to_string(i) + " of " + std::to_string(nv));
      }
      SHAPEDB_RETURN_IF_ERROR(in.ReadDouble(
          &xyz[a], [&] { return std::string(kAxis[a]) + " of vertex " + std::to_string(i); },
          /*same_line=*/a > 0));
    }
    builder.AddVertex(xyz[0], xyz[1], xyz[2]);
    in.SkipLine();
  }
  std::vector<std::int32_t> polygon;
  for (std::int64_t f = 0; f < nf; ++f) {
    if (in.AtEnd()) {
      return in.Truncated("expected face " + std::to_string(f) + " of " + std::to_string(nf));
    }
    std::int64_t n = 0;
    SHAPEDB_RETURN_IF_ERROR(
        in.ReadInt(&n, 3, std::max<std::int64_t>(3, nv), [&] { return "vertex count of face " + std::to_string(f); }));
    polygon.resize(static_cast<std::size_t>(n));
    for (std::int64_t k = 0; k < n; ++k) {
      std::int64_t idx = 0;
      SHAPEDB_RETURN_IF_ERROR(in.ReadInt(
          &idx, 0, nv - 1, [&] { return "vertex index " + std::to_string(k) + " of face " + std::to_string(f); },
          /*same_line=*/true));
      polygon[static_cast<std::size_t>(k)] = static_cast<std::int32_t>(idx);
    }
    builder.AddPolygon(polygon);
    in.SkipLine();
  }
  if (!in.AtEnd()) {
    (void)in.Next();
    return in.Error("unexpected data after the " + std::to_string(nf) +
                    " faces declared in the header: the counts do not match the file");
  }
  return builder.Finish(MeshFormat::kOff);
}

}  // namespace shapedb::engine
