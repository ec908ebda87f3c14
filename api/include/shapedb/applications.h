// Applications of distinction (dissertation chapter 8): simplification that spends its faces on
// the distinctive regions of a mesh, and icons that show the most distinctive region.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "shapedb/database.h"
#include "shapedb/export.h"
#include "shapedb/mesh.h"
#include "shapedb/status.h"

SHAPEDB_API_BEGIN
namespace shapedb {

// The scale at which the applications show distinction when none is asked for (simplification,
// icons, heat maps, surface distinction): the smallest of the default scales, whose regions are
// the most local, as the dissertation's figures of chapter 8 show them.
inline constexpr double kDefaultDisplayScale = 0.25;
// The scale a front end uses when its user names none: `kDefaultDisplayScale` where the database
// has it (the default configuration), else the database's scale nearest to it (the smaller of
// two equally near). `scales` is descriptor_config().scales; 0 when it is empty.
[[nodiscard]] double DefaultDisplayScale(const std::vector<double>& scales);

enum class SimplifyWeighting : unsigned char {
  kDistinction,  // each vertex's quadric scaled by its distinction (§8.1)
  kNone,         // plain quadric error (Garland and Heckbert)
};

struct SimplifyOptions {
  // The most faces the result may have (at least 4, fewer than the mesh's); 0: use `ratio`.
  std::uint64_t faces = 0;
  // The target as a share of the mesh's faces, in (0, 1), when `faces` is 0.
  double ratio = 0;
  SimplifyWeighting weighting = SimplifyWeighting::kDistinction;
  // The scale whose distinction weights the quadrics (one of the database's scales; front ends
  // pass DefaultDisplayScale of the database's when their user names none).
  double scale = kDefaultDisplayScale;
};

struct SimplifyReport {
  std::uint64_t input_faces = 0;
  std::uint64_t target_faces = 0;
  std::uint64_t output_faces = 0;
  std::uint64_t output_vertices = 0;
  std::uint64_t collapses = 0;           // edge collapses made
  std::uint64_t split_vertices = 0;      // vertex copies that let non-manifold faces in
  bool relaxed_flip_guard = false;       // fallbacks taken, in order, while collapses could not
  bool freed_seams = false;              // reach the target: faces may turn by up to 170 degrees
                                         // (not 90); non-manifold seams may move (and tear)
  std::uint64_t dropped_components = 0;  // whole pieces removed because still no collapse could
  std::uint64_t dropped_faces = 0;       // reach the target (least area x weight first)
  std::uint64_t boundary_edges_before = 0, boundary_edges_after = 0;  // welded by position
  std::uint64_t nonmanifold_edges_before = 0, nonmanifold_edges_after = 0;
  bool predicted = false;  // the weights came from predicted distinction
  double seconds = 0;      // the simplification (not the distinction it read)
};

struct SimplifyResult {
  Mesh mesh;
  std::vector<double> vertex_distinction;  // #V of the result (empty for kNone): its vertices'
                                           // distinction before weighting
  SimplifyReport report;
};

// Simplifies a mesh (#V by 3 V, #F by 3 F; any soup: it is welded by position and non-manifold
// edges and vertices are split, so every face takes part) to at most the target's faces by
// quadric edge collapse; vertex_distinction (#V, any non-negative scores) weights the
// quadrics for kDistinction, and is ignored for kNone. The result has no degenerate or repeated
// faces; pieces that collapses cannot shrink (isolated triangles) are dropped, the least area
// times weight first, where needed to meet the target.
[[nodiscard]] Result<SimplifyResult> SimplifyMesh(const Mesh& mesh, const std::vector<double>& vertex_distinction,
                                                  const SimplifyOptions& options = {});
// A stored mesh, weighted by its stored distinction (predicted where it is unclassified).
[[nodiscard]] Result<SimplifyResult> Simplify(const Database& db, MeshId id, const SimplifyOptions& options = {});
// A mesh that is not stored, weighted by the distinction the database predicts for it (none
// is read for kNone).
[[nodiscard]] Result<SimplifyResult> Simplify(const Database& db, const Mesh& mesh,
                                              const SimplifyOptions& options = {});

struct IconOptions {
  int size = 256;        // pixels on a side, 16 to 4096
  bool heatmap = false;  // colour the surface by distinction (red distinctive, blue not)
  bool whole = false;    // the whole mesh from the thumbnail's fixed view instead of the region
  double scale = kDefaultDisplayScale;  // the scale whose most distinctive region is shown
};

struct IconReport {
  Eigen::Vector3d region_center = Eigen::Vector3d::Zero();  // the most distinctive point that can be seen
  double region_radius = 0;                                 // scale x R: what the image spans
  int region_rank = 0;  // its place by distinction (0: the most distinctive; more when those before are hidden)
  Eigen::Vector3d view_direction = Eigen::Vector3d::Zero();  // from the region toward the camera
  double visible_fraction = 0;                               // of the region's vertices, seen from the chosen direction
  bool predicted = false;                                    // the region was chosen by predicted distinction
};

// Writes a PNG icon of a stored mesh: an orthographic view whose square covers exactly the
// sphere of its most distinctive region at options.scale that can be seen (the next by
// distinction where one is hidden from every candidate view), from the direction that shows most of
// the region (nearest its outward normal among near-equals; engine/eval/icon.h states the
// heuristic), lit; or with options.whole the whole-object thumbnail.
[[nodiscard]] Status WriteIcon(const Database& db, MeshId id, const std::string& png_path,
                               const IconOptions& options = {}, IconReport* report = nullptr);
// The same for a mesh that is not stored, by predicted distinction.
[[nodiscard]] Status WriteIcon(const Database& db, const Mesh& mesh, const std::string& png_path,
                               const IconOptions& options = {}, IconReport* report = nullptr);

}  // namespace shapedb
SHAPEDB_API_END
