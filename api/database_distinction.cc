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
  return std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::system_clock::now().time_since_epoch()).count();
}

constexpr int kPredictionBins = 20;
constexpr double kTailQuantile = 0.05;
constexpr Eigen::Index kMaxGaussianRows = 65536;

// The histogram of mean distinction per likelihood bin (§7.1.2): regular bins from the 5%
// quantile of likelihood to its maximum, and one bin for the long low tail below.
void FitPredictor(const std::vector<double>& likelihood, const std::vector<double>& score, storage::LikelihoodModel* m) {
  std::vector<double> sorted = likelihood;
  std::sort(sorted.begin(), sorted.end());
  const double lo = sorted[static_cast<std::size_t>(kTailQuantile * static_cast<double>(sorted.size() - 1))];
  const double hi = sorted.back();
  m->bin_edges.clear();
  for (int i = 0; i < kPredictionBins; ++i) m->bin_edges.push_back(lo + (hi - lo) * i / kPredictionBins);
  std::vector<double> sum(m->bin_edges.size() + 1, 0.0);
  m->bin_counts.assign(m->bin_edges.size() + 1, 0);
  for (std::size_t i = 0; i < likelihood.size(); ++i) {
    const auto bin = static_cast<std::size_t>(std::upper_bound(m->bin_edges.begin(), m->bin_edges.end(), likelihood[i]) -
                                              m->bin_edges.begin());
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

Result<std::optional<storage::DistinctionState>> DatabaseImpl::ReadDistinctionState(const storage::Store::Snapshot* snap) const {
  SHAPEDB_ASSIGN_OR_RETURN(std::optional<std::string> raw, store_->Get(snap, storage::Family::kModels, storage::kDistinctionStateKey));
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
  }
}

Status DatabaseImpl::BuildDistinction(const BuildOptions& options, BuildReport* report) {
  SHAPEDB_ASSIGN_OR_RETURN(const engine::DistinctionMetric metric, engine::ParseMetric(options.distinction_metric));
  if (options.truncation < 0) return Status::InvalidArgument("truncation must be 0 (exact) or a positive number of meshes");
  if (!(options.min_length >= 0)) return Status::InvalidArgument("min_length must be non-negative");
  if (options.max_features < 0) return Status::InvalidArgument("max_features must be 0 (no limit) or positive");
  const auto start = Clock::now();
  std::vector<MeshInfo> meshes;
  SHAPEDB_RETURN_IF_ERROR(store_->ForEachMesh(nullptr, [&](const MeshInfo& m) {
    meshes.push_back(m);
    return Status::OK();
  }));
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
  const auto classified = static_cast<std::uint64_t>(std::count_if(class_of_mesh.begin(), class_of_mesh.end(), [](int c) { return c >= 0; }));
  report->classified_meshes = classified;
  if (classified < 2) return Status::OK();  // nothing to measure distinction against

  std::vector<storage::SampleRecord> samples;
  for (const MeshInfo& m : meshes) {
    SHAPEDB_ASSIGN_OR_RETURN(storage::SampleRecord s, store_->ReadSamples(nullptr, m.id));
    samples.push_back(std::move(s));
  }
  SHAPEDB_ASSIGN_OR_RETURN(std::optional<storage::DistinctionState> old_state, ReadDistinctionState(nullptr));
  storage::DistinctionState state;
  state.generation = (old_state ? old_state->generation : 0) + 1;
  state.metric = engine::MetricName(metric);
  state.truncation = static_cast<std::uint32_t>(options.truncation);
  state.descriptor_type = static_cast<std::uint8_t>(DescriptorType::kHsd);
  state.pca_generation = pca()->state.generation;
  state.classified_meshes = classified;

  const std::size_t scales = config_.options.scales.size();
  const int points = config_.options.points;
  // Per scale and mesh: the records to write.
  std::vector<std::vector<storage::DistinctionRecord>> dist(scales, std::vector<storage::DistinctionRecord>(meshes.size()));
  std::vector<std::vector<storage::RtdRecord>> rtds(scales, std::vector<storage::RtdRecord>(meshes.size()));
  std::vector<std::vector<storage::FeatureRecord>> features(scales, std::vector<storage::FeatureRecord>(meshes.size()));
  std::vector<storage::LikelihoodModel> models(scales);
  double distinction_seconds = 0, model_seconds = 0;
  for (std::size_t k = 0; k < scales; ++k) {
    const auto scale = static_cast<std::uint8_t>(k);
    engine::DescriptorSet set;
    set.features.resize(static_cast<Eigen::Index>(meshes.size()) * points, 0);
    set.class_of_mesh = class_of_mesh;
    set.first_row.push_back(0);
    for (std::size_t i = 0; i < meshes.size(); ++i) {
      SHAPEDB_ASSIGN_OR_RETURN(storage::DescriptorBlock b, store_->ReadDescriptor(nullptr, storage::DescriptorKind::kPcaHsd, scale, meshes[i].id));
      if (set.features.cols() == 0) set.features.resize(set.features.rows(), b.values.cols());
      if (b.values.rows() != points || b.values.cols() != set.features.cols()) {
        return Status::Corruption("compressed HSD of mesh " + std::to_string(meshes[i].id) + " has the wrong shape");
      }
      set.features.middleRows(static_cast<Eigen::Index>(i) * points, points) = b.values;
      set.first_row.push_back(static_cast<int>((i + 1) * static_cast<std::size_t>(points)));
    }
    auto t = Clock::now();
    engine::BatchDistinctionOptions bo;
    bo.metric = metric;
    bo.truncation = options.truncation;
    SHAPEDB_ASSIGN_OR_RETURN(engine::BatchDistinction bd, engine::ComputeBatchDistinction(set, bo));
    distinction_seconds += Since(t);

    t = Clock::now();
    // The Gaussian of all descriptors at this scale (evenly subsampled when there are many).
    const Eigen::Index rows = set.features.rows();
    const Eigen::Index stride = std::max<Eigen::Index>(1, (rows + kMaxGaussianRows - 1) / kMaxGaussianRows);
    engine::RowMatrixXf fit_rows((rows + stride - 1) / stride, set.features.cols());
    for (Eigen::Index r = 0, o = 0; r < rows; r += stride, ++o) fit_rows.row(o) = set.features.row(r);
    models[k].generation = state.generation;
    SHAPEDB_ASSIGN_OR_RETURN(models[k].gaussian, engine::FitGaussian(fit_rows));
    const Eigen::VectorXd like = models[k].gaussian.LogLikelihood(set.features);
    std::vector<double> train_like, train_score;
    for (Eigen::Index r = 0; r < rows; ++r) {
      const float sc = bd.score[static_cast<std::size_t>(r)];
      if (std::isnan(sc)) continue;
      train_like.push_back(like[r]);
      train_score.push_back(sc);
    }
    FitPredictor(train_like, train_score, &models[k]);
    tbb::parallel_for(std::size_t{0}, meshes.size(), [&](std::size_t i) {
      storage::DistinctionRecord& d = dist[k][i];
      d.generation = state.generation;
      std::vector<double> priority(static_cast<std::size_t>(points));
      const bool labelled = class_of_mesh[i] >= 0;
      for (int p = 0; p < points; ++p) {
        const std::size_t row = i * static_cast<std::size_t>(points) + static_cast<std::size_t>(p);
        d.scores.push_back(bd.score[row]);
        d.likelihood.push_back(static_cast<float>(like[static_cast<Eigen::Index>(row)]));
        d.predicted.push_back(static_cast<float>(models[k].Predict(like[static_cast<Eigen::Index>(row)])));
        priority[static_cast<std::size_t>(p)] = labelled ? bd.score[row] : d.predicted.back();
      }
      storage::RtdRecord& r = rtds[k][i];
      r.generation = state.generation;
      r.ranks = bd.rtd_ranks;
      if (labelled) {
        for (int p = 0; p < points; ++p) {
          const auto& row = bd.rtd[i * static_cast<std::size_t>(points) + static_cast<std::size_t>(p)];
          r.distances.insert(r.distances.end(), row.begin(), row.end());
        }
      }
      storage::FeatureRecord& f = features[k][i];
      f.generation = state.generation;
      f.min_length = options.min_length * samples[i].mean_distance;
      f.by_prediction = !labelled;
      f.indices = engine::SelectSpread(samples[i].positions, priority, f.min_length, options.max_features);
    });
    model_seconds += Since(t);
  }
  report->distinction_seconds = distinction_seconds;
  report->model_seconds = model_seconds;
  state.seconds = distinction_seconds;

  // Write: the models and an incomplete state, the meshes in groups, then the complete state.
  const auto write_start = Clock::now();
  {
    storage::Store::Batch batch;
    for (std::size_t k = 0; k < scales; ++k) {
      batch.Put(storage::Family::kModels, storage::LikelihoodKey(static_cast<std::uint8_t>(k)), storage::EncodeLikelihood(models[k]));
    }
    batch.Put(storage::Family::kModels, storage::kDistinctionStateKey, storage::EncodeDistinctionState(state));
    SHAPEDB_RETURN_IF_ERROR(store_->Write(batch, false));
  }
  constexpr std::size_t kGroup = 64;
  for (std::size_t g = 0; g < meshes.size(); g += kGroup) {
    storage::Store::Batch batch;
    for (std::size_t i = g; i < std::min(meshes.size(), g + kGroup); ++i) {
      for (std::size_t k = 0; k < scales; ++k) {
        const std::string key = storage::ScaleMeshKey(static_cast<std::uint8_t>(k), meshes[i].id);
        batch.Put(storage::Family::kDistinction, key, storage::EncodeDistinction(dist[k][i]));
        batch.Put(storage::Family::kRtd, key, storage::EncodeRtd(rtds[k][i]));
        batch.Put(storage::Family::kFeatures, key, storage::EncodeFeatures(features[k][i]));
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
  (void)start;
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
    s.rtd = Eigen::Map<const DescriptorMatrix>(rr.distances.data(), static_cast<Eigen::Index>(rr.distances.size()) / cols, cols);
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
