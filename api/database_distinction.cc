// The analysis half of the Database: batch distinction, RTDs, likelihood models, predicted
// distinction and feature selection, computed by Build and stored per mesh and scale.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <numeric>

#include <tbb/parallel_for.h>

#include "api/database_impl.h"
#include "engine/distinction/batch_distinction.h"
#include "engine/distinction/selection.h"
#include "engine/distinction/vertex_distinction.h"
#include "engine/mesh/readers.h"
#include "storage/distinction_codec.h"

namespace shapedb {
namespace {

using Clock = std::chrono::steady_clock;

double Since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

std::int64_t NowUnixMs() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}

constexpr int kPredictionBins = 20;
constexpr double kTailQuantile = 0.05;
constexpr Eigen::Index kMaxGaussianRows = 65536;

// The histogram of mean distinction per likelihood bin (§7.1.2): regular bins from the 5%
// quantile of likelihood to its maximum, and one bin for the long low tail below.
void FitPredictor(const std::vector<double>& likelihood, const std::vector<double>& score,
                  storage::LikelihoodModel* m) {
  std::vector<double> sorted = likelihood;
  std::sort(sorted.begin(), sorted.end());
  const double lo = sorted[static_cast<std::size_t>(kTailQuantile * static_cast<double>(sorted.size() - 1))];
  const double hi = sorted.back();
  m->bin_edges.clear();
  for (int i = 0; i < kPredictionBins; ++i) m->bin_edges.push_back(lo + (hi - lo) * i / kPredictionBins);
  std::vector<double> sum(m->bin_edges.size() + 1, 0.0);
  m->bin_counts.assign(m->bin_edges.size() + 1, 0);
  for (std::size_t i = 0; i < likelihood.size(); ++i) {
    const auto bin = static_cast<std::size_t>(
        std::upper_bound(m->bin_edges.begin(), m->bin_edges.end(), likelihood[i]) - m->bin_edges.begin());
    sum[bin] += score[i];
    ++m->bin_counts[bin];
  }
  double total = 0;
  for (double v : score) total += v;
  const double overall = score.empty() ? 0.0 : total / static_cast<double>(score.size());
  m->bin_means.assign(sum.size(), overall);
  for (std::size_t b = 0; b < sum.size(); ++b) {
    if (m->bin_counts[b] > 0) m->bin_means[b] = sum[b] / static_cast<double>(m->bin_counts[b]);
  }
  // An empty bin predicts what its nearest populated neighbour does.
  for (std::size_t b = 0; b < sum.size(); ++b) {
    if (m->bin_counts[b] > 0) continue;
    for (std::size_t off = 1; off < sum.size(); ++off) {
      if (b >= off && m->bin_counts[b - off] > 0) {
        m->bin_means[b] = m->bin_means[b - off];
        break;
      }
      if (b + off < sum.size() && m->bin_counts[b + off] > 0) {
        m->bin_means[b] = m->bin_means[b + off];
        break;
      }
    }
  }
}

}  // namespace

Result<std::optional<storage::DistinctionState>> DatabaseImpl::ReadDistinctionState(
    const storage::Store::Snapshot* snap) const {
  SHAPEDB_ASSIGN_OR_RETURN(std::optional<std::string> raw,
                           store_->Get(snap, storage::Family::kModels, storage::kDistinctionStateKey));
  if (!raw) return std::optional<storage::DistinctionState>();
  SHAPEDB_ASSIGN_OR_RETURN(storage::DistinctionState s, storage::DecodeDistinctionState(*raw));
  return std::optional<storage::DistinctionState>(std::move(s));
}

Status DatabaseImpl::MarkDistinctionStale(storage::Store::Batch* batch) const {
  SHAPEDB_ASSIGN_OR_RETURN(std::optional<storage::DistinctionState> state, ReadDistinctionState(nullptr));
  if (!state || !state->complete) return Status::OK();
  state->complete = false;
  batch->Put(storage::Family::kModels, storage::kDistinctionStateKey, storage::EncodeDistinctionState(*state));
  return Status::OK();
}

