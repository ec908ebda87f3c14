// Wavefront OBJ: "v x y z [w]" and "f i[/t[/n]] ..." statements (1-based, negative =
// relative to the last vertex so far); all other statements are ignored.
#include <limits>
#include <vector>

#include "engine/mesh/mesh_builder.h"
#include "engine/mesh/readers.h"
#include "engine/mesh/text_scanner.h"

namespace shapedb::engine {

Result<ImportedMesh> ReadObj(std::string_view bytes, std::string_view source, const ReadMeshOptions& options) {
  TextScanner in(bytes, source);
  MeshBuilder builder(source);
  std::vector<std::int32_t> polygon;
  // Positive indices may in principle name vertices defined later, so their range is checked
  // at the end against the final count; remember the largest and where it was.
  std::int64_t max_index = -1;
  std::size_t max_index_line = 0;
  std::uint64_t faces = 0;
  const auto max_elements = static_cast<std::int64_t>(options.max_elements);
  while (!in.AtEnd()) {
    const std::string_view keyword = in.Next();
    if (keyword == "v") {
      double xyz[3];
      static constexpr const char* kAxis[3] = {"x", "y", "z"};
      for (int a = 0; a < 3; ++a) {
        SHAPEDB_RETURN_IF_ERROR(in.ReadDouble(
            &xyz[a], [&] { return std::string(kAxis[a]) + " of vertex " + std::to_string(builder.vertex_count() + 1); },
            /*same_line=*/true));
      }
      if (static_cast<std::int64_t>(builder.vertex_count()) >= max_elements) {
        return in.Error("more than " + std::to_string(max_elements) + " vertices");
      }
      builder.AddVertex(xyz[0], xyz[1], xyz[2]);
    } else if (keyword == "f" || keyword == "fo") {
      polygon.clear();
      const auto nv = static_cast<std::int64_t>(builder.vertex_count());
      for (std::string_view ref = in.Next(true); !ref.empty(); ref = in.Next(true)) {
        const std::string_view head = ref.substr(0, ref.find('/'));
        std::int64_t idx = 0;
        if (!ParseInt(head, &idx) || idx == 0) {
          return in.Error("face " + std::to_string(faces + 1) + " has an invalid vertex reference '" +
                          std::string(ref.substr(0, 40)) + "'");
        }
        if (idx < 0) {
          idx += nv;  // -1 is the last vertex defined so far
          if (idx < 0) {
            return in.Error("face " + std::to_string(faces + 1) + " refers to vertex " + std::string(head) +
                            " before the first vertex (" + std::to_string(nv) + " defined so far)");
          }
        } else {
          idx -= 1;
        }
        if (idx > std::numeric_limits<std::int32_t>::max() - 1) {
          return in.Error("face " + std::to_string(faces + 1) + " vertex index " + std::string(head) + " is too large");
        }
        if (idx > max_index) {
          max_index = idx;
          max_index_line = in.line();
        }
        polygon.push_back(static_cast<std::int32_t>(idx));
      }
      if (polygon.size() < 3) {
        return in.Error("face " + std::to_string(faces + 1) + " has " + std::to_string(polygon.size()) +
                        " vertices; a face needs at least 3");
      }
      ++faces;
      builder.AddPolygon(polygon);
    } else if (keyword.empty()) {
      break;
    }
    in.SkipLine();
  }
  if (max_index >= static_cast<std::int64_t>(builder.vertex_count())) {
    return Status::InvalidArgument(std::string(source) + ":" + std::to_string(max_index_line) + ": vertex index " +
                                   std::to_string(max_index + 1) + " is out of range: the file defines " +
                                   std::to_string(builder.vertex_count()) + " vertices");
  }
  return builder.Finish(MeshFormat::kObj);
}

}  // namespace shapedb::engine
