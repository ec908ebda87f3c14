// Icons of a mesh's most distinctive region (§8.2): an orthographic view whose square exactly
// covers the region's sphere, from a direction chosen so that the region is seen.
#pragma once

#include <vector>

#include <Eigen/Core>

#include "engine/eval/render.h"
#include "shapedb/mesh.h"

namespace shapedb::engine {

// A region of the surface: the sphere around a sample point with the radius of its descriptor
// (scale x R).
struct SurfaceRegion {
  Eigen::Vector3d center = Eigen::Vector3d::Zero();
  double radius = 1;
};

struct IconCamera {
  View view;
  double visible_fraction = 0;  // of the region's vertices, seen (not hidden) from the view
  int candidate = 0;            // which of the candidate directions won (0: the outward normal)
};

// The share of visibility within which a direction nearer the region's outward normal is
// preferred to the most revealing one.
inline constexpr double kIconVisibilitySlack = 0.05;

// The camera of the icon of region (the image square spans center +- radius). The heuristic:
//  1. the region's outward normal n: the area-weighted mean normal of the faces with a corner
//     in the region, turned to point away from the mesh's centroid (soups are rarely
//     consistently oriented); the direction from the centroid when those normals cancel;
//  2. candidates: n; n tilted by 30 degrees toward either end of the mesh's first and second
//     principal axes (Blanz et al.: views at an angle to the major axis are preferred); and the
//     26 directions of a cube's faces, edges and corners;
//  3. each candidate is scored by the share of the region's vertices visible from it (depth
//     buffer of the whole mesh at min(size, 128) pixels); the winner is the candidate nearest n among those
//     within kIconVisibilitySlack of the best score.
// The camera is orthographic and at infinity, so it is never inside the mesh; what can hide the
// region is the rest of the mesh, which step 3 avoids.
[[nodiscard]] IconCamera ChooseIconCamera(const Mesh& mesh, const SurfaceRegion& region, int size);

// The region's vertices (within radius of its centre); the centre's nearest vertex when none.
[[nodiscard]] std::vector<Eigen::Index> RegionVertices(const Mesh& mesh, const SurfaceRegion& region);

// The share of points visible from view: inside the image and not behind the depth buffer
// (beyond a tolerance of 1% of the view's extent).
[[nodiscard]] double VisibleFraction(const Mesh& mesh, const View& view, int size,
                                     const std::vector<Eigen::Vector3d>& points);

}  // namespace shapedb::engine
