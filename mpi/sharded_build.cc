#include "mpi/sharded_build.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <memory>

#include "api/descriptor_build.h"
#include "api/distinction_build.h"
#include "engine/common/stopwatch.h"
#include "engine/distinction/metrics.h"
#include "index/exact_lists.h"
#include "mpi/shard_lists.h"
#include "mpi/shard_peer.h"
#include "storage/descriptor_codec.h"

namespace shapedb::mpi {
namespace {

using index::Label;
using index::MeshNeighbor;

// A status and bytes that rank 0 computed, for every rank.
Result<std::string> BroadcastResult(const Comm& comm, const Result<std::string>& at_root) {
  ByteWriter w;
  if (comm.rank() == 0) {
    w.Put<int>(at_root.ok() ? 1 : 0);
    w.PutString(at_root.ok() ? *at_root : at_root.status().ToString());
  }
  const std::string bytes = comm.Broadcast(w.Take(), 0);
  ByteReader r(bytes);
  int ok = 0;
  std::string payload;
  SHAPEDB_RETURN_IF_ERROR(r.Get(&ok));
  SHAPEDB_RETURN_IF_ERROR(r.GetString(&payload));
  if (!ok) return Status::Internal("rank 0: " + payload);
  return payload;
}

// Rank 0's bases: the fit rows of every rank (in the order each rank was asked for them)
// assembled in the order one database reads them, fitted once.
Result<std::string> FitOnRoot(const storage::DescriptorConfig& config, std::uint64_t generation,
                              const std::vector<MeshId>& hsd_meshes, const std::vector<MeshId>& fsd_meshes,
                              const std::vector<std::string>& parts, std::uint32_t shards) {
  const std::size_t scales = config.options.scales.size();
  const int points = config.options.points;
  std::vector<FitRows> from(parts.size());
  for (std::size_t r = 0; r < parts.size(); ++r) {
    ByteReader in(parts[r]);
    from[r].hsd.resize(scales);
    from[r].fsd.resize(scales);
    for (std::size_t k = 0; k < scales; ++k) {
      for (auto* m : {&from[r].hsd[k], &from[r].fsd[k]}) {
        std::uint64_t rows = 0, cols = 0;
        std::vector<float> values;
        SHAPEDB_RETURN_IF_ERROR(in.Get(&rows));
        SHAPEDB_RETURN_IF_ERROR(in.Get(&cols));
        SHAPEDB_RETURN_IF_ERROR(in.GetVector(&values));
        if (values.size() != rows * cols) return Status::Corruption("fit rows from another rank are malformed");
        *m = Eigen::Map<const DescriptorMatrix>(values.data(), static_cast<Eigen::Index>(rows),
                                                static_cast<Eigen::Index>(cols));
      }
    }
  }
  FitRows all;
  all.hsd_meshes = hsd_meshes.size();
  all.fsd_meshes = fsd_meshes.size();
  all.hsd.resize(scales);
  all.fsd.resize(scales);
  const auto assemble = [&](const std::vector<MeshId>& meshes, bool fsd) -> Status {
    std::vector<std::size_t> taken(parts.size(), 0);  // rows blocks used of each rank's part
    for (std::size_t k = 0; k < scales; ++k) {
      std::fill(taken.begin(), taken.end(), 0);
      const DescriptorMatrix& first = fsd ? from[0].fsd[k] : from[0].hsd[k];
      (fsd ? all.fsd[k] : all.hsd[k]).resize(static_cast<Eigen::Index>(meshes.size()) * points, first.cols());
      for (std::size_t j = 0; j < meshes.size(); ++j) {
        const std::uint32_t o = OwnerOf(meshes[j], shards);
        const DescriptorMatrix& src = fsd ? from[o].fsd[k] : from[o].hsd[k];
        const auto at = static_cast<Eigen::Index>(taken[o]++) * points;
        if (at + points > src.rows() || src.cols() != first.cols()) {
          return Status::Corruption("fit rows from rank " + std::to_string(o) + " are short");
        }
        (fsd ? all.fsd[k] : all.hsd[k]).middleRows(static_cast<Eigen::Index>(j) * points, points) =
            src.middleRows(at, points);
      }
    }
    return Status::OK();
  };
  SHAPEDB_RETURN_IF_ERROR(assemble(hsd_meshes, false));
  SHAPEDB_RETURN_IF_ERROR(assemble(fsd_meshes, true));
  SHAPEDB_ASSIGN_OR_RETURN(std::shared_ptr<PcaSet> bases, FitBasesOnRows(config, generation, all));
  ByteWriter w;
  w.PutString(storage::EncodePcaState(bases->state));
  w.Put<std::uint64_t>(bases->bases.size());
  for (const auto& [key, rec] : bases->bases) w.PutString(storage::EncodePca(rec));
  return w.Take();
}

Result<std::shared_ptr<PcaSet>> DecodeBases(const std::string& bytes) {
  ByteReader r(bytes);
  std::string state;
  SHAPEDB_RETURN_IF_ERROR(r.GetString(&state));
  auto set = std::make_shared<PcaSet>();
  SHAPEDB_ASSIGN_OR_RETURN(set->state, storage::DecodePcaState(state));
  std::uint64_t n = 0;
  SHAPEDB_RETURN_IF_ERROR(r.Get(&n));
  for (std::uint64_t i = 0; i < n; ++i) {
    std::string rec;
    SHAPEDB_RETURN_IF_ERROR(r.GetString(&rec));
    SHAPEDB_ASSIGN_OR_RETURN(storage::PcaRecord p, storage::DecodePca(rec));
    const auto key = std::make_pair(static_cast<int>(p.type), static_cast<int>(p.scale_index));
    set->bases.emplace(key, std::move(p));
  }
  return set;
}

// Build's first half across the shards. Requires the writer lock of the shard.
Status ShardedPca(const Comm& comm, DatabaseImpl* shard, const std::vector<MeshId>& all_ids,
                  const std::vector<MeshId>& own_ids, const BuildOptions& options, ShardedBuildReport* report) {
  storage::Store* store = ShardPeer::store(*shard);
  const storage::DescriptorConfig& config = ShardPeer::config(*shard);
  CurrentPca* pca = ShardPeer::pca(*shard);
  const std::shared_ptr<const PcaSet> current = pca->Get();
  ByteWriter mine;
  mine.Put<std::uint8_t>(current->state.complete ? 1 : 0);
  mine.Put<std::uint64_t>(current->state.generation);
  bool keep = !options.refit;
  std::uint64_t generation = 0;
  for (const std::string& part : comm.AllGather(mine.Take())) {
    ByteReader r(part);
    std::uint8_t complete = 0;
    std::uint64_t g = 0;
    SHAPEDB_RETURN_IF_ERROR(r.Get(&complete));
    SHAPEDB_RETURN_IF_ERROR(r.Get(&g));
    keep = keep && complete == 1 && g == current->state.generation;
    generation = std::max(generation, g);
  }
  report->build.fit_seconds = 0;
  std::shared_ptr<const PcaSet> next = current;
  if (!keep) {
    // The meshes one database would fit on; each rank reads the rows of its own.
    const engine::Stopwatch fit_time;
    const int points = config.options.points;
    const std::vector<MeshId> hsd_meshes = PickFitMeshes(all_ids, points, options.max_fit_rows);
    const std::vector<MeshId> fsd_meshes = PickFitMeshes(all_ids, points, options.max_fsd_fit_rows);
    const auto own = [&](const std::vector<MeshId>& ids) {
      std::vector<MeshId> out;
      for (MeshId id : ids) {
        if (OwnerOf(id, static_cast<std::uint32_t>(comm.size())) == static_cast<std::uint32_t>(comm.rank())) {
          out.push_back(id);
        }
      }
      return out;
    };
    Result<FitRows> rows = ReadFitRows(*store, config, own(hsd_meshes), own(fsd_meshes));
    SHAPEDB_RETURN_IF_ERROR(comm.Agree(rows.status()));
    ByteWriter w;
    for (std::size_t k = 0; k < config.options.scales.size(); ++k) {
      for (const DescriptorMatrix* m : {&rows->hsd[k], &rows->fsd[k]}) {
        w.Put<std::uint64_t>(static_cast<std::uint64_t>(m->rows()));
        w.Put<std::uint64_t>(static_cast<std::uint64_t>(m->cols()));
        w.PutVector(std::vector<float>(m->data(), m->data() + m->size()));
      }
    }
    const std::vector<std::string> parts = comm.Gather(w.Take(), 0);
    Result<std::string> fitted = std::string();
    if (comm.rank() == 0) {
      fitted = FitOnRoot(config, generation + 1, hsd_meshes, fsd_meshes, parts, static_cast<std::uint32_t>(comm.size()));
    }
    Result<std::string> bytes = BroadcastResult(comm, fitted);
    if (!bytes.ok()) return bytes.status();
    Result<std::shared_ptr<PcaSet>> bases = DecodeBases(*bytes);
    Status written = bases.ok() ? WriteBases(store, **bases) : bases.status();
    SHAPEDB_RETURN_IF_ERROR(comm.Agree(written));
    pca->Publish(*bases);
    next = *bases;
    report->build.fit_seconds = fit_time.Seconds();
  }
  report->build.pca_generation = next->state.generation;
  const engine::Stopwatch compress_time;
  Status compressed = CompressMeshes(store, config, *next, own_ids, options, &report->build);
  if (compressed.ok()) compressed = CompleteBases(store, pca, next);
  SHAPEDB_RETURN_IF_ERROR(comm.Agree(compressed));
  report->build.compress_seconds = compress_time.Seconds();
  return Status::OK();
}

// One scale's Gaussian, fitted on rank 0 on the rows one database would pick (every stride-th
// of all meshes' rows, in id order), and given to every rank.
Result<engine::GaussianModel> ShardedGaussian(const Comm& comm, const engine::RowMatrixXf& own_rows,
                                              const std::vector<std::size_t>& own_position, std::size_t pooled,
                                              int points) {
  const std::size_t stride = GaussianFitStride(pooled);
  ByteWriter w;
  std::vector<std::uint64_t> positions;
  std::vector<float> rows;
  for (std::size_t i = 0; i < own_position.size(); ++i) {
    for (int p = 0; p < points; ++p) {
      const std::size_t at = own_position[i] * static_cast<std::size_t>(points) + static_cast<std::size_t>(p);
      if (at % stride != 0) continue;
      positions.push_back(at);
      const auto row = own_rows.row(static_cast<Eigen::Index>(i) * points + p);
      rows.insert(rows.end(), row.data(), row.data() + row.size());
    }
  }
  w.PutVector(positions);
  w.PutVector(rows);
  const std::vector<std::string> parts = comm.Gather(w.Take(), 0);
  Result<std::string> fitted = std::string();
  if (comm.rank() == 0) {
    fitted = [&]() -> Result<std::string> {
      std::vector<std::pair<std::uint64_t, std::vector<float>>> all;
      const auto d = static_cast<std::size_t>(own_rows.cols());
      for (const std::string& part : parts) {
        ByteReader r(part);
        std::vector<std::uint64_t> pos;
        std::vector<float> values;
        SHAPEDB_RETURN_IF_ERROR(r.GetVector(&pos));
        SHAPEDB_RETURN_IF_ERROR(r.GetVector(&values));
        if (values.size() != pos.size() * d) return Status::Corruption("Gaussian rows from another rank are malformed");
        for (std::size_t i = 0; i < pos.size(); ++i) {
          all.emplace_back(pos[i], std::vector<float>(values.begin() + static_cast<std::ptrdiff_t>(i * d),
                                                      values.begin() + static_cast<std::ptrdiff_t>((i + 1) * d)));
        }
      }
      std::sort(all.begin(), all.end());
      if (all.size() != (pooled + stride - 1) / stride) return Status::Internal("Gaussian rows are missing");
      engine::RowMatrixXf fit(static_cast<Eigen::Index>(all.size()), static_cast<Eigen::Index>(d));
      for (std::size_t i = 0; i < all.size(); ++i) {
        fit.row(static_cast<Eigen::Index>(i)) =
            Eigen::Map<const Eigen::RowVectorXf>(all[i].second.data(), static_cast<Eigen::Index>(d));
      }
      SHAPEDB_ASSIGN_OR_RETURN(const engine::GaussianModel g, engine::FitGaussian(fit));
      ByteWriter out;
      out.PutVector(std::vector<double>(g.mean.data(), g.mean.data() + g.mean.size()));
      out.PutVector(std::vector<double>(g.covariance.data(), g.covariance.data() + g.covariance.size()));
      out.Put<double>(g.regularization);
      return out.Take();
    }();
  }
  SHAPEDB_ASSIGN_OR_RETURN(const std::string bytes, BroadcastResult(comm, fitted));
  ByteReader r(bytes);
  std::vector<double> mean, covariance;
  engine::GaussianModel g;
  SHAPEDB_RETURN_IF_ERROR(r.GetVector(&mean));
  SHAPEDB_RETURN_IF_ERROR(r.GetVector(&covariance));
  SHAPEDB_RETURN_IF_ERROR(r.Get(&g.regularization));
  const auto d = static_cast<Eigen::Index>(mean.size());
  if (covariance.size() != mean.size() * mean.size()) return Status::Corruption("a Gaussian from rank 0 is malformed");
  g.mean = Eigen::Map<const Eigen::VectorXd>(mean.data(), d);
  g.covariance = Eigen::Map<const Eigen::MatrixXd>(covariance.data(), d, d);
  // Every rank (rank 0 too) derives the factor from the same covariance, as decoding a stored
  // model does.
  SHAPEDB_RETURN_IF_ERROR(engine::FinishGaussian(&g));
  return g;
}

// One scale's predictor, fitted on rank 0 on every classified descriptor's likelihood and score
// in the order one database visits them; its bins go to every rank.
Status ShardedPredictor(const Comm& comm, const std::vector<std::uint64_t>& positions,
                        const std::vector<double>& likelihood, const std::vector<double>& score,
                        storage::LikelihoodModel* model) {
  ByteWriter w;
  w.PutVector(positions);
  w.PutVector(likelihood);
  w.PutVector(score);
  const std::vector<std::string> parts = comm.Gather(w.Take(), 0);
  Result<std::string> fitted = std::string();
  if (comm.rank() == 0) {
    fitted = [&]() -> Result<std::string> {
      std::vector<std::tuple<std::uint64_t, double, double>> all;
      for (const std::string& part : parts) {
        ByteReader r(part);
        std::vector<std::uint64_t> pos;
        std::vector<double> like, sc;
        SHAPEDB_RETURN_IF_ERROR(r.GetVector(&pos));
        SHAPEDB_RETURN_IF_ERROR(r.GetVector(&like));
        SHAPEDB_RETURN_IF_ERROR(r.GetVector(&sc));
        if (like.size() != pos.size() || sc.size() != pos.size()) {
          return Status::Corruption("predictor rows from another rank are malformed");
        }
        for (std::size_t i = 0; i < pos.size(); ++i) all.emplace_back(pos[i], like[i], sc[i]);
      }
      std::sort(all.begin(), all.end());
      std::vector<double> like, sc;
      for (const auto& [p, l, s] : all) {
        like.push_back(l);
        sc.push_back(s);
      }
      storage::LikelihoodModel m;
      FitPredictor(like, sc, &m);
      ByteWriter out;
      out.PutVector(m.bin_edges);
      out.PutVector(m.bin_means);
      out.PutVector(m.bin_counts);
      return out.Take();
    }();
  }
  SHAPEDB_ASSIGN_OR_RETURN(const std::string bytes, BroadcastResult(comm, fitted));
  ByteReader r(bytes);
  SHAPEDB_RETURN_IF_ERROR(r.GetVector(&model->bin_edges));
  SHAPEDB_RETURN_IF_ERROR(r.GetVector(&model->bin_means));
  return r.GetVector(&model->bin_counts);
}

// Build's second half across the shards (maintained distinction). Requires the writer lock.
Status ShardedDistinction(const Comm& comm, DatabaseImpl* shard, const std::vector<MeshInfo>& own,
                          const std::vector<std::pair<MeshId, std::string>>& all, const BuildOptions& options,
                          ShardedBuildReport* report) {
  storage::Store* store = ShardPeer::store(*shard);
  const storage::DescriptorConfig& config = ShardPeer::config(*shard);
  const std::uint64_t pca_generation = ShardPeer::pca(*shard)->Get()->state.generation;
  Result<std::optional<storage::DistinctionState>> old_state = store->ReadDistinctionState(nullptr);
  SHAPEDB_RETURN_IF_ERROR(comm.Agree(old_state.status()));
  Result<storage::DistinctionState> made = DistinctionStateFor(options, config, *old_state, pca_generation);
  SHAPEDB_RETURN_IF_ERROR(comm.Agree(made.status()));
  storage::DistinctionState state = *made;
  // One generation for every shard: the next after the highest any holds.
  std::uint64_t generation = 0;
  {
    ByteWriter w;
    w.Put<std::uint64_t>(state.generation);
    for (const std::string& part : comm.AllGather(w.Take())) {
      std::uint64_t g = 0;
      ByteReader r(part);
      SHAPEDB_RETURN_IF_ERROR(r.Get(&g));
      generation = std::max(generation, g);
    }
  }
  state.generation = generation;
  if (!state.maintained) {
    return Status::NotSupported(
        "a sharded build computes maintained (R-truncated) distinction only; build with the maintained mode");
  }
  ShardedComputed computed;
  SHAPEDB_RETURN_IF_ERROR(ComputeShardedDistinction(comm, *shard, own, all, state, nullptr, &computed));
  report->build.classified_meshes = computed.c.state.classified_meshes;
  if (computed.c.state.classified_meshes < 2) return Status::OK();  // as one database: nothing to write
  report->ring_seconds = computed.ring_seconds;
  report->model_seconds = computed.model_seconds;
  const engine::Stopwatch write_time;
  std::vector<const index::RListView*> lists;
  for (const auto& v : computed.views) lists.push_back(v.get());
  SHAPEDB_RETURN_IF_ERROR(comm.Agree(
      WriteDistinction(ShardPeer::store(*shard), ShardPeer::config(*shard), &computed.c, lists, options, &report->build)));
  report->write_seconds = write_time.Seconds();
  return Status::OK();
}

}  // namespace

Status ComputeShardedDistinction(const Comm& comm, const DatabaseImpl& shard, const std::vector<MeshInfo>& own,
                                 const std::vector<std::pair<MeshId, std::string>>& all,
                                 const storage::DistinctionState& state_in,
                                 const std::vector<storage::LikelihoodModel>* fixed_models, ShardedComputed* out) {
  const storage::Store* store = ShardPeer::const_store(shard);
  const storage::DescriptorConfig& config = ShardPeer::config(shard);
  storage::DistinctionState state = state_in;
  SHAPEDB_ASSIGN_OR_RETURN(const engine::DistinctionMetric metric, engine::ParseMetric(state.metric));
  out->classes = std::make_unique<GlobalClasses>();
  GlobalClasses& classes = *out->classes;
  ComputedDistinction& c = out->c;
  std::vector<std::unique_ptr<ShardLists>>& views = out->views;

  // Classes as one database numbers them: in order of first use over the meshes in id order.
  std::map<MeshId, std::size_t> position;  // of each mesh among all meshes, in id order
  for (const auto& [id, name] : all) {
    position[id] = position.size();
    if (!name.empty()) classes.Add(id, name);
  }
  state.classified_meshes = classes.classified();
  c.state = state;
  if (state.classified_meshes < 2) return Status::OK();  // as one database: nothing to measure

  const std::size_t scales = config.options.scales.size();
  const int points = config.options.points;
  const storage::DescriptorKind kind = storage::PcaKind(static_cast<DescriptorType>(state.descriptor_type));
  std::vector<MaintainedState::MeshCache> caches(own.size());
  Status read = Status::OK();
  for (std::size_t i = 0; i < own.size() && read.ok(); ++i) {
    Result<storage::SampleRecord> s = store->ReadSamples(nullptr, own[i].id);
    if (!s.ok()) {
      read = s.status();
      break;
    }
    caches[i].positions = std::move(s->positions);
    caches[i].mean_distance = s->mean_distance;
    caches[i].classified = classes.class_of.contains(own[i].id);
    caches[i].likelihood.resize(scales);
    caches[i].predicted.resize(scales);
  }
  SHAPEDB_RETURN_IF_ERROR(comm.Agree(read));

  c.meshes = own;
  c.models.resize(scales);
  c.dist.assign(scales, std::vector<storage::DistinctionRecord>(own.size()));
  c.rtds.assign(scales, std::vector<storage::RtdRecord>(own.size()));
  c.features.assign(scales, std::vector<storage::FeatureRecord>(own.size()));
  index::RListOptions ro;
  ro.r = static_cast<int>(state.truncation);
  ro.metric = metric;
  const std::size_t capacity = index::RListCapacity(ro);
  std::vector<std::size_t> own_position;
  for (const MeshInfo& m : own) own_position.push_back(position.at(m.id));

  for (std::size_t k = 0; k < scales; ++k) {
    const auto scale = static_cast<std::uint8_t>(k);
    // This shard's compressed descriptors at this scale: all of them (likelihood) and the
    // classified ones' (its block of the ring).
    engine::RowMatrixXf own_rows;
    std::vector<float> block_rows;
    std::vector<MeshId> block_ids, exclude_of_row;
    Status got = Status::OK();
    for (std::size_t i = 0; i < own.size() && got.ok(); ++i) {
      Result<storage::DescriptorBlock> b = store->ReadDescriptor(nullptr, kind, scale, own[i].id);
      if (!b.ok()) {
        got = b.status();
        break;
      }
      if (own_rows.size() == 0) own_rows.resize(static_cast<Eigen::Index>(own.size()) * points, b->values.cols());
      if (b->values.rows() != points || b->values.cols() != own_rows.cols()) {
        got = Status::Corruption(std::string("compressed ") + storage::KindName(kind) + " of mesh " +
                                 std::to_string(own[i].id) + " has the wrong shape");
        break;
      }
      own_rows.middleRows(static_cast<Eigen::Index>(i) * points, points) = b->values;
      if (!caches[i].classified) continue;
      block_ids.push_back(own[i].id);
      block_rows.insert(block_rows.end(), b->values.data(), b->values.data() + b->values.size());
      for (int p = 0; p < points; ++p) exclude_of_row.push_back(own[i].id);
    }
    SHAPEDB_RETURN_IF_ERROR(comm.Agree(got));
    int dimension = static_cast<int>(own_rows.cols());
    {
      ByteWriter w;
      w.Put<int>(dimension);
      for (const std::string& part : comm.AllGather(w.Take())) {
        int d = 0;
        ByteReader r(part);
        SHAPEDB_RETURN_IF_ERROR(r.Get(&d));
        dimension = std::max(dimension, d);
      }
    }

    // The ring: each shard's classified block visits every rank once.
    const engine::Stopwatch ring_time;
    SHAPEDB_ASSIGN_OR_RETURN(std::vector<std::vector<MeshNeighbor>> lists,
                             ListsOverAllShards(comm, block_ids, block_rows, block_rows, exclude_of_row, dimension,
                                                capacity));
    auto view = std::make_unique<ShardLists>(&classes, ro.r, metric);
    for (std::size_t row = 0; row < lists.size(); ++row) {
      view->Set({exclude_of_row[row], static_cast<std::uint32_t>(row % static_cast<std::size_t>(points))},
                std::move(lists[row]));
    }
    out->ring_seconds += ring_time.Seconds();
    c.distinction_seconds += ring_time.Seconds();

    // The likelihood model and each descriptor's likelihood and predicted distinction.
    const engine::Stopwatch model_time;
    storage::LikelihoodModel& model = c.models[k];
    if (fixed_models != nullptr) {
      model = (*fixed_models)[k];
    } else {
      model.generation = state.generation;
      Result<engine::GaussianModel> g =
          ShardedGaussian(comm, own_rows, own_position, all.size() * static_cast<std::size_t>(points), points);
      SHAPEDB_RETURN_IF_ERROR(comm.Agree(g.status()));
      model.gaussian = std::move(*g);
    }
    const Eigen::VectorXd like = own.empty() ? Eigen::VectorXd() : model.gaussian.LogLikelihood(own_rows);
    std::vector<std::uint64_t> train_position;
    std::vector<double> train_like, train_score;
    for (std::size_t i = 0; i < own.size(); ++i) {
      if (!caches[i].classified) continue;
      for (int p = 0; p < points; ++p) {
        const Eigen::Index row = static_cast<Eigen::Index>(i) * points + p;
        train_position.push_back(own_position[i] * static_cast<std::size_t>(points) + static_cast<std::size_t>(p));
        train_like.push_back(like[row]);
        train_score.push_back(static_cast<double>(static_cast<float>(view->Score({own[i].id, static_cast<std::uint32_t>(p)}))));
      }
    }
    if (fixed_models == nullptr) {
      SHAPEDB_RETURN_IF_ERROR(comm.Agree(ShardedPredictor(comm, train_position, train_like, train_score, &model)));
    }
    for (std::size_t i = 0; i < own.size(); ++i) {
      for (int p = 0; p < points; ++p) {
        const double l = like[static_cast<Eigen::Index>(i) * points + p];
        caches[i].likelihood[k].push_back(static_cast<float>(l));
        caches[i].predicted[k].push_back(static_cast<float>(model.Predict(l)));
      }
      MeshScaleRecords r = MaintainedMeshRecords(*view, own[i].id, caches[i], k, state, points);
      c.dist[k][i] = std::move(r.dist);
      c.rtds[k][i] = std::move(r.rtd);
      c.features[k][i] = std::move(r.features);
    }
    out->model_seconds += model_time.Seconds();
    views.push_back(std::move(view));
  }
  return Status::OK();
}

Status GatherMeshes(const Comm& comm, const DatabaseImpl& shard, std::vector<MeshInfo>* own_out,
                    std::vector<std::pair<MeshId, std::string>>* all_out) {
  const storage::Store* store = ShardPeer::const_store(shard);
  std::vector<MeshInfo>& own = *own_out;
  std::vector<std::pair<MeshId, std::string>>& all = *all_out;
  own.clear();
  all.clear();
  // Every rank's meshes (ids and classes), and that each lives on the shard its id maps to.
  Status listed = store->ForEachMesh(nullptr, [&](const MeshInfo& m) {
    if (OwnerOf(m.id, static_cast<std::uint32_t>(comm.size())) != static_cast<std::uint32_t>(comm.rank())) {
      return Status::Corruption("mesh " + std::to_string(m.id) + " is on shard " + std::to_string(comm.rank()) +
                                " but its id maps to shard " +
                                std::to_string(OwnerOf(m.id, static_cast<std::uint32_t>(comm.size()))));
    }
    own.push_back(m);
    return Status::OK();
  });
  SHAPEDB_RETURN_IF_ERROR(comm.Agree(listed));
  ByteWriter w;
  w.PutString(storage::EncodeDescriptorConfig(ShardPeer::config(shard)));
  w.Put<std::uint64_t>(own.size());
  for (const MeshInfo& m : own) {
    w.Put<MeshId>(m.id);
    w.PutString(m.class_name);
  }
  std::string config0;
  const std::vector<std::string> parts = comm.AllGather(w.Take());
  for (std::size_t r = 0; r < parts.size(); ++r) {
    ByteReader in(parts[r]);
    std::string config;
    std::uint64_t n = 0;
    SHAPEDB_RETURN_IF_ERROR(in.GetString(&config));
    if (r == 0) config0 = config;
    if (config != config0) {
      return Status::Corruption("shard " + std::to_string(r) + " describes with another configuration than shard 0");
    }
    SHAPEDB_RETURN_IF_ERROR(in.Get(&n));
    for (std::uint64_t i = 0; i < n; ++i) {
      MeshId id = 0;
      std::string name;
      SHAPEDB_RETURN_IF_ERROR(in.Get(&id));
      SHAPEDB_RETURN_IF_ERROR(in.GetString(&name));
      all.emplace_back(id, std::move(name));
    }
  }
  std::sort(all.begin(), all.end());
  return Status::OK();
}

Status ShardedBuild(const Comm& comm, DatabaseImpl* shard, const BuildOptions& options, ShardedBuildReport* report) {
  *report = ShardedBuildReport();
  const std::uint64_t sent_before = comm.bytes_sent();
  if (options.max_fit_rows < 16 || options.max_fsd_fit_rows < 16) {
    return Status::InvalidArgument("build needs at least 16 rows to fit each basis");
  }
  SHAPEDB_RETURN_IF_ERROR(comm.Agree(shard->read_only() ? Status::NotSupported("the shard is read-only") : Status::OK()));
  std::lock_guard<std::mutex> lock(ShardPeer::writer(*shard));
  ShardPeer::DropMaintained(*shard);

  std::vector<MeshInfo> own;
  std::vector<std::pair<MeshId, std::string>> all;
  SHAPEDB_RETURN_IF_ERROR(GatherMeshes(comm, *shard, &own, &all));
  report->meshes = all.size();
  report->own_meshes = own.size();
  if (all.size() < 2) {
    return Status::FailedPrecondition("build needs at least 2 meshes, the sharded database has " +
                                      std::to_string(all.size()));
  }
  std::vector<MeshId> all_ids, own_ids;
  for (const auto& [id, name] : all) all_ids.push_back(id);
  for (const MeshInfo& m : own) own_ids.push_back(m.id);

  const engine::Stopwatch pca_time;
  SHAPEDB_RETURN_IF_ERROR(ShardedPca(comm, shard, all_ids, own_ids, options, report));
  report->pca_seconds = pca_time.Seconds();
  SHAPEDB_RETURN_IF_ERROR(ShardedDistinction(comm, shard, own, all, options, report));
  report->bytes_sent = comm.bytes_sent() - sent_before;
  return Status::OK();
}

}  // namespace shapedb::mpi