void DatabaseImpl::DeleteDistinctionRecords(storage::Store::Batch* batch, MeshId id) const {
  for (std::size_t k = 0; k < config_.options.scales.size(); ++k) {
    const std::string key = storage::ScaleMeshKey(static_cast<std::uint8_t>(k), id);
    batch->Delete(storage::Family::kDistinction, key);
    batch->Delete(storage::Family::kRtd, key);
    batch->Delete(storage::Family::kFeatures, key);
    // Its maintained lists too, also when distinction is stale and nothing else is updated.
    for (int p = 0; p < config_.options.points; ++p) {
      batch->Delete(storage::Family::kReverse,
                    storage::ScaleMeshPointKey(static_cast<std::uint8_t>(k), id, static_cast<std::uint32_t>(p)));
    }
  }
}

Result<ComputedDistinction> DatabaseImpl::ComputeDistinction(const storage::Store::Snapshot* snap,
                                                             const storage::DistinctionState& state,
                                                             const std::vector<storage::LikelihoodModel>* fixed_models,
                                                             std::unique_ptr<MaintainedState>* maintainers) const {
  SHAPEDB_ASSIGN_OR_RETURN(const engine::DistinctionMetric metric, engine::ParseMetric(state.metric));
  ComputedDistinction out;
  out.state = state;
  SHAPEDB_RETURN_IF_ERROR(store_->ForEachMesh(snap, [&](const MeshInfo& m) {
    out.meshes.push_back(m);
    return Status::OK();
  }));
  const std::vector<MeshInfo>& meshes = out.meshes;
  std::map<std::string, int> class_index;
  std::vector<int> class_of_mesh;
  for (const MeshInfo& m : meshes) {
    if (m.class_name.empty()) {
      class_of_mesh.push_back(-1);
      continue;
    }
    const auto [it, inserted] = class_index.emplace(m.class_name, static_cast<int>(class_index.size()));
    class_of_mesh.push_back(it->second);
  }
  out.state.classified_meshes = static_cast<std::uint64_t>(
      std::count_if(class_of_mesh.begin(), class_of_mesh.end(), [](int c) { return c >= 0; }));
  if (out.state.classified_meshes < 2) return out;  // nothing to measure distinction against

  std::vector<storage::SampleRecord> samples;
  for (const MeshInfo& m : meshes) {
    SHAPEDB_ASSIGN_OR_RETURN(storage::SampleRecord s, store_->ReadSamples(snap, m.id));
    samples.push_back(std::move(s));
  }
  const std::size_t scales = config_.options.scales.size();
  const int points = config_.options.points;
  const bool maintained = state.maintained;
  const storage::DescriptorKind kind = storage::PcaKind(static_cast<DescriptorType>(state.descriptor_type));
  auto ms = std::make_unique<MaintainedState>();
  if (maintained) {
    ms->state = out.state;
    ms->class_ids = class_index;
    for (std::size_t i = 0; i < meshes.size(); ++i) {
      MaintainedState::MeshCache& c = ms->meshes[meshes[i].id];
      c.positions = samples[i].positions;
      c.mean_distance = samples[i].mean_distance;
      c.classified = class_of_mesh[i] >= 0;
      c.likelihood.resize(scales);
      c.predicted.resize(scales);
    }
  }
  // Per scale and mesh: the records to write.
  out.dist.assign(scales, std::vector<storage::DistinctionRecord>(meshes.size()));
  out.rtds.assign(scales, std::vector<storage::RtdRecord>(meshes.size()));
  out.features.assign(scales, std::vector<storage::FeatureRecord>(meshes.size()));
  if (maintained) out.lists.assign(scales, std::vector<std::vector<storage::RListRecord>>(meshes.size()));
  out.models.resize(scales);
  for (std::size_t k = 0; k < scales; ++k) {
    const auto scale = static_cast<std::uint8_t>(k);
    engine::DescriptorSet set;
    set.features.resize(static_cast<Eigen::Index>(meshes.size()) * points, 0);
    set.class_of_mesh = class_of_mesh;
    set.first_row.push_back(0);
    for (std::size_t i = 0; i < meshes.size(); ++i) {
      SHAPEDB_ASSIGN_OR_RETURN(storage::DescriptorBlock b, store_->ReadDescriptor(snap, kind, scale, meshes[i].id));
      if (set.features.cols() == 0) set.features.resize(set.features.rows(), b.values.cols());
      if (b.values.rows() != points || b.values.cols() != set.features.cols()) {
        return Status::Corruption(std::string("compressed ") + storage::KindName(kind) + " of mesh " +
                                  std::to_string(meshes[i].id) + " has the wrong shape");
      }
      set.features.middleRows(static_cast<Eigen::Index>(i) * points, points) = b.values;
      set.first_row.push_back(static_cast<int>((i + 1) * static_cast<std::size_t>(points)));
    }
    auto t = Clock::now();
    const Eigen::Index rows = set.features.rows();
    // Per row: the score (NaN for unclassified meshes) and, in exact mode, the RTD.
    std::vector<float> score(static_cast<std::size_t>(rows), std::nanf(""));
    engine::BatchDistinction bd;
    if (maintained) {
      index::RListOptions ro;
      ro.r = static_cast<int>(state.truncation);
      ro.metric = metric;
      auto m = std::make_unique<index::RListMaintainer>(static_cast<int>(set.features.cols()), ro);
      std::vector<index::RListMaintainer::BulkMesh> bulk;
      for (std::size_t i = 0; i < meshes.size(); ++i) {
        if (class_of_mesh[i] < 0) continue;
        const float* first = set.features.row(static_cast<Eigen::Index>(i) * points).data();
        bulk.push_back({meshes[i].id, class_of_mesh[i],
                        std::vector<float>(first, first + static_cast<std::ptrdiff_t>(points) * set.features.cols())});
      }
      SHAPEDB_RETURN_IF_ERROR(m->BuildAll(std::move(bulk)));
      for (std::size_t i = 0; i < meshes.size(); ++i) {
        if (class_of_mesh[i] < 0) continue;
        for (int p = 0; p < points; ++p) {
          score[i * static_cast<std::size_t>(points) + static_cast<std::size_t>(p)] =
              static_cast<float>(m->Score({meshes[i].id, static_cast<std::uint32_t>(p)}));
        }
      }
      ms->scales.push_back(std::move(m));
    } else {
      engine::BatchDistinctionOptions bo;
      bo.metric = metric;
      bo.truncation = static_cast<int>(state.truncation);
      SHAPEDB_ASSIGN_OR_RETURN(bd, engine::ComputeBatchDistinction(set, bo));
      score = bd.score;
    }
    out.distinction_seconds += Since(t);

    t = Clock::now();
    storage::LikelihoodModel& model = out.models[k];
    if (fixed_models != nullptr) {
      model = (*fixed_models)[k];
    } else {
      // The Gaussian of all descriptors at this scale (evenly subsampled when there are many).
      const Eigen::Index stride = std::max<Eigen::Index>(1, (rows + kMaxGaussianRows - 1) / kMaxGaussianRows);
      engine::RowMatrixXf fit_rows((rows + stride - 1) / stride, set.features.cols());
      for (Eigen::Index r = 0, o = 0; r < rows; r += stride, ++o) fit_rows.row(o) = set.features.row(r);
      model.generation = state.generation;
      SHAPEDB_ASSIGN_OR_RETURN(model.gaussian, engine::FitGaussian(fit_rows));
    }
    const Eigen::VectorXd like = model.gaussian.LogLikelihood(set.features);
    if (fixed_models == nullptr) {
      std::vector<double> train_like, train_score;
      for (Eigen::Index r = 0; r < rows; ++r) {
        const float sc = score[static_cast<std::size_t>(r)];
        if (std::isnan(sc)) continue;
        train_like.push_back(like[r]);
        train_score.push_back(sc);
      }
      FitPredictor(train_like, train_score, &model);
    }
    tbb::parallel_for(std::size_t{0}, meshes.size(), [&](std::size_t i) {
      storage::DistinctionRecord& d = out.dist[k][i];
      d.generation = state.generation;
      std::vector<double> priority(static_cast<std::size_t>(points));
      const bool labelled = class_of_mesh[i] >= 0;
      for (int p = 0; p < points; ++p) {
        const std::size_t row = i * static_cast<std::size_t>(points) + static_cast<std::size_t>(p);
        d.scores.push_back(score[row]);
        d.likelihood.push_back(static_cast<float>(like[static_cast<Eigen::Index>(row)]));
        d.predicted.push_back(static_cast<float>(model.Predict(like[static_cast<Eigen::Index>(row)])));
        priority[static_cast<std::size_t>(p)] = labelled ? score[row] : d.predicted.back();
      }
      if (maintained) {
        // Records come from the one function incremental maintenance uses too.
        MaintainedState::MeshCache& c = ms->meshes.at(meshes[i].id);
        c.likelihood[k] = d.likelihood;
        c.predicted[k] = d.predicted;
        MeshScaleRecords r = MaintainedMeshRecords(*ms->scales[k], meshes[i].id, c, k, state, points);
        out.dist[k][i] = std::move(r.dist);
        out.rtds[k][i] = std::move(r.rtd);
        out.features[k][i] = std::move(r.features);
        if (labelled) {
          for (int p = 0; p < points; ++p) {
            out.lists[k][i].push_back(
                MaintainedList(*ms->scales[k], {meshes[i].id, static_cast<std::uint32_t>(p)}, state.generation));
          }
        }
        return;
      }
      storage::RtdRecord& r = out.rtds[k][i];
      r.generation = state.generation;
      r.ranks = bd.rtd_ranks;
      if (labelled) {
        for (int p = 0; p < points; ++p) {
          const auto& row = bd.rtd[i * static_cast<std::size_t>(points) + static_cast<std::size_t>(p)];
          r.distances.insert(r.distances.end(), row.begin(), row.end());
        }
      }
      storage::FeatureRecord& f = out.features[k][i];
      f.generation = state.generation;
      f.min_length = state.min_length * samples[i].mean_distance;
      f.by_prediction = !labelled;
      f.indices =
          engine::SelectSpread(samples[i].positions, priority, f.min_length, static_cast<int>(state.max_features));
    });
    out.model_seconds += Since(t);
  }
  if (maintained) {
    ms->models = out.models;
    ms->state = out.state;
    if (maintainers != nullptr) *maintainers = std::move(ms);
  }
  return out;
}

