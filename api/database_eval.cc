// Distance matrices of the matching methods that need no search: the global baselines and
// local L2 matching (§7.2.3), with targets reduced to selections of their features.
#include <algorithm>
#include <cctype>
#include <cmath>

#include <tbb/parallel_for.h>

#include "api/database_impl.h"
#include "engine/common/random.h"
#include "engine/distinction/batch_distinction.h"
#include "engine/distinction/selection.h"

namespace shapedb {
namespace {

struct ParsedMethod {
  std::string base;     // ghsd, d2, shells, local-l2
  std::string targets;  // all, distinct, random, likely
  double scale = 1.0;
};

Result<ParsedMethod> ParseMethod(std::string_view text) {
  ParsedMethod m;
  std::string name(text);
  if (const auto at = name.find('@'); at != std::string::npos) {
    try {
      m.scale = std::stod(name.substr(at + 1));
    } catch (...) {
      return Status::InvalidArgument("method '" + name + "': the scale after '@' is not a number");
    }
    name = name.substr(0, at);
  }
  if (name == "ghsd" || name == "d2" || name == "shells") {
    m.base = name;
    return m;
  }
  for (const char* t : {"distinct", "random", "likely"}) {
    if (name == std::string("local-l2-") + t) {
      m.base = "local-l2";
      m.targets = t;
      return m;
    }
  }
  if (name == "local-l2") {
    m.base = name;
    m.targets = "all";
    return m;
  }
  return Status::InvalidArgument(
      "unknown method '" + std::string(text) +
      "' (ghsd, d2, shells, local-l2, local-l2-distinct, local-l2-random, local-l2-likely, "
      "pds, pds-fast, pds-nodistinct, pds-l2, pds-scale1 and their combinations; local-l2 methods take "
      "@scale, default 1.0)");
}

}  // namespace

// "pds" with optional "-nodistinct", "-l2", "-scale1" in any combination (Table 5.2).
std::optional<PdsVariant> ParsePds(std::string_view method) {
  if (method.substr(0, 3) != "pds") return std::nullopt;
  PdsVariant v;
  std::string rest(method.substr(3));
  while (!rest.empty()) {
    if (rest.rfind("-nodistinct", 0) == 0) {
      v.distinct = false;
      rest = rest.substr(11);
    } else if (rest.rfind("-l2", 0) == 0) {
      v.params.use_rank = false;
      rest = rest.substr(3);
    } else if (rest.rfind("-fast", 0) == 0) {
      // -fast: the default 16 query features per scale; -fast<N>: N of them.
      std::size_t used = 0;
      v.fast_features = 16;
      if (rest.size() > 5 && std::isdigit(static_cast<unsigned char>(rest[5]))) {
        try {
          v.fast_features = std::stoi(rest.substr(5), &used);
        } catch (...) {
          return std::nullopt;
        }
        if (v.fast_features < 1) return std::nullopt;
      }
      rest = rest.substr(5 + used);
    } else if (rest.rfind("-scale1", 0) == 0) {
      v.scale_only = 1.0;
      rest = rest.substr(7);
    } else if (rest.rfind("-f", 0) == 0 && rest.size() > 2 && std::isdigit(static_cast<unsigned char>(rest[2]))) {
      std::size_t used = 0;
      v.max_features = std::stoi(rest.substr(2), &used);
      rest = rest.substr(2 + used);
    } else if (rest.rfind("-maxrank", 0) == 0) {
      std::size_t used = 0;
      try {
        v.params.max_rank = std::stod(rest.substr(8), &used);
      } catch (...) {
        return std::nullopt;
      }
      rest = rest.substr(8 + used);
    } else {
      return std::nullopt;
    }
  }
  return v;
}

Result<std::vector<float>> DatabaseImpl::DistanceMatrix(const std::vector<MeshId>& meshes,
                                                        std::string_view method) const {
  if (method.substr(0, 3) == "pds") {
    const std::optional<PdsVariant> v = ParsePds(method);
    if (!v)
      return Status::InvalidArgument("unknown method '" + std::string(method) +
                                     "' (pds with -fast[<N>], -nodistinct, -l2, -scale1, -f<features>, -maxrank<R>)");
    const auto snap = store_->GetSnapshot();
    SHAPEDB_ASSIGN_OR_RETURN(std::shared_ptr<const PdsIndex> index, LoadPdsIndex(snap.get()));
    if (!index->complete) return Status::FailedPrecondition("distinction is stale: run build before evaluating pds");
    return PdsDistanceMatrix(*index, meshes, *v);
  }
  SHAPEDB_ASSIGN_OR_RETURN(const ParsedMethod m, ParseMethod(method));
  const auto snap = store_->GetSnapshot();
  const std::size_t n = meshes.size();
  std::vector<float> out(n * n, 0.0f);
  if (m.base != "local-l2") {
    const storage::DescriptorKind kind = m.base == "ghsd" ? storage::DescriptorKind::kGhsd
                                         : m.base == "d2" ? storage::DescriptorKind::kD2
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
  if (it == scales.end())
    return Status::InvalidArgument("method '" + std::string(method) + "': the database has no scale " +
                                   std::to_string(m.scale));
  const auto scale = static_cast<std::uint8_t>(it - scales.begin());
  if (!pca()->state.complete)
    return Status::FailedPrecondition("local methods need compressed descriptors: run build first");
  if (m.targets != "all") {
    SHAPEDB_ASSIGN_OR_RETURN(std::optional<storage::DistinctionState> state, ReadDistinctionState(snap.get()));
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
      const std::string key = storage::ScaleMeshKey(scale, meshes[i]);
      SHAPEDB_ASSIGN_OR_RETURN(std::optional<std::string> f, store_->Get(snap.get(), storage::Family::kFeatures, key));
      SHAPEDB_ASSIGN_OR_RETURN(std::optional<std::string> d,
                               store_->Get(snap.get(), storage::Family::kDistinction, key));
      if (!f || !d) return Status::NotFound("mesh " + std::to_string(meshes[i]) + " has no selected features");
      SHAPEDB_ASSIGN_OR_RETURN(storage::FeatureRecord fr, storage::DecodeFeatures(*f));
      if (m.targets == "distinct") {
        rows = fr.indices;
      } else {
        // The comparisons keep as many features as the distinctive selection, spaced the same.
        SHAPEDB_ASSIGN_OR_RETURN(storage::SampleRecord s, store_->ReadSamples(snap.get(), meshes[i]));
        std::vector<double> priority;
        if (m.targets == "random") {
          priority = engine::RandomPriorities(points, engine::DeriveSeed(0x52414e44ull, meshes[i] * 16 + scale));
        } else {
          SHAPEDB_ASSIGN_OR_RETURN(storage::DistinctionRecord dr, storage::DecodeDistinction(*d));
          for (float l : dr.likelihood) priority.push_back(-static_cast<double>(l));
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
