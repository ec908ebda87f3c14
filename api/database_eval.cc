// DistanceMatrix (shapedb/eval.h): the leave-one-out matrices of every matching method, on one
// snapshot. Global descriptors and local L2 matching (§7.2.3, targets reduced to selections
// of their features) need no search; priority-driven search and its ablations run the query
// path's own ranking (PdsDistanceMatrix, feature_index.h).
#include <algorithm>
#include <cmath>

#include <tbb/parallel_for.h>

#include "api/database_impl.h"
#include "api/eval_methods.h"
#include "engine/common/random.h"
#include "engine/distinction/batch_distinction.h"
#include "engine/distinction/selection.h"

namespace shapedb {
namespace {

// The one database an evaluation runs on.
Result<const DatabaseImpl*> OneDatabase(const Database& db) {
  const auto* impl = dynamic_cast<const DatabaseImpl*>(&db);
  if (impl == nullptr) {
    return Status::NotSupported("evaluation runs on one database, not on a sharded one: evaluate one database of "
                                "the same meshes");
  }
  return impl;
}

}  // namespace

Result<std::vector<float>> DistanceMatrix(const Database& db, const std::vector<MeshId>& meshes,
                                          std::string_view method) {
  SHAPEDB_ASSIGN_OR_RETURN(const DatabaseImpl* impl, OneDatabase(db));
  return impl->DistanceMatrix(meshes, method);
}

Result<CrossValidationResult> CrossValidate(const Database& db, const std::vector<MeshId>& meshes,
                                            const std::vector<std::string>& classes,
                                            const std::vector<std::string>& methods,
                                            const CrossValidationOptions& options) {
  SHAPEDB_ASSIGN_OR_RETURN(const DatabaseImpl* impl, OneDatabase(db));
  return impl->CrossValidate(meshes, classes, methods, options);
}

Result<std::vector<float>> DatabaseImpl::DistanceMatrix(const std::vector<MeshId>& meshes,
                                                        std::string_view method) const {
  SHAPEDB_ASSIGN_OR_RETURN(const MatchingMethod m, ParseMatchingMethod(method));
  const auto snap = store_->GetSnapshot();
  if (m.kind == MatchingMethod::Kind::kPds) {
    SHAPEDB_ASSIGN_OR_RETURN(std::shared_ptr<const FeatureSets> sets, features_.At(*snap));
    if (!sets->complete) return Status::FailedPrecondition("distinction is stale: run build before evaluating pds");
    if (m.descriptor && *m.descriptor != sets->descriptor) {
      return Status::FailedPrecondition("method '" + std::string(method) +
                                        "' searches descriptors the stored distinction was not computed on: evaluate "
                                        "it with distinction computed in memory (CrossValidate; eval --mode maintained)");
    }
    if (!m.selection.empty()) {
      return PdsDistanceMatrix(*Reselected(*sets, SelectionOf(m)), meshes, engine::SettingsOf(m.pds));
    }
    return PdsDistanceMatrix(*sets, meshes, engine::SettingsOf(m.pds));
  }
  const std::size_t n = meshes.size();
  std::vector<float> out(n * n, 0.0f);
  if (m.kind == MatchingMethod::Kind::kGlobal) {
    const storage::DescriptorKind kind = m.global == "ghsd" ? storage::DescriptorKind::kGhsd
                                         : m.global == "d2" ? storage::DescriptorKind::kD2
                                                            : storage::DescriptorKind::kShells;
    std::vector<Eigen::VectorXf> rows(n);
    for (std::size_t i = 0; i < n; ++i) {
      SHAPEDB_ASSIGN_OR_RETURN(storage::DescriptorBlock b, store_->ReadDescriptor(snap.get(), kind, 0, meshes[i]));
      rows[i] = b.values.row(0).transpose();
    }
    tbb::parallel_for(std::size_t{0}, n, [&](std::size_t i) {
      for (std::size_t j = 0; j < n; ++j) out[i * n + j] = (rows[i] - rows[j]).norm();
    });
    return out;
  }

  const std::vector<double>& scales = config_.options.scales;
  const auto it = std::find(scales.begin(), scales.end(), m.scale);
  if (it == scales.end()) {
    return Status::InvalidArgument("method '" + std::string(method) + "': the database has no scale " +
                                   std::to_string(m.scale));
  }
  const auto scale = static_cast<std::uint8_t>(it - scales.begin());
  if (!pca_.Get()->state.complete) {
    return Status::FailedPrecondition("local methods need compressed descriptors: run build first");
  }
  if (m.targets != "all") {
    SHAPEDB_ASSIGN_OR_RETURN(std::optional<storage::DistinctionState> state, store_->ReadDistinctionState(snap.get()));
    if (!state || !state->complete) {
      return Status::FailedPrecondition("method '" + std::string(method) +
                                        "' needs current distinction: run build first");
    }
  }
  const int points = config_.options.points;
  // Every mesh's compressed HSDs at the scale, and which of its rows are targets.
  engine::DescriptorSet targets;
  engine::RowMatrixXf all(static_cast<Eigen::Index>(n) * points, 0);
  targets.first_row.push_back(0);
  std::vector<std::vector<int>> target_rows(n);
  for (std::size_t i = 0; i < n; ++i) {
    SHAPEDB_ASSIGN_OR_RETURN(storage::DescriptorBlock b,
                             store_->ReadDescriptor(snap.get(), storage::DescriptorKind::kPcaHsd, scale, meshes[i]));
    if (all.cols() == 0) all.resize(all.rows(), b.values.cols());
    all.middleRows(static_cast<Eigen::Index>(i) * points, points) = b.values;
    std::vector<int>& rows = target_rows[i];
    if (m.targets == "all") {
      rows.resize(static_cast<std::size_t>(points));
      for (int p = 0; p < points; ++p) rows[static_cast<std::size_t>(p)] = p;
    } else {
      SHAPEDB_ASSIGN_OR_RETURN(std::optional<storage::FeatureRecord> f,
                               store_->ReadFeatures(snap.get(), scale, meshes[i]));
      SHAPEDB_ASSIGN_OR_RETURN(std::optional<storage::DistinctionRecord> d,
                               store_->ReadDistinction(snap.get(), scale, meshes[i]));
      if (!f || !d) return Status::NotFound("mesh " + std::to_string(meshes[i]) + " has no selected features");
      const storage::FeatureRecord& fr = *f;
      if (m.targets == "distinct") {
        rows = fr.indices;
      } else {
        // The comparisons keep as many features as the distinctive selection, spaced the same.
        SHAPEDB_ASSIGN_OR_RETURN(storage::SampleRecord s, store_->ReadSamples(snap.get(), meshes[i]));
        std::vector<double> priority;
        if (m.targets == "random") {
          priority = RandomPriorityOf(meshes[i], scale, points);
        } else {
          for (float l : d->likelihood) priority.push_back(-static_cast<double>(l));
        }
        rows = engine::SelectSpread(s.positions, priority, fr.min_length, static_cast<int>(fr.indices.size()));
      }
    }
  }
  Eigen::Index total = 0;
  for (const std::vector<int>& rows : target_rows) total += static_cast<Eigen::Index>(rows.size());
  targets.features.resize(total, all.cols());
  Eigen::Index at = 0;
  for (std::size_t i = 0; i < n; ++i) {
    for (int row : target_rows[i]) targets.features.row(at++) = all.row(static_cast<Eigen::Index>(i) * points + row);
    targets.first_row.push_back(static_cast<int>(at));
    targets.class_of_mesh.push_back(0);
  }
  // Row q: for each of q's descriptors its nearest target descriptor in every mesh, summed.
  tbb::parallel_for(std::size_t{0}, n, [&](std::size_t q) {
    const engine::RowMatrixXf d =
        engine::MinDistanceToMeshes(targets, all.middleRows(static_cast<Eigen::Index>(q) * points, points), false);
    const Eigen::VectorXf sums = d.colwise().sum().transpose();
    for (std::size_t j = 0; j < n; ++j) out[q * n + j] = j == q ? 0.0f : sums[static_cast<Eigen::Index>(j)];
  });
  return out;
}

}  // namespace shapedb