Status DatabaseImpl::BuildDistinction(const BuildOptions& options, BuildReport* report) {
  SHAPEDB_ASSIGN_OR_RETURN(const engine::DistinctionMetric metric, engine::ParseMetric(options.distinction_metric));
  if (options.truncation < 0)
    return Status::InvalidArgument("truncation must be 0 (exact) or a positive number of meshes");
  if (!(options.min_length >= 0)) return Status::InvalidArgument("min_length must be non-negative");
  if (options.max_features < 0) return Status::InvalidArgument("max_features must be 0 (no limit) or positive");
  SHAPEDB_ASSIGN_OR_RETURN(std::optional<storage::DistinctionState> old_state, ReadDistinctionState(nullptr));
  storage::DistinctionState state;
  state.generation = (old_state ? old_state->generation : 0) + 1;
  state.metric = engine::MetricName(metric);
  state.truncation =
      static_cast<std::uint32_t>(options.maintained && options.truncation == 0 ? 128 : options.truncation);
  state.maintained = options.maintained;
  state.min_length = options.min_length;
  state.max_features = static_cast<std::uint32_t>(options.max_features);
  if (options.descriptor != DescriptorType::kHsd && options.descriptor != DescriptorType::kFsd) {
    return Status::InvalidArgument("distinction is computed on HSD or FSD descriptors");
  }
  if (options.descriptor == DescriptorType::kFsd && !config_.options.fsd) {
    return Status::FailedPrecondition("this database does not describe FSDs (created with fsd = false)");
  }
  state.descriptor_type = static_cast<std::uint8_t>(options.descriptor);
  state.pca_generation = pca()->state.generation;
  // The old in-memory state describes what this build replaces.
  maintained_.reset();
  std::unique_ptr<MaintainedState> ms;
  SHAPEDB_ASSIGN_OR_RETURN(ComputedDistinction c, ComputeDistinction(nullptr, state, nullptr, &ms));
  report->classified_meshes = c.state.classified_meshes;
  if (c.state.classified_meshes < 2) return Status::OK();
  state = c.state;
  report->distinction_seconds = c.distinction_seconds;
  report->model_seconds = c.model_seconds;
  state.seconds = c.distinction_seconds;
  const std::size_t scales = config_.options.scales.size();
  const std::vector<MeshInfo>& meshes = c.meshes;

  // Write: the models and an incomplete state (and, leaving a maintained mode or starting it
  // again, no stale R-lists), the meshes in groups, then the complete state.
  const auto write_start = Clock::now();
  {
    storage::Store::Batch batch;
    for (std::size_t k = 0; k < scales; ++k) {
      batch.Put(storage::Family::kModels, storage::LikelihoodKey(static_cast<std::uint8_t>(k)),
                storage::EncodeLikelihood(c.models[k]));
    }
    batch.Put(storage::Family::kModels, storage::kDistinctionStateKey, storage::EncodeDistinctionState(state));
    SHAPEDB_RETURN_IF_ERROR(
        store_->ForEachRaw(nullptr, storage::Family::kReverse, [&](std::string_view key, std::string_view) {
          batch.Delete(storage::Family::kReverse, key);
          return Status::OK();
        }));
    SHAPEDB_RETURN_IF_ERROR(store_->Write(batch, false));
  }
  constexpr std::size_t kGroup = 64;
  for (std::size_t g = 0; g < meshes.size(); g += kGroup) {
    storage::Store::Batch batch;
    for (std::size_t i = g; i < std::min(meshes.size(), g + kGroup); ++i) {
      for (std::size_t k = 0; k < scales; ++k) {
        const std::string key = storage::ScaleMeshKey(static_cast<std::uint8_t>(k), meshes[i].id);
        batch.Put(storage::Family::kDistinction, key, storage::EncodeDistinction(c.dist[k][i]));
        batch.Put(storage::Family::kRtd, key, storage::EncodeRtd(c.rtds[k][i]));
        batch.Put(storage::Family::kFeatures, key, storage::EncodeFeatures(c.features[k][i]));
        if (!state.maintained) continue;
        for (std::size_t p = 0; p < c.lists[k][i].size(); ++p) {
          batch.Put(
              storage::Family::kReverse,
              storage::ScaleMeshPointKey(static_cast<std::uint8_t>(k), meshes[i].id, static_cast<std::uint32_t>(p)),
              storage::EncodeRList(c.lists[k][i][p]));
        }
      }
    }
    SHAPEDB_RETURN_IF_ERROR(store_->Write(batch, false));
    if (options.progress && !options.progress(std::min(meshes.size(), g + kGroup), meshes.size())) {
      return Status::Cancelled("build cancelled while writing distinction; run it again to finish");
    }
  }
  state.complete = true;
  state.built_unix_ms = NowUnixMs();
  storage::Store::Batch last;
  last.Put(storage::Family::kModels, storage::kDistinctionStateKey, storage::EncodeDistinctionState(state));
  SHAPEDB_RETURN_IF_ERROR(store_->Write(last, true));
  report->write_seconds = Since(write_start);
  report->distinction_generation = state.generation;
  if (ms) {
    ms->state = state;
    maintained_ = std::move(ms);
    maintained_load_seconds_ = 0;
  }
  return Status::OK();
}

