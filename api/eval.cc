// Image writers of the public evaluation API, on top of the engine's images and renderer.
#include "engine/eval/image.h"
#include "engine/eval/render.h"
#include "shapedb/eval.h"

namespace shapedb {

Status WriteTierImage(const std::string& path, const std::vector<float>& matrix, const Classification& cla) {
  SHAPEDB_ASSIGN_OR_RETURN(const engine::RgbImage img, engine::TierImage(matrix, cla));
  return engine::WritePng(path, img);
}

Status WriteDistanceImage(const std::string& path, const std::vector<float>& matrix, const Classification& cla) {
  SHAPEDB_ASSIGN_OR_RETURN(const engine::RgbImage img, engine::DistanceImage(matrix, cla));
  return engine::WritePng(path, img);
}

Status WriteThumbnail(const std::string& path, const Mesh& mesh, int size) {
  if (size < 8 || size > 4096) return Status::InvalidArgument("thumbnail size must be in [8, 4096]");
  return engine::WritePng(path, engine::RenderThumbnail(mesh, size));
}

}  // namespace shapedb
