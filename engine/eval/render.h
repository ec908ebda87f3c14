// A small software rasterizer for thumbnails of meshes: orthographic view from a fixed
// direction, z-buffer, two-sided Lambert shading on white.
#pragma once

#include "engine/eval/image.h"
#include "shapedb/mesh.h"

namespace shapedb::engine {

// A size x size image of mesh (#V by 3 V, #F by 3 F), centred and scaled to fit.
[[nodiscard]] RgbImage RenderThumbnail(const Mesh& mesh, int size = 128);

}  // namespace shapedb::engine