Result<MeshDistinction> DatabaseImpl::GetDistinction(MeshId id) const {
  const auto snap = store_->GetSnapshot();
  SHAPEDB_RETURN_IF_ERROR(store_->ReadMesh(snap.get(), id).status());
  MeshDistinction out;
  for (std::size_t k = 0; k < config_.options.scales.size(); ++k) {
    const std::string key = storage::ScaleMeshKey(static_cast<std::uint8_t>(k), id);
    SHAPEDB_ASSIGN_OR_RETURN(std::optional<std::string> d, store_->Get(snap.get(), storage::Family::kDistinction, key));
    SHAPEDB_ASSIGN_OR_RETURN(std::optional<std::string> r, store_->Get(snap.get(), storage::Family::kRtd, key));
    SHAPEDB_ASSIGN_OR_RETURN(std::optional<std::string> f, store_->Get(snap.get(), storage::Family::kFeatures, key));
    if (!d || !r || !f) return Status::NotFound("mesh " + std::to_string(id) + " has no distinction yet (run build)");
    SHAPEDB_ASSIGN_OR_RETURN(storage::DistinctionRecord dr, storage::DecodeDistinction(*d));
    SHAPEDB_ASSIGN_OR_RETURN(storage::RtdRecord rr, storage::DecodeRtd(*r));
    SHAPEDB_ASSIGN_OR_RETURN(storage::FeatureRecord fr, storage::DecodeFeatures(*f));
    ScaleDistinction s;
    s.scale = config_.options.scales[k];
    s.scores = std::move(dr.scores);
    s.likelihood = std::move(dr.likelihood);
    s.predicted = std::move(dr.predicted);
    s.selected = std::move(fr.indices);
    s.selected_by_prediction = fr.by_prediction;
    s.rtd_ranks = rr.ranks;
    const auto cols = static_cast<Eigen::Index>(rr.ranks.size());
    s.rtd = Eigen::Map<const DescriptorMatrix>(rr.distances.data(),
                                               static_cast<Eigen::Index>(rr.distances.size()) / cols, cols);
    out.generation = dr.generation;
    out.scales.push_back(std::move(s));
  }
  return out;
}

