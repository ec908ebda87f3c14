// Priority-driven search over the database: feature sets loaded from one snapshot, queries
// by stored mesh, and the leave-one-out distance matrices of PDS and its ablations.
#include <algorithm>
#include <cmath>

#include <tbb/parallel_for.h>

#include "api/database_impl.h"
#include "engine/distinction/selection.h"
#include "engine/pds/ranking.h"
#include "engine/pds/search.h"

namespace shapedb {

Result<std::shared_ptr<const PdsIndex>> DatabaseImpl::LoadPdsIndex(const storage::Store::Snapshot* snap) const {
  SHAPEDB_ASSIGN_OR_RETURN(std::optional<storage::DistinctionState> state, ReadDistinctionState(snap));
  if (!state || state->generation == 0)
    return Status::FailedPrecondition("priority-driven search needs distinction: run build first");
  auto index = std::make_shared<PdsIndex>();
  index->complete = state->complete;
  index->descriptor = static_cast<DescriptorType>(state->descriptor_type);
  const storage::DescriptorKind kind = storage::PcaKind(index->descriptor);
  index->generation = state->generation;
  const std::size_t scales = config_.options.scales.size();
  index->scales = config_.options.scales;
  index->full.resize(scales);
  index->selected.resize(scales);
  index->priority.resize(scales);
  index->predicted.resize(scales);
  index->min_length.resize(scales);
  index->sequence = snap->sequence();
  SHAPEDB_RETURN_IF_ERROR(store_->ForEachMesh(snap, [&](const MeshInfo& m) {
    index->meshes.push_back(m);
    return Status::OK();
  }));
  for (std::size_t k = 0; k < scales; ++k) {
    index->full[k].resize(index->meshes.size());
    index->selected[k].resize(index->meshes.size());
    index->priority[k].resize(index->meshes.size());
    index->predicted[k].resize(index->meshes.size());
    index->min_length[k].resize(index->meshes.size());
  }
  // A classified mesh's lists rank the other classified meshes; a stored mapping that ends
  // before them is a maintained prefix, and its tail is extrapolated.
  const auto classified_meshes = static_cast<int>(std::count_if(
      index->meshes.begin(), index->meshes.end(), [](const MeshInfo& m) { return !m.class_name.empty(); }));
  std::vector<Status> failures(index->meshes.size());
  tbb::parallel_for(std::size_t{0}, index->meshes.size(), [&](std::size_t i) {
    const MeshInfo& m = index->meshes[i];
    Result<storage::SampleRecord> samples = store_->ReadSamples(snap, m.id);
    if (!samples.ok()) {
      failures[i] = samples.status();
      return;
    }
    const double chord = engine::MeanChordLength(samples->positions);
    for (std::size_t k = 0; k < scales; ++k) {
      const auto scale = static_cast<std::uint8_t>(k);
      const std::string key = storage::ScaleMeshKey(scale, m.id);
      Result<std::optional<std::string>> rtd = store_->Get(snap, storage::Family::kRtd, key);
      Result<std::optional<std::string>> features = store_->Get(snap, storage::Family::kFeatures, key);
      Result<std::optional<std::string>> distinction = store_->Get(snap, storage::Family::kDistinction, key);
      Result<storage::DescriptorBlock> desc = store_->ReadDescriptor(snap, kind, scale, m.id);
      if (!rtd.ok() || !features.ok() || !desc.ok() || !distinction.ok()) {
        failures[i] = !rtd.ok()        ? rtd.status()
                      : !features.ok() ? features.status()
                      : !desc.ok()     ? desc.status()
                                       : distinction.status();
        return;
      }
      if (!rtd->has_value() || !features->has_value() || !distinction->has_value())
        continue;  // inserted after the last build
      Result<storage::RtdRecord> r = storage::DecodeRtd(**rtd);
      Result<storage::FeatureRecord> f = storage::DecodeFeatures(**features);
      Result<storage::DistinctionRecord> d = storage::DecodeDistinction(**distinction);
      if (!r.ok() || !f.ok() || !d.ok()) {
        failures[i] = !r.ok() ? r.status() : !f.ok() ? f.status() : d.status();
        return;
      }
      std::vector<double>& prio = index->priority[k][i];
      for (std::size_t p = 0; p < d->scores.size(); ++p) {
        prio.push_back(std::isnan(d->scores[p]) ? d->predicted[p] : d->scores[p]);
        index->predicted[k][i].push_back(d->predicted[p]);
      }
      index->min_length[k][i] = f->min_length;
      engine::PdsFeatures all;
      all.positions = samples->positions;
      all.normals = samples->normals;
      all.descriptors = desc->values;
      all.ravg = samples->mean_distance;
      all.mean_chord = chord;
      all.center = m.stats.center;
      const std::size_t cols = r->ranks.size();
      if (r->distances.size() == cols * static_cast<std::size_t>(all.positions.rows())) {
        for (Eigen::Index p = 0; p < all.positions.rows(); ++p) {
          const float* row = r->distances.data() + static_cast<std::size_t>(p) * cols;
          all.rtd.emplace_back(r->ranks, std::vector<float>(row, row + cols),
                               m.class_name.empty() ? 0 : classified_meshes - 1);
        }
      } else {
        // An unclassified mesh has no retrieval lists of its own: it can be a target of rank
        // costs only through the query's mapping, so give it a neutral one (its query's RTD
        // then carries C_rank alone).
        all.rtd.assign(static_cast<std::size_t>(all.positions.rows()),
                       engine::RankToDifference(r->ranks, std::vector<float>(cols, 0.0f)));
      }
      all.Finish();
      index->selected[k][i] = std::make_shared<engine::PdsFeatures>(engine::SubsetFeatures(all, f->indices));
      index->full[k][i] = std::make_shared<engine::PdsFeatures>(std::move(all));
    }
  });
  for (const Status& s : failures) SHAPEDB_RETURN_IF_ERROR(s);
  index->likelihood.resize(scales);
  index->classified.resize(scales);
  for (std::size_t k = 0; k < scales; ++k) {
    SHAPEDB_ASSIGN_OR_RETURN(
        std::optional<std::string> raw,
        store_->Get(snap, storage::Family::kModels, storage::LikelihoodKey(static_cast<std::uint8_t>(k))));
    if (!raw) return Status::FailedPrecondition("the likelihood models are missing: run build");
    SHAPEDB_ASSIGN_OR_RETURN(index->likelihood[k], storage::DecodeLikelihood(*raw));
    engine::DescriptorSet& set = index->classified[k];
    set.first_row.push_back(0);
    Eigen::Index rows = 0;
    for (std::size_t i = 0; i < index->meshes.size(); ++i) {
      if (index->full[k][i] && !index->meshes[i].class_name.empty()) rows += index->full[k][i]->descriptors.rows();
    }
    for (std::size_t i = 0; i < index->meshes.size(); ++i) {
      if (index->full[k][i] && !index->meshes[i].class_name.empty()) {
        const engine::RowMatrixXf& d = index->full[k][i]->descriptors;
        if (set.features.size() == 0) set.features.resize(rows, d.cols());
        set.features.middleRows(set.first_row.back(), d.rows()) = d;
        set.first_row.push_back(set.first_row.back() + static_cast<int>(d.rows()));
        set.class_of_mesh.push_back(0);
      }
    }
  }
  return std::shared_ptr<const PdsIndex>(std::move(index));
}

int PdsIndex::Find(MeshId id) const {
  const auto it =
      std::lower_bound(meshes.begin(), meshes.end(), id, [](const MeshInfo& m, MeshId v) { return m.id < v; });
  return it != meshes.end() && it->id == id ? static_cast<int>(it - meshes.begin()) : -1;
}

Result<std::shared_ptr<const PdsIndex>> DatabaseImpl::PdsIndexAt(const storage::Store::Snapshot* snap) const {
  {
    std::lock_guard<std::mutex> lock(index_mu_);
    if (index_cache_ && index_cache_->sequence == snap->sequence()) return index_cache_;
  }
  SHAPEDB_ASSIGN_OR_RETURN(std::shared_ptr<const PdsIndex> index, LoadPdsIndex(snap));
  std::lock_guard<std::mutex> lock(index_mu_);
  if (!index_cache_ || index_cache_->sequence < index->sequence) index_cache_ = index;
  return index;
}

Result<std::vector<float>> PdsDistanceMatrix(const PdsIndex& index, const std::vector<MeshId>& meshes,
                                             const PdsVariant& v) {
  std::vector<std::size_t> pos;
  for (MeshId id : meshes) {
    const auto it =
        std::find_if(index.meshes.begin(), index.meshes.end(), [&](const MeshInfo& m) { return m.id == id; });
    if (it == index.meshes.end()) return Status::NotFound("mesh " + std::to_string(id) + " is not in the database");
    pos.push_back(static_cast<std::size_t>(it - index.meshes.begin()));
  }
  std::vector<std::size_t> scales;
  for (std::size_t k = 0; k < index.scales.size(); ++k) {
    if (v.scale_only <= 0 || index.scales[k] == v.scale_only) scales.push_back(k);
  }
  if (scales.empty()) return Status::InvalidArgument("the database has no scale " + std::to_string(v.scale_only));
  for (std::size_t k : scales) {
    for (std::size_t p : pos) {
      if (!index.full[k][p])
        return Status::FailedPrecondition("mesh " + std::to_string(index.meshes[p].id) +
                                          " has no distinction: run build");
    }
  }
  const std::size_t n = meshes.size();
  std::vector<float> out(n * n, 0.0f);
  // Targets reselected with another cap, when the variant asks for one.
  std::vector<std::vector<std::shared_ptr<const engine::PdsFeatures>>> reselected(index.scales.size());
  if (v.distinct && v.max_features >= 0) {
    for (std::size_t k : scales) {
      reselected[k].resize(n);
      for (std::size_t t = 0; t < n; ++t) {
        const engine::PdsFeatures& all = *index.full[k][pos[t]];
        const std::vector<int> rows =
            engine::SelectSpread(all.positions, index.priority[k][pos[t]], index.min_length[k][pos[t]], v.max_features);
        reselected[k][t] = std::make_shared<engine::PdsFeatures>(engine::SubsetFeatures(all, rows));
      }
    }
  }
  // Per query, every target's tally over the scales. Row q holds each target's position in q's
  // ranked list (1 = best; engine/pds/ranking.h) rather than a cost, since the order is
  // lexicographic and float costs of 1e8 would not keep it.
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 1), [&](const tbb::blocked_range<std::size_t>& range) {
    for (std::size_t qi = range.begin(); qi != range.end(); ++qi) {
      std::vector<engine::TargetTally> tallies(n);
      for (std::size_t k : scales) {
        std::vector<const engine::PdsFeatures*> targets;
        std::vector<std::size_t> which;
        for (std::size_t t = 0; t < n; ++t) {
          if (t == qi) continue;
          const engine::PdsFeatures* f = v.distinct ? index.selected[k][pos[t]].get() : index.full[k][pos[t]].get();
          if (v.distinct && v.max_features >= 0) f = reselected[k][t].get();
          targets.push_back(f);
          which.push_back(t);
        }
        engine::PdsParams p = v.params;
        p.c = static_cast<int>(targets.size());
        const engine::PdsFeatures* query = index.full[k][pos[qi]].get();
        engine::PdsFeatures fast;
        if (v.fast_features > 0) {
          const std::vector<int> rows = engine::SelectSpread(query->positions, index.predicted[k][pos[qi]],
                                                             index.min_length[k][pos[qi]], v.fast_features);
          fast = engine::SubsetFeatures(*query, rows);
          query = &fast;
        }
        const std::vector<engine::TargetMatch> r = engine::PriorityDrivenSearch(*query, targets, p);
        for (std::size_t i = 0; i < r.size(); ++i) engine::AddToTally(r[i], &tallies[which[i]]);
      }
      // The query itself ranks last, out of the way of the tie order of the others.
      tallies[qi].matched = -1;
      const std::vector<std::size_t> order = engine::RankTargets(tallies);
      for (std::size_t r = 0; r + 1 < n; ++r) out[qi * n + order[r]] = static_cast<float>(r + 1);
      out[qi * n + qi] = 0.0f;
    }
  });
  return out;
}

}  // namespace shapedb
