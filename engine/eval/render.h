// A small software rasterizer for thumbnails and icons of meshes: orthographic views, z-buffer,
// two-sided Lambert shading (a light over the viewer's shoulder) on white.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <vector>

#include <Eigen/Core>

#include "engine/eval/image.h"
#include "shapedb/mesh.h"

namespace shapedb::engine {

// An orthographic camera: it looks along -direction at center, and the image covers the square
// of half-side half_extent around center (world units) in the plane normal to direction.
struct View {
  Eigen::Vector3d direction = Eigen::Vector3d(1.0, 0.8, 1.3).normalized();  // toward the camera
  Eigen::Vector3d up = Eigen::Vector3d::UnitY();                            // projected to the image's up (any other
                                                                            // vector when parallel to direction)
  Eigen::Vector3d center = Eigen::Vector3d::Zero();
  double half_extent = 1;
};

// Where a world point lands: pixel coordinates (x right, y down, the image spanning [0, size))
// and depth (larger is nearer the camera).
struct Projected {
  double x = 0, y = 0, depth = 0;
};

// The camera's frame: u right, v up, w toward the camera.
struct ViewFrame {
  Eigen::Vector3d u, v, w;
};
[[nodiscard]] ViewFrame FrameOf(const View& view);
[[nodiscard]] Projected Project(const View& view, int size, const Eigen::Vector3d& p);

// The view from `direction` that shows the whole mesh centred, its projection filling 90% of
// the image's larger side.
[[nodiscard]] View FitView(const Mesh& mesh, const Eigen::Vector3d& direction = View{}.direction);

// The nearest depth on each pixel (row-major, size x size; -infinity where nothing is drawn).
[[nodiscard]] std::vector<double> DepthBuffer(const Mesh& mesh, const View& view, int size);

// A size x size image of mesh (#V by 3 V, #F by 3 F) seen by view; colors: #V per-vertex
// colours interpolated across faces, else a grey-blue.
[[nodiscard]] RgbImage RenderView(const Mesh& mesh, const View& view, int size,
                                  const std::vector<std::array<std::uint8_t, 3>>* colors = nullptr);

// A size x size image of the whole mesh from the fixed direction of View{}.
[[nodiscard]] RgbImage RenderThumbnail(const Mesh& mesh, int size = 128);

}  // namespace shapedb::engine
