// Distinction on the surface of a mesh (§4.1.4): a stored mesh's own, or one predicted for a
// mesh that is not stored. Heat maps, simplification and icons all read it from here.
#include <cmath>
#include <cstdio>

#include "api/database_impl.h"
#include "engine/distinction/vertex_distinction.h"

namespace shapedb {
namespace {

// sigma of the Gaussian that maps point scores onto vertices, as a multiple of R (§4.1.4).
constexpr double kVertexSigma = 0.1;

std::string ScaleList(const std::vector<double>& scales) {
  std::string out;
  for (double s : scales) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%g", s);
    out += (out.empty() ? "" : ", ") + std::string(buf);
  }
  return out;
}

}  // namespace

Result<std::size_t> ScaleIndexOf(const std::vector<double>& scales, double scale) {
  for (std::size_t k = 0; k < scales.size(); ++k) {
    if (scales[k] == scale) return k;
  }
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", scale);
  return Status::InvalidArgument("no scale " + std::string(buf) + ": the database's scales are " + ScaleList(scales));
}

Result<std::size_t> DatabaseImpl::ScaleIndex(double scale) const { return ScaleIndexOf(config_.options.scales, scale); }

Result<SurfaceDistinction> Database::GetSurfaceDistinction(MeshId id, double scale) const {
  SHAPEDB_ASSIGN_OR_RETURN(const std::size_t k, ScaleIndexOf(descriptor_config().scales, scale));
  SHAPEDB_ASSIGN_OR_RETURN(Mesh mesh, GetGeometry(id));
  SHAPEDB_ASSIGN_OR_RETURN(MeshDistinction d, GetDistinction(id));
  SHAPEDB_ASSIGN_OR_RETURN(StoredDescriptors s, GetDescriptors(id));
  if (k >= d.scales.size()) return Status::NotFound("mesh " + std::to_string(id) + " has no distinction at that scale");
  ScaleDistinction& sd = d.scales[k];
  SurfaceDistinction out;
  out.scale = scale;
  out.radius = s.radius;
  out.points = std::move(s.positions);
  out.point_scores = std::move(sd.scores);
  for (std::size_t i = 0; i < out.point_scores.size(); ++i) {
    if (std::isnan(out.point_scores[i])) {
      out.point_scores[i] = sd.predicted[i];
      out.predicted = true;
    }
  }
  out.vertex_scores = engine::VertexDistinction(mesh, out.points, out.point_scores, kVertexSigma * out.radius);
  return out;
}

Result<SurfaceDistinction> DatabaseImpl::PredictSurfaceDistinction(const Mesh& mesh, double scale) const {
  SHAPEDB_ASSIGN_OR_RETURN(const std::size_t k, ScaleIndex(scale));
  Mesh copy = mesh;
  SHAPEDB_RETURN_IF_ERROR(ValidateMesh(copy, "mesh").status());
  const auto snap = store_->GetSnapshot();
  SHAPEDB_ASSIGN_OR_RETURN(std::shared_ptr<const FeatureSets> sets, features_.At(*snap));
  const std::shared_ptr<const PcaSet> bases = pca_.Get();
  if (!bases->state.complete || k >= sets->likelihood.size()) {
    return Status::FailedPrecondition("predicted distinction needs a built database: run build first");
  }
  const storage::PcaRecord* basis = bases->Find(sets->descriptor, k);
  if (basis == nullptr) return Status::FailedPrecondition("the PCA basis of a scale is missing: run build");
  // Only this scale's descriptors: the sample points do not depend on the scales described.
  DescriptorOptions describe = config_.options;
  describe.scales = {scale};
  describe.sd = false;
  describe.hsd = sets->descriptor != DescriptorType::kFsd;
  describe.fsd = sets->descriptor == DescriptorType::kFsd;
  SHAPEDB_ASSIGN_OR_RETURN(const ShapeDescription d, Describe(copy, describe));
  SHAPEDB_ASSIGN_OR_RETURN(const DescriptorMatrix compressed, StoredCompression(*basis, sets->descriptor, d, 0));
  const Prediction prediction = Predict(sets->likelihood[k], compressed);
  SurfaceDistinction out;
  out.scale = scale;
  out.radius = d.radius;
  out.points = d.positions;
  out.predicted = true;
  for (double p : prediction.predicted) out.point_scores.push_back(static_cast<float>(p));
  out.vertex_scores = engine::VertexDistinction(copy, out.points, out.point_scores, kVertexSigma * out.radius);
  return out;
}

}  // namespace shapedb