Result<DistinctionInfo> DatabaseImpl::GetDistinctionInfo() const {
  DistinctionInfo info;
  SHAPEDB_ASSIGN_OR_RETURN(std::optional<storage::DistinctionState> s, ReadDistinctionState(nullptr));
  if (!s) return info;
  info.generation = s->generation;
  info.complete = s->complete;
  info.metric = s->metric;
  info.truncation = static_cast<int>(s->truncation);
  info.classified_meshes = s->classified_meshes;
  info.seconds = s->seconds;
  info.maintained = s->maintained;
  info.descriptor = static_cast<DescriptorType>(s->descriptor_type);
  info.load_seconds = maintained_load_seconds_;
  return info;
}

Status DatabaseImpl::ExportHeatmap(MeshId id, std::size_t scale, const std::string& path) const {
  if (scale >= config_.options.scales.size()) {
    return Status::InvalidArgument("scale index " + std::to_string(scale) + " beyond the database's " +
                                   std::to_string(config_.options.scales.size()) + " scales");
  }
  SHAPEDB_ASSIGN_OR_RETURN(Mesh mesh, GetGeometry(id));
  SHAPEDB_ASSIGN_OR_RETURN(MeshDistinction d, GetDistinction(id));
  SHAPEDB_ASSIGN_OR_RETURN(StoredDescriptors s, GetDescriptors(id));
  const ScaleDistinction& sd = d.scales[scale];
  std::vector<float> scores = sd.scores;
  for (std::size_t i = 0; i < scores.size(); ++i) {
    if (std::isnan(scores[i])) scores[i] = sd.predicted[i];
  }
  const std::vector<double> per_vertex = engine::VertexDistinction(mesh, s.positions, scores, 0.1 * s.radius);
  return engine::WriteColoredPly(path, mesh, engine::HeatColors(per_vertex));
}

}  // namespace shapedb
