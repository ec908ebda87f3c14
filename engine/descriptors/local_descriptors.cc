// shapedb::Describe: sampling, one GEDT grid per scale, and region descriptors.
#include <cmath>

#include "engine/common/random.h"
#include "engine/common/stopwatch.h"
#include "engine/descriptors/gedt.h"
#include "engine/descriptors/region_descriptors.h"
#include "engine/descriptors/sampling.h"
#include "shapedb/descriptors.h"
#include "shapedb/fields.h"

namespace shapedb {

// The names are fields.h's tables (literals, so their data are terminated strings).
const char* DescriptorTypeName(DescriptorType type) { return fields::NameOf(type).data(); }

const char* DescriptorFrameName(DescriptorFrame frame) { return fields::NameOf(frame).data(); }

std::optional<DescriptorFrame> ParseDescriptorFrame(std::string_view name) {
  return fields::ParseEnum<DescriptorFrame>(name);
}

int DescriptorDimension(DescriptorType type) {
  switch (type) {
    case DescriptorType::kSd: return engine::kSdDim;
    case DescriptorType::kHsd: return engine::kHsdDim;
    case DescriptorType::kFsd: return engine::kFsdDim;
  }
  return 0;
}

const DescriptorMatrix& ShapeDescription::Get(DescriptorType type, std::size_t k) const {
  switch (type) {
    case DescriptorType::kSd: return sd.at(k);
    case DescriptorType::kHsd: return hsd.at(k);
    case DescriptorType::kFsd: break;
  }
  return fsd.at(k);
}

Status ValidateDescriptorOptions(const DescriptorOptions& o) {
  if (o.points < 16 || o.points > 4096) {
    return Status::InvalidArgument("descriptor points must be in [16, 4096], not " + std::to_string(o.points));
  }
  if (o.scales.empty()) return Status::InvalidArgument("at least one descriptor scale is needed");
  for (double s : o.scales) {
    if (!(s > 0 && s <= 8))
      return Status::InvalidArgument("descriptor scale " + std::to_string(s) + " is not in (0, 8]");
  }
  if (!(o.sigma_voxels >= 0.5 && o.sigma_voxels <= 16)) {
    return Status::InvalidArgument("GEDT sigma must be in [0.5, 16] voxels");
  }
  if (o.frame != DescriptorFrame::kGrid && o.frame != DescriptorFrame::kPrincipalAxes) {
    return Status::InvalidArgument("unknown descriptor frame " + std::to_string(static_cast<int>(o.frame)));
  }
  return Status::OK();
}

Result<ShapeDescription> Describe(const Mesh& mesh, const DescriptorOptions& options) {
  SHAPEDB_RETURN_IF_ERROR(ValidateDescriptorOptions(options));
  const engine::Stopwatch start;
  const engine::SurfaceSamples samples =
      engine::SampleSurface(mesh, options.points, engine::DeriveSeed(options.seed, engine::GeometryHash(mesh)));
  const double sampling = start.Seconds();
  SHAPEDB_ASSIGN_OR_RETURN(ShapeDescription d, DescribeAt(mesh, samples.positions, samples.normals, options));
  d.timing.normalize += sampling;
  d.timing.total += sampling;
  return d;
}

Result<ShapeDescription> DescribeAt(const Mesh& mesh, const PointMatrix& positions, const PointMatrix& normals,
                                    const DescriptorOptions& options) {
  DescriptorOptions checked = options;
  checked.points = 16;  // the sample count is not used here
  SHAPEDB_RETURN_IF_ERROR(ValidateDescriptorOptions(checked));
  if (positions.rows() == 0 || positions.rows() != normals.rows()) {
    return Status::InvalidArgument("DescribeAt needs as many normals as positions, and at least one point");
  }
  const engine::Stopwatch start;
  ShapeDescription d;
  SHAPEDB_ASSIGN_OR_RETURN(const MeshStats stats, ComputeMeshStats(mesh));
  d.radius = stats.radius;
  d.center = stats.center;
  d.scales = options.scales;
  d.positions = positions;
  d.normals = normals;
  double sum = 0;
  for (Eigen::Index i = 0; i < d.positions.rows(); ++i) sum += (d.positions.row(i).transpose() - stats.center).norm();
  d.mean_distance = sum / static_cast<double>(d.positions.rows());
  d.timing.normalize = start.Seconds();
  const engine::DescriptorKinds kinds{options.sd, options.hsd, options.fsd};
  if (!kinds.sd && !kinds.hsd && !kinds.fsd) {
    // Only the samples were asked for: no grid to build.
    d.timing.total = start.Seconds();
    return d;
  }
  // Margin: regions reach past the surface, where the GEDT is ~0 beyond a few sigma.
  const int margin = static_cast<int>(std::ceil(4 * options.sigma_voxels)) + 2;
  // Principal axes: x, y = the second and third, pole = the first (a cyclic order, so still a
  // rotation). The sign of each axis does not matter: |a_lm| is unchanged by z -> -z.
  Eigen::Matrix3d axes = Eigen::Matrix3d::Identity();
  if (options.frame == DescriptorFrame::kPrincipalAxes) axes << stats.axes.col(1), stats.axes.col(2), stats.axes.col(0);
  for (double scale : options.scales) {
    // The voxel is the shell spacing of this scale, so every scale sees its regions at the
    // same resolution (32 voxels of radius) and sigma means the same thing at every scale.
    const double voxel = scale * stats.radius / engine::kShellCount;
    engine::GedtTiming gt;
    const engine::GedtGrid grid = engine::ComputeGedt(mesh, voxel, options.sigma_voxels, margin, &gt);
    d.timing.rasterize += gt.rasterize;
    d.timing.edt += gt.edt;
    d.timing.gaussian += gt.gaussian;
    std::vector<Eigen::Vector3d> centers(static_cast<std::size_t>(d.positions.rows()));
    for (Eigen::Index i = 0; i < d.positions.rows(); ++i) {
      centers[static_cast<std::size_t>(i)] = (d.positions.row(i).transpose() - grid.origin) / voxel;
    }
    engine::RegionDescriptors rd;
    engine::RegionTiming rt;
    engine::DescribeRegions(grid, centers, kinds, &rd, &rt, axes);
    d.timing.sampling += rt.sampling;
    d.timing.transform += rt.transform;
    d.sd.push_back(std::move(rd.sd));
    d.hsd.push_back(std::move(rd.hsd));
    d.fsd.push_back(std::move(rd.fsd));
  }
  d.timing.total = start.Seconds();
  return d;
}

}  // namespace shapedb
