// Simplification and icons over the public API (shapedb/applications.h): the database supplies
// the surface distinction, the engine simplifies (engine/simplify) and renders (engine/eval).
#include "shapedb/applications.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <vector>

#include "engine/distinction/vertex_distinction.h"
#include "engine/eval/icon.h"
#include "engine/eval/image.h"
#include "engine/eval/render.h"
#include "engine/simplify/simplify.h"

namespace shapedb {

double DefaultDisplayScale(const std::vector<double>& scales) {
  double best = 0;
  for (const double s : scales) {
    const double d = std::abs(s - kDefaultDisplayScale), b = std::abs(best - kDefaultDisplayScale);
    if (best == 0 || d < b || (d == b && s < best)) best = s;
  }
  return best;
}

namespace {

Result<std::size_t> TargetFaces(std::size_t faces, const SimplifyOptions& o) {
  if (o.faces > 0 && o.ratio > 0) return Status::InvalidArgument("give a face count or a ratio, not both");
  if (o.faces > 0) return static_cast<std::size_t>(o.faces);
  if (o.ratio == 0) return Status::InvalidArgument("give a face count or a ratio to simplify to");
  if (!(o.ratio > 0 && o.ratio < 1)) {
    return Status::InvalidArgument("a ratio of " + std::to_string(o.ratio) + " is not in (0, 1)");
  }
  return static_cast<std::size_t>(std::floor(o.ratio * static_cast<double>(faces)));
}

// A missing distinction says what to do about it.
Status NeedsBuild(const Status& s, const std::string& what) {
  if (!s.IsNotFound()) return s;
  return Status::FailedPrecondition(what + " has no distinction yet: run build (or simplify with no weighting)");
}

}  // namespace

Result<SimplifyResult> SimplifyMesh(const Mesh& mesh, const std::vector<double>& vertex_distinction,
                                    const SimplifyOptions& options) {
  Mesh valid = mesh;
  SHAPEDB_RETURN_IF_ERROR(ValidateMesh(valid, "mesh").status());
  engine::SimplifyParams params;
  SHAPEDB_ASSIGN_OR_RETURN(params.target_faces, TargetFaces(static_cast<std::size_t>(valid.F.rows()), options));
  const bool weighted = options.weighting == SimplifyWeighting::kDistinction;
  if (weighted) {
    if (vertex_distinction.size() != static_cast<std::size_t>(valid.V.rows())) {
      return Status::InvalidArgument(
          "distinction weighting needs one score per vertex: " + std::to_string(vertex_distinction.size()) + " for " +
          std::to_string(valid.V.rows()) + " vertices");
    }
    for (double d : vertex_distinction) {
      if (!(d >= 0) || !std::isfinite(d)) return Status::InvalidArgument("vertex distinction must be finite and >= 0");
    }
    params.weighting = engine::QuadricWeighting::kDistinction;
    params.vertex_weights = engine::DistinctionWeights(vertex_distinction);
  }
  SHAPEDB_ASSIGN_OR_RETURN(engine::SimplifiedMesh s, engine::SimplifyByQuadrics(valid, params));
  SimplifyResult out;
  out.mesh = std::move(s.mesh);
  if (weighted) {
    for (int v : s.source_vertex) out.vertex_distinction.push_back(vertex_distinction[static_cast<std::size_t>(v)]);
  }
  SimplifyReport& r = out.report;
  r.input_faces = s.stats.input_faces;
  r.target_faces = params.target_faces;
  r.output_faces = s.stats.output_faces;
  r.output_vertices = s.stats.output_vertices;
  r.collapses = s.stats.collapses;
  r.split_vertices = s.stats.split_vertices;
  r.relaxed_flip_guard = s.stats.relaxed_flip_guard;
  r.freed_seams = s.stats.unlocked_seams;
  r.dropped_components = s.stats.dropped_components;
  r.dropped_faces = s.stats.dropped_faces;
  r.boundary_edges_before = s.stats.edges_before.boundary;
  r.boundary_edges_after = s.stats.edges_after.boundary;
  r.nonmanifold_edges_before = s.stats.edges_before.nonmanifold;
  r.nonmanifold_edges_after = s.stats.edges_after.nonmanifold;
  r.seconds = s.stats.seconds;
  return out;
}

Result<SimplifyResult> Simplify(const Database& db, MeshId id, const SimplifyOptions& options) {
  SHAPEDB_ASSIGN_OR_RETURN(const Mesh mesh, db.GetGeometry(id));
  if (options.weighting == SimplifyWeighting::kNone) return SimplifyMesh(mesh, {}, options);
  Result<SurfaceDistinction> d = db.GetSurfaceDistinction(id, options.scale);
  if (!d.ok()) return NeedsBuild(d.status(), "mesh " + std::to_string(id));
  SHAPEDB_ASSIGN_OR_RETURN(SimplifyResult r, SimplifyMesh(mesh, d->vertex_scores, options));
  r.report.predicted = d->predicted;
  return r;
}

Result<SimplifyResult> Simplify(const Database& db, const Mesh& mesh, const SimplifyOptions& options) {
  if (options.weighting == SimplifyWeighting::kNone) return SimplifyMesh(mesh, {}, options);
  SHAPEDB_ASSIGN_OR_RETURN(const SurfaceDistinction d, db.PredictSurfaceDistinction(mesh, options.scale));
  SHAPEDB_ASSIGN_OR_RETURN(SimplifyResult r, SimplifyMesh(mesh, d.vertex_scores, options));
  r.report.predicted = true;
  return r;
}

namespace {

// Sample points an icon tries, best first, for a region it can show (RenderIcon).
constexpr std::size_t kIconRegionTries = 16;

Status RenderIcon(const Mesh& mesh, const SurfaceDistinction* d, const std::string& png_path,
                  const IconOptions& options, IconReport* report) {
  std::vector<std::array<std::uint8_t, 3>> colors;
  if (options.heatmap) colors = engine::HeatColors(d->vertex_scores);
  const auto* colored = options.heatmap ? &colors : nullptr;
  if (options.whole)
    return engine::WritePng(png_path, engine::RenderView(mesh, engine::FitView(mesh), options.size, colored));
  if (d->point_scores.empty()) return Status::FailedPrecondition("the mesh has no sample points");
  // The most distinctive region that can be seen: the sample points by score, best first (ties
  // by index), the first whose camera sees any of the region (at most kIconRegionTries tried;
  // the best one when none of them is seen). A region can be hidden from every direction, e.g.
  // inside a part of a soup, and its icon would show only what covers it.
  std::vector<Eigen::Index> by_score(d->point_scores.size());
  std::iota(by_score.begin(), by_score.end(), Eigen::Index{0});
  std::stable_sort(by_score.begin(), by_score.end(), [&](Eigen::Index a, Eigen::Index b) {
    return d->point_scores[static_cast<std::size_t>(a)] > d->point_scores[static_cast<std::size_t>(b)];
  });
  engine::SurfaceRegion region;
  engine::IconCamera camera;
  int rank = 0;
  for (std::size_t r = 0; r < std::min(by_score.size(), kIconRegionTries); ++r) {
    engine::SurfaceRegion candidate;
    candidate.center = d->points.row(by_score[r]).transpose();
    candidate.radius = d->scale * d->radius;
    const engine::IconCamera c = engine::ChooseIconCamera(mesh, candidate, options.size);
    if (r == 0 || c.visible_fraction > 0) {
      region = candidate;
      camera = c;
      rank = static_cast<int>(r);
    }
    if (c.visible_fraction > 0) break;
  }
  if (report != nullptr) {
    report->region_center = region.center;
    report->region_radius = region.radius;
    report->region_rank = rank;
    report->view_direction = camera.view.direction;
    report->visible_fraction = camera.visible_fraction;
    report->predicted = d->predicted;
  }
  return engine::WritePng(png_path, engine::RenderView(mesh, camera.view, options.size, colored));
}

Status CheckIconOptions(const IconOptions& o) {
  if (o.size < 16 || o.size > 4096) {
    return Status::InvalidArgument("an icon of " + std::to_string(o.size) + " pixels: the size must be 16 to 4096");
  }
  return Status::OK();
}

}  // namespace

Status WriteIcon(const Database& db, MeshId id, const std::string& png_path, const IconOptions& options,
                 IconReport* report) {
  SHAPEDB_RETURN_IF_ERROR(CheckIconOptions(options));
  SHAPEDB_ASSIGN_OR_RETURN(const Mesh mesh, db.GetGeometry(id));
  if (options.whole && !options.heatmap) return RenderIcon(mesh, nullptr, png_path, options, report);
  Result<SurfaceDistinction> d = db.GetSurfaceDistinction(id, options.scale);
  if (!d.ok()) {
    if (d.status().IsNotFound()) {
      return Status::FailedPrecondition("mesh " + std::to_string(id) +
                                        " has no distinction yet: run build (or ask for the whole-object view)");
    }
    return d.status();
  }
  return RenderIcon(mesh, &*d, png_path, options, report);
}

Status WriteIcon(const Database& db, const Mesh& mesh, const std::string& png_path, const IconOptions& options,
                 IconReport* report) {
  SHAPEDB_RETURN_IF_ERROR(CheckIconOptions(options));
  Mesh valid = mesh;
  SHAPEDB_RETURN_IF_ERROR(ValidateMesh(valid, "mesh").status());
  if (options.whole && !options.heatmap) return RenderIcon(valid, nullptr, png_path, options, report);
  SHAPEDB_ASSIGN_OR_RETURN(const SurfaceDistinction d, db.PredictSurfaceDistinction(valid, options.scale));
  return RenderIcon(valid, &d, png_path, options, report);
}

}  // namespace shapedb
