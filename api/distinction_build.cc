#include "api/distinction_build.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <map>
#include <set>
#include <tuple>

#include <tbb/parallel_for.h>

#include "api/shard_exchange.h"
#include "api/wire.h"
#include "engine/common/stopwatch.h"
#include "engine/distinction/batch_distinction.h"
#include "engine/distinction/metrics.h"
#include "engine/distinction/pseudo_classes.h"
#include "engine/distinction/selection.h"
#include "shapedb/fields.h"

namespace shapedb {

std::vector<std::string> DistinctionMetricNames() {
  // engine::ParseMetric is the one definition of the names; this lists them in its order.
  std::vector<std::string> names;
  for (int m = 0; m < engine::kDistinctionMetricCount; ++m) {
    names.emplace_back(engine::MetricName(static_cast<engine::DistinctionMetric>(m)));
  }
  return names;
}
namespace {

constexpr int kPredictionBins = 20;
constexpr double kTailQuantile = 0.05;
constexpr std::size_t kMaxGaussianRows = 65536;

}  // namespace

Prediction Predict(const storage::LikelihoodModel& model, const engine::RowMatrixXf& rows) {
  return Predict(model, model.gaussian.LogLikelihood(rows));
}

Prediction Predict(const storage::LikelihoodModel& model, Eigen::VectorXd likelihood) {
  Prediction out;
  out.likelihood = std::move(likelihood);
  out.predicted.reserve(static_cast<std::size_t>(out.likelihood.size()));
  for (Eigen::Index r = 0; r < out.likelihood.size(); ++r) out.predicted.push_back(model.Predict(out.likelihood[r]));
  return out;
}

double SelectionPriority(bool unsupervised, float score, double likelihood) {
  if (!unsupervised && !std::isnan(score)) return static_cast<double>(score);
  return -likelihood;
}

double QueryPriority(bool unsupervised, double likelihood, double predicted) {
  return unsupervised ? -likelihood : predicted;
}

std::vector<double> QuerySelectionPriorities(bool unsupervised, const Prediction& prediction) {
  std::vector<double> out;
  out.reserve(prediction.predicted.size());
  for (std::size_t r = 0; r < prediction.predicted.size(); ++r) {
    out.push_back(QueryPriority(unsupervised, prediction.likelihood[static_cast<Eigen::Index>(r)], prediction.predicted[r]));
  }
  return out;
}

std::size_t GaussianFitStride(std::size_t pooled) {
  return std::max<std::size_t>(1, (pooled + kMaxGaussianRows - 1) / kMaxGaussianRows);
}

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

namespace {

// A likelihood model exactly as fitted (its factor too, bit for bit), for the shards that did
// not fit it.
void PutModel(ByteWriter* w, const storage::LikelihoodModel& m) {
  w->Put(m.generation);
  PutMatrix(w, m.gaussian.mean);
  PutMatrix(w, m.gaussian.covariance);
  PutMatrix(w, m.gaussian.inverse_chol);
  w->Put(m.gaussian.regularization);
  w->PutVector(m.bin_edges);
  w->PutVector(m.bin_means);
  w->PutVector(m.bin_counts);
}

Status GetModel(ByteReader* r, storage::LikelihoodModel* m) {
  SHAPEDB_RETURN_IF_ERROR(r->Get(&m->generation));
  SHAPEDB_RETURN_IF_ERROR(GetMatrix(r, &m->gaussian.mean));
  SHAPEDB_RETURN_IF_ERROR(GetMatrix(r, &m->gaussian.covariance));
  SHAPEDB_RETURN_IF_ERROR(GetMatrix(r, &m->gaussian.inverse_chol));
  SHAPEDB_RETURN_IF_ERROR(r->Get(&m->gaussian.regularization));
  SHAPEDB_RETURN_IF_ERROR(r->GetVector(&m->bin_edges));
  SHAPEDB_RETURN_IF_ERROR(r->GetVector(&m->bin_means));
  return r->GetVector(&m->bin_counts);
}

// Shard 0's model, made by `fit` from every shard's part (`mine`), on every shard.
Status FitOnRoot(Shards& shards, const std::string& mine,
                 const std::function<Status(const std::vector<std::string>&, storage::LikelihoodModel*)>& fit,
                 storage::LikelihoodModel* model) {
  const std::vector<std::string> parts = shards.Gather(mine, 0);
  Status fitted = Status::OK();
  ByteWriter w;
  if (shards.index() == 0) {
    fitted = fit(parts, model);
    if (fitted.ok()) PutModel(&w, *model);
  }
  SHAPEDB_RETURN_IF_ERROR(shards.Agree(fitted));
  const std::string bytes = shards.Broadcast(w.Take(), 0);
  if (shards.index() == 0) return shards.Agree(Status::OK());
  ByteReader r(bytes);
  return shards.Agree(GetModel(&r, model));
}

// The pseudo-classes of an unsupervised build (engine/distinction/pseudo_classes.h), fitted
// on every shard's meshes' GHSDs in one database's order on shard 0, the centroids sent to
// every shard.
Result<engine::RowMatrixXf> FitPseudoClassesEverywhere(const storage::Store& store,
                                                      const storage::Store::Snapshot* snap,
                                                      const std::vector<MeshInfo>& meshes,
                                                      const std::map<MeshId, std::size_t>& global, Shards& shards) {
  engine::RowMatrixXf mine;
  Status read = Status::OK();
  for (std::size_t i = 0; i < meshes.size() && read.ok(); ++i) {
    Result<storage::DescriptorBlock> b = store.ReadDescriptor(snap, storage::DescriptorKind::kGhsd, 0, meshes[i].id);
    if (!b.ok()) {
      read = b.status();
    } else if (b->values.rows() != 1 || (mine.rows() > 0 && b->values.cols() != mine.cols())) {
      read = Status::Corruption("the GHSD of mesh " + std::to_string(meshes[i].id) + " has the wrong shape");
    } else {
      if (mine.rows() == 0) mine.resize(static_cast<Eigen::Index>(meshes.size()), b->values.cols());
      mine.row(static_cast<Eigen::Index>(i)) = b->values.row(0);
    }
  }
  SHAPEDB_RETURN_IF_ERROR(shards.Agree(read));
  const engine::PseudoClassOptions options;
  if (shards.single()) return engine::FitPseudoClasses(mine, options);
  ByteWriter w;
  std::vector<std::uint64_t> where;
  for (const MeshInfo& m : meshes) where.push_back(global.at(m.id));
  w.PutVector(where);
  PutMatrix(&w, mine);
  const std::vector<std::string> parts = shards.Gather(w.Take(), 0);
  Status fitted = Status::OK();
  engine::RowMatrixXf centroids;
  ByteWriter out;
  if (shards.index() == 0) {
    engine::RowMatrixXf all;
    fitted = ForEachPart(parts, [&](std::size_t, ByteReader& r) -> Status {
      std::vector<std::uint64_t> at;
      engine::RowMatrixXf part;
      SHAPEDB_RETURN_IF_ERROR(r.GetVector(&at));
      SHAPEDB_RETURN_IF_ERROR(GetMatrix(&r, &part));
      if (part.rows() != static_cast<Eigen::Index>(at.size())) return Status::Corruption("a shard's GHSD rows are malformed");
      if (part.rows() == 0) return Status::OK();
      if (all.rows() == 0) all.resize(static_cast<Eigen::Index>(global.size()), part.cols());
      if (part.cols() != all.cols()) return Status::Corruption("a shard's GHSD rows have another width");
      for (std::size_t j = 0; j < at.size(); ++j) {
        if (at[j] >= global.size()) return Status::Corruption("a shard's GHSD row is misplaced");
        all.row(static_cast<Eigen::Index>(at[j])) = part.row(static_cast<Eigen::Index>(j));
      }
      return Status::OK();
    });
    if (fitted.ok()) {
      centroids = engine::FitPseudoClasses(all, options);
      PutMatrix(&out, centroids);
    }
  }
  SHAPEDB_RETURN_IF_ERROR(shards.Agree(fitted));
  const std::string bytes = shards.Broadcast(out.Take(), 0);
  Status got = Status::OK();
  if (shards.index() != 0) {
    ByteReader r(bytes);
    got = GetMatrix(&r, &centroids);
  }
  SHAPEDB_RETURN_IF_ERROR(shards.Agree(got));
  return centroids;
}

}  // namespace

std::string PseudoClassName(int index) { return "~pseudo-class " + std::to_string(index); }

bool InLists(const storage::DistinctionState& state, const std::string& distinction_class) {
  return !distinction_class.empty() || state.lists_every_mesh();
}

std::string DistinctionClassOf(const storage::DistinctionState& state, const MeshInfo& mesh, const float* ghsd,
                               Eigen::Index columns) {
  if (!state.unsupervised()) return mesh.class_name.empty() ? state.PredictedClassOf(mesh.id) : mesh.class_name;
  const int c = engine::NearestPseudoClass(state.pseudo_classes, ghsd, columns);
  return c < 0 ? std::string() : PseudoClassName(c);
}

Result<std::string> DistinctionClassOf(const storage::Store& store, const storage::Store::Snapshot* snap,
                                       const storage::DistinctionState& state, const MeshInfo& mesh) {
  if (!state.unsupervised()) return mesh.class_name.empty() ? state.PredictedClassOf(mesh.id) : mesh.class_name;
  SHAPEDB_ASSIGN_OR_RETURN(const storage::DescriptorBlock b,
                           store.ReadDescriptor(snap, storage::DescriptorKind::kGhsd, 0, mesh.id));
  if (b.values.rows() != 1 || b.values.cols() != state.pseudo_classes.cols()) {
    return Status::Corruption("the GHSD of mesh " + std::to_string(mesh.id) + " does not fit the pseudo-classes");
  }
  return DistinctionClassOf(state, mesh, b.values.row(0).data(), b.values.cols());
}

Result<std::map<std::string, int>> DistinctionClassSizes(const storage::Store& store,
                                                         const storage::Store::Snapshot* snap,
                                                         const storage::DistinctionState& state, Shards& shards) {
  std::map<std::string, int> sizes;
  Status counted = store.ForEachMesh(snap, [&](const MeshInfo& m) -> Status {
    SHAPEDB_ASSIGN_OR_RETURN(const std::string cls, DistinctionClassOf(store, snap, state, m));
    if (!cls.empty()) ++sizes[cls];
    return Status::OK();
  });
  SHAPEDB_RETURN_IF_ERROR(shards.Agree(counted));
  if (shards.single()) return sizes;
  ByteWriter w;
  w.Put<std::uint64_t>(sizes.size());
  for (const auto& [cls, n] : sizes) {
    w.PutString(cls);
    w.Put<std::int32_t>(n);
  }
  std::map<std::string, int> all;
  SHAPEDB_RETURN_IF_ERROR(ForEachPart(shards.AllGather(w.Take()), [&](std::size_t, ByteReader& r) -> Status {
    std::uint64_t count = 0;
    SHAPEDB_RETURN_IF_ERROR(r.Get(&count));
    for (std::uint64_t i = 0; i < count; ++i) {
      std::string cls;
      std::int32_t n = 0;
      SHAPEDB_RETURN_IF_ERROR(r.GetString(&cls));
      SHAPEDB_RETURN_IF_ERROR(r.Get(&n));
      all[cls] += n;
    }
    return Status::OK();
  }));
  return all;
}

namespace {

// The class of each unclassified mesh of a labeled build (every shard's, in id order): the
// class that the labeled meshes among the first R entries of its lists, at every scale and
// point, weigh most by DCG's gain of their rank among the labeled entries (none when no list
// holds a labeled mesh). A mesh's lists are its descriptors' nearest meshes, so this is a
// nearest-neighbour vote of its local features, which every shard can cast from the lists it
// holds. On the PSB training half (an unlabeled fold beside four labeled ones, eval --folds 5
// --protocol unlabeled-fold) distinction against these predictions retrieved DCG 62.2 against
// 60.6 least likely first (NN 49.4 against 50.6); predicting by each mesh's best labeled match
// of a priority-driven search instead (72 % of the classes right) gave 64.8 in an experiment,
// which a build on shards cannot rank yet (docs/benchmarks.md, "Three settings").
Result<std::vector<std::pair<std::uint64_t, std::string>>> PredictClasses(const ComputedDistinction& c,
                                                                          std::size_t points, Shards& shards) {
  std::vector<std::pair<std::uint64_t, std::string>> mine;
  if (c.maintained != nullptr && !c.maintained->scales.empty()) {
    const MaintainedState& ms = *c.maintained;
    std::vector<const std::string*> name_of(ms.class_ids.size(), nullptr);
    for (const auto& [name, id] : ms.class_ids) name_of[static_cast<std::size_t>(id)] = &name;
    const auto r = static_cast<std::size_t>(c.state.truncation);
    std::vector<std::size_t> unclassified;
    for (std::size_t i = 0; i < c.meshes.size(); ++i) {
      if (c.meshes[i].class_name.empty()) unclassified.push_back(i);
    }
    std::vector<int> best(unclassified.size(), -1);
    tbb::parallel_for(std::size_t{0}, unclassified.size(), [&](std::size_t u) {
      const std::uint64_t id = c.meshes[unclassified[u]].id;
      std::vector<double> votes(name_of.size(), 0.0);
      for (const auto& m : ms.scales) {
        for (std::size_t p = 0; p < points; ++p) {
          const std::vector<index::StoredEntry> list = m->StoredList({id, static_cast<std::uint32_t>(p)});
          int rank = 0;
          for (std::size_t i = 0; i < list.size() && i < r; ++i) {
            const int cls = m->ClassOf(list[i].first);
            if (cls < 0) continue;
            ++rank;
            votes[static_cast<std::size_t>(cls)] += engine::DcgWeight(engine::DistinctionMetric::kDcg, rank);
          }
        }
      }
      double top = 0;
      for (std::size_t k = 0; k < votes.size(); ++k) {
        if (votes[k] > top) {
          top = votes[k];
          best[u] = static_cast<int>(k);
        }
      }
    });
    for (std::size_t u = 0; u < unclassified.size(); ++u) {
      if (best[u] >= 0) mine.emplace_back(c.meshes[unclassified[u]].id, *name_of[static_cast<std::size_t>(best[u])]);
    }
  }
  if (shards.single()) return mine;
  // Every shard's predictions, in id order: the state each shard stores is the same.
  ByteWriter w;
  w.Put<std::uint64_t>(mine.size());
  for (const auto& [id, name] : mine) {
    w.Put(id);
    w.PutString(name);
  }
  std::vector<std::pair<std::uint64_t, std::string>> all;
  SHAPEDB_RETURN_IF_ERROR(ForEachPart(shards.AllGather(w.Take()), [&](std::size_t, ByteReader& in) -> Status {
    std::uint64_t count = 0;
    SHAPEDB_RETURN_IF_ERROR(in.Get(&count));
    for (std::uint64_t i = 0; i < count; ++i) {
      std::pair<std::uint64_t, std::string> e;
      SHAPEDB_RETURN_IF_ERROR(in.Get(&e.first));
      SHAPEDB_RETURN_IF_ERROR(in.GetString(&e.second));
      all.push_back(std::move(e));
    }
    return Status::OK();
  }));
  std::sort(all.begin(), all.end());
  return all;
}

}  // namespace

Result<ComputedDistinction> ComputeDistinction(const storage::Store& store, const storage::Store::Snapshot* snap,
                                               const storage::DescriptorConfig& config,
                                               const storage::DistinctionState& state,
                                               const std::vector<storage::LikelihoodModel>* fixed_models,
                                               const ClassOverride* classes, Shards* shards_in,
                                               bool stored_lists) {
  Shards& shards = shards_in != nullptr ? *shards_in : *LocalShards();
  SHAPEDB_ASSIGN_OR_RETURN(const engine::DistinctionMetric metric, engine::ParseMetric(state.metric));
  if (!shards.single() && !state.maintained) {
    return Status::NotSupported(
        "exact distinction (full lists) needs every mesh in one process: a sharded database maintains distinction");
  }
  if (stored_lists && (!shards.single() || !state.maintained)) {
    return Status::NotSupported("distinction from the stored lists needs a maintained database on one process");
  }
  ComputedDistinction out;
  out.state = state;
  SHAPEDB_RETURN_IF_ERROR(shards.Agree(store.ForEachMesh(snap, [&](const MeshInfo& m) {
    out.meshes.push_back(m);
    if (classes != nullptr) {
      const auto it = classes->find(m.id);
      out.meshes.back().class_name = it == classes->end() ? std::string() : it->second;
    }
    return Status::OK();
  })));
  std::vector<MeshInfo>& meshes = out.meshes;
  // Every shard's meshes (mesh, class; empty: unclassified), in id order: classes are numbered
  // by their first mesh, and rows pooled, in that order on every shard alike.
  std::vector<std::pair<MeshId, std::string>> everywhere;
  std::map<std::string, int> class_index;
  std::vector<std::pair<std::uint64_t, int>> remote;  // other shards' classified meshes
  std::map<MeshId, std::size_t> global;               // every mesh's position among all
  std::vector<int> class_of_mesh;
  const auto index_classes = [&]() -> Status {
    everywhere.clear();
    for (const MeshInfo& m : meshes) everywhere.emplace_back(m.id, m.class_name);
    SHAPEDB_ASSIGN_OR_RETURN(everywhere, AllClassified(shards, everywhere));
    class_index.clear();
    remote.clear();
    global.clear();
    for (const auto& [id, cls] : everywhere) {
      global.emplace(id, global.size());
      if (!InLists(out.state, cls)) continue;
      const int class_id =
          cls.empty() ? -1 : class_index.emplace(cls, static_cast<int>(class_index.size())).first->second;
      if (!shards.Owns(id)) remote.emplace_back(id, class_id);
    }
    class_of_mesh.clear();
    for (const MeshInfo& m : meshes) class_of_mesh.push_back(m.class_name.empty() ? -1 : class_index.at(m.class_name));
    return Status::OK();
  };
  SHAPEDB_RETURN_IF_ERROR(index_classes());
  out.state.classified_meshes = static_cast<std::uint64_t>(
      std::count_if(everywhere.begin(), everywhere.end(), [](const auto& m) { return !m.second.empty(); }));
  // A build (models to fit) is unsupervised when fewer than two meshes are classified: with
  // nothing to measure a list against, distinction is measured against pseudo-classes of the
  // meshes' global shape, over every mesh. A recomputation of a stored state (the deep check:
  // models given) keeps that state's mode and pseudo-classes, whatever labels changed since.
  if (fixed_models == nullptr && out.state.classified_meshes < 2 && everywhere.size() >= 2) {
    SHAPEDB_ASSIGN_OR_RETURN(out.state.pseudo_classes, FitPseudoClassesEverywhere(store, snap, meshes, global, shards));
  }
  // Each mesh's distinction class where it is not its own class: the pseudo-class, or the
  // class the build predicted (a state with predictions: the second step of a build, or the
  // recomputation of a stored one).
  if (out.state.unsupervised() || !out.state.predicted_classes.empty()) {
    for (MeshInfo& m : meshes) {
      SHAPEDB_ASSIGN_OR_RETURN(m.class_name, DistinctionClassOf(store, snap, out.state, m));
    }
    SHAPEDB_RETURN_IF_ERROR(index_classes());
  }
  out.population = static_cast<std::uint64_t>(std::count_if(
      everywhere.begin(), everywhere.end(), [&](const auto& m) { return InLists(out.state, m.second); }));
  if (out.population < 2) return out;  // nothing to measure distinction against
  const auto listed = [&](std::size_t i) { return InLists(out.state, meshes[i].class_name); };
  // Approximate lists (index/approximate_lists.h) where a maintained build on one process has
  // at least approximate_lists_from meshes in its lists. Only a build decides: a recomputation
  // of a stored state (models given: the deep check) keeps what the state says, so that an
  // exact state grown past the size by inserts is still recomputed exactly.
  if (!stored_lists && fixed_models == nullptr) {
    const bool approximate = state.maintained && shards.single() && out.state.approximate_lists_from > 0 &&
                             out.population >= out.state.approximate_lists_from;
    const index::ApproximateListOptions graph;
    out.state.list_search_breadth = approximate ? static_cast<std::uint32_t>(graph.search_breadth) : 0;
    out.state.list_search_stride = approximate ? static_cast<std::uint32_t>(graph.search_stride) : 0;
    // Maintained scores are kept as gains wherever the metric has one, so that a class's size
    // changing rescores nothing (index::RListOptions::score_gains).
    out.state.score_gains = state.maintained && engine::ScoreIsGainOverIdeal(metric);
  }

  std::vector<storage::SampleRecord> samples;
  Status read = Status::OK();
  for (const MeshInfo& m : meshes) {
    Result<storage::SampleRecord> s = store.ReadSamples(snap, m.id);
    if (!s.ok()) {
      read = s.status();
      break;
    }
    samples.push_back(std::move(*s));
  }
  SHAPEDB_RETURN_IF_ERROR(shards.Agree(read));
  const std::size_t scales = config.options.scales.size();
  const int points = config.options.points;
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
      c.listed = listed(i);
      c.likelihood.resize(scales);
      c.predicted.resize(scales);
    }
  }
  // Per scale and mesh: the records to write.
  out.dist.assign(scales, std::vector<storage::DistinctionRecord>(meshes.size()));
  out.rtds.assign(scales, std::vector<storage::RtdRecord>(meshes.size()));
  out.features.assign(scales, std::vector<storage::FeatureRecord>(meshes.size()));
  out.models.resize(scales);
  for (std::size_t k = 0; k < scales; ++k) {
    const auto scale = static_cast<std::uint8_t>(k);
    engine::DescriptorSet set;
    set.features.resize(static_cast<Eigen::Index>(meshes.size()) * points, 0);
    set.class_of_mesh = class_of_mesh;
    set.unclassified_listed = out.state.lists_every_mesh();
    set.first_row.push_back(0);
    // Every shard has descriptors of one width: that of the scale's basis.
    Eigen::Index width = 0;
    read = Status::OK();
    for (std::size_t i = 0; i < meshes.size() && read.ok(); ++i) {
      Result<storage::DescriptorBlock> b = store.ReadDescriptor(snap, kind, scale, meshes[i].id);
      if (!b.ok()) {
        read = b.status();
        break;
      }
      if (width == 0) {
        width = b->values.cols();
        set.features.resize(set.features.rows(), width);
      }
      if (b->values.rows() != points || b->values.cols() != width) {
        read = Status::Corruption(std::string("compressed ") + storage::KindName(kind) + " of mesh " +
                                  std::to_string(meshes[i].id) + " has the wrong shape");
        break;
      }
      set.features.middleRows(static_cast<Eigen::Index>(i) * points, points) = b->values;
      set.first_row.push_back(static_cast<int>((i + 1) * static_cast<std::size_t>(points)));
    }
    SHAPEDB_RETURN_IF_ERROR(shards.Agree(read));
    if (!shards.single()) {
      std::uint64_t widest = 0;
      ByteWriter w;
      w.Put<std::uint64_t>(static_cast<std::uint64_t>(width));
      SHAPEDB_RETURN_IF_ERROR(ForEachPart(shards.AllGather(w.Take()), [&](std::size_t, ByteReader& r) {
        std::uint64_t theirs = 0;
        SHAPEDB_RETURN_IF_ERROR(r.Get(&theirs));
        widest = std::max(widest, theirs);
        return Status::OK();
      }));
      if (width == 0) set.features.resize(set.features.rows(), static_cast<Eigen::Index>(widest));
    }
    engine::Stopwatch t;
    const Eigen::Index rows = set.features.rows();
    // Per row: the score (NaN for unclassified meshes) and, in exact mode, the RTD.
    std::vector<float> score(static_cast<std::size_t>(rows), std::nanf(""));
    engine::BatchDistinction bd;
    if (maintained) {
      index::RListOptions ro;
      ro.r = static_cast<int>(state.truncation);
      ro.metric = metric;
      ro.distributed = !shards.single();
      ro.approximate.search_breadth = static_cast<int>(out.state.list_search_breadth);
      ro.approximate.search_stride = static_cast<int>(std::max<std::uint32_t>(1, out.state.list_search_stride));
      ro.score_gains = out.state.score_gains;
      auto m = std::make_unique<index::RListMaintainer>(static_cast<int>(set.features.cols()), ro);
      std::vector<index::RListMaintainer::BulkMesh> bulk;
      std::vector<MeshId> held;
      std::vector<std::vector<std::vector<float>>> held_rows(1);
      for (std::size_t i = 0; i < meshes.size(); ++i) {
        if (!listed(i)) continue;
        const float* first = set.features.row(static_cast<Eigen::Index>(i) * points).data();
        bulk.push_back({meshes[i].id, class_of_mesh[i],
                        std::vector<float>(first, first + static_cast<std::ptrdiff_t>(points) * set.features.cols())});
        if (!shards.single()) {
          held.push_back(meshes[i].id);
          held_rows[0].push_back(bulk.back().descriptors);
        }
      }
      if (stored_lists) {
        // The stored lists as a reopen loads them (distances measured again, order checked).
        std::set<MeshId> loaded;
        for (const auto& b : bulk) loaded.insert(b.mesh);
        SHAPEDB_RETURN_IF_ERROR(m->BeginLoad(std::move(bulk)));
        SHAPEDB_RETURN_IF_ERROR(
            store.ForEachRList(snap, scale, [&](MeshId id, std::uint32_t p, storage::RListRecord&& r) -> Status {
              if (!loaded.contains(id) || p >= static_cast<std::uint32_t>(points)) return Status::OK();
              return m->LoadList({id, p}, r.list);
            }));
        SHAPEDB_RETURN_IF_ERROR(m->FinishLoad());
      } else {
        SHAPEDB_RETURN_IF_ERROR(shards.Agree(m->BuildHeld(std::move(bulk), remote)));
        // Every other shard's classified meshes, a shard's at a time: each list takes the
        // nearest of them in.
        SHAPEDB_RETURN_IF_ERROR(ForEachRemoteBlock(
            shards, held, held_rows, [&](std::size_t, const auto& ids, const auto& r) { return m->MergeBlock(ids, r); }));
        m->FinishBuild();
      }
      // The scores themselves (what the predictor learns), whichever way the records keep them.
      for (std::size_t i = 0; i < meshes.size(); ++i) {
        if (class_of_mesh[i] < 0) continue;
        for (int p = 0; p < points; ++p) {
          score[i * static_cast<std::size_t>(points) + static_cast<std::size_t>(p)] =
              static_cast<float>(m->NormalizedScore({meshes[i].id, static_cast<std::uint32_t>(p)}));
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
    out.distinction_seconds += t.Restart();

    // A row's place among every shard's rows: its mesh's position among all, then its point.
    const auto global_row = [&](std::size_t i, int p) {
      return global.at(meshes[i].id) * static_cast<std::size_t>(points) + static_cast<std::size_t>(p);
    };
    storage::LikelihoodModel& model = out.models[k];
    if (fixed_models != nullptr) {
      model = (*fixed_models)[k];
    } else {
      // The Gaussian of all descriptors at this scale (evenly subsampled when there are many);
      // under overridden classes, of the meshes in the lists only (a held-out mesh takes no
      // part; an unclassified one in the lists is of the database). The pool runs over every
      // shard's meshes in id order; each shard sends the rows of its own that it takes.
      const auto pooled_out = [&](const std::string& cls) { return classes != nullptr && !InLists(out.state, cls); };
      std::size_t pooled = 0;
      for (const auto& [id, cls] : everywhere) pooled += pooled_out(cls) ? 0 : points;
      const std::size_t stride = GaussianFitStride(pooled);
      std::vector<std::uint64_t> taken_at;  // positions among the fit rows
      std::vector<Eigen::Index> taken;      // rows of set.features
      std::size_t at = 0;                   // the pool's position of the next mesh's first row
      std::size_t i = 0;                    // this shard's meshes, met in id order
      for (const auto& [id, cls] : everywhere) {
        // A mesh held here moves `i` on whether or not it is pooled: a held-out mesh once
        // stopped it, and every row pooled after it was never taken (the fit then read
        // uninitialized rows).
        const bool here = i < meshes.size() && meshes[i].id == id;
        const std::size_t mine = i;
        if (here) ++i;
        if (pooled_out(cls)) continue;
        for (int p = 0; p < points; ++p, ++at) {
          if (here && at % stride == 0) {
            taken_at.push_back(at / stride);
            taken.push_back(static_cast<Eigen::Index>(mine) * points + p);
          }
        }
      }
      model.generation = state.generation;
      const Eigen::Index fit_count = static_cast<Eigen::Index>((pooled + stride - 1) / stride);
      if (shards.single()) {
        if (static_cast<Eigen::Index>(taken.size()) != fit_count) {
          return Status::Internal("the likelihood fit took " + std::to_string(taken.size()) + " of its " +
                                  std::to_string(fit_count) + " rows");
        }
        engine::RowMatrixXf fit_rows(fit_count, set.features.cols());
        for (std::size_t r = 0; r < taken.size(); ++r) {
          fit_rows.row(static_cast<Eigen::Index>(taken_at[r])) = set.features.row(taken[r]);
        }
        SHAPEDB_ASSIGN_OR_RETURN(model.gaussian, engine::FitGaussian(fit_rows));
      } else {
        engine::RowMatrixXf mine(static_cast<Eigen::Index>(taken.size()), set.features.cols());
        for (std::size_t r = 0; r < taken.size(); ++r)
          mine.row(static_cast<Eigen::Index>(r)) = set.features.row(taken[r]);
        ByteWriter w;
        w.PutVector(taken_at);
        PutMatrix(&w, mine);
        SHAPEDB_RETURN_IF_ERROR(FitOnRoot(
            shards, w.Take(),
            [&](const std::vector<std::string>& parts, storage::LikelihoodModel* fitted) -> Status {
              engine::RowMatrixXf fit_rows(fit_count, set.features.cols());
              Eigen::Index filled = 0;
              SHAPEDB_RETURN_IF_ERROR(ForEachPart(parts, [&](std::size_t, ByteReader& r) -> Status {
                std::vector<std::uint64_t> where;
                engine::RowMatrixXf part;
                SHAPEDB_RETURN_IF_ERROR(r.GetVector(&where));
                SHAPEDB_RETURN_IF_ERROR(GetMatrix(&r, &part));
                if (part.rows() != static_cast<Eigen::Index>(where.size()) || part.cols() != fit_rows.cols()) {
                  return Status::Corruption("a shard's fit rows have the wrong shape");
                }
                for (std::size_t r2 = 0; r2 < where.size(); ++r2) {
                  if (static_cast<Eigen::Index>(where[r2]) >= fit_count)
                    return Status::Corruption("a shard's fit row is misplaced");
                  fit_rows.row(static_cast<Eigen::Index>(where[r2])) = part.row(static_cast<Eigen::Index>(r2));
                }
                filled += part.rows();
                return Status::OK();
              }));
              if (filled != fit_count) return Status::Corruption("the shards' likelihood fit rows do not fill it");
              SHAPEDB_ASSIGN_OR_RETURN(fitted->gaussian, engine::FitGaussian(fit_rows));
              return Status::OK();
            },
            &model));
      }
    }
    Eigen::VectorXd like = model.gaussian.LogLikelihood(set.features);
    if (fixed_models == nullptr) {
      // The predictor, from every classified row's likelihood and score in one database's row
      // order.
      std::vector<double> train_like, train_score;
      std::vector<std::uint64_t> train_at;
      for (std::size_t i = 0; i < meshes.size(); ++i) {
        for (int p = 0; p < points; ++p) {
          const std::size_t r = i * static_cast<std::size_t>(points) + static_cast<std::size_t>(p);
          const float sc = score[r];
          if (std::isnan(sc)) continue;
          train_like.push_back(like[static_cast<Eigen::Index>(r)]);
          train_score.push_back(sc);
          train_at.push_back(global_row(i, p));
        }
      }
      if (shards.single()) {
        FitPredictor(train_like, train_score, &model);
      } else {
        ByteWriter w;
        w.PutVector(train_at);
        w.PutVector(train_like);
        w.PutVector(train_score);
        SHAPEDB_RETURN_IF_ERROR(FitOnRoot(
            shards, w.Take(),
            [&](const std::vector<std::string>& parts, storage::LikelihoodModel* fitted) -> Status {
              std::vector<std::tuple<std::uint64_t, double, double>> all;
              SHAPEDB_RETURN_IF_ERROR(ForEachPart(parts, [&](std::size_t, ByteReader& r) -> Status {
                std::vector<std::uint64_t> where;
                std::vector<double> l, sc;
                SHAPEDB_RETURN_IF_ERROR(r.GetVector(&where));
                SHAPEDB_RETURN_IF_ERROR(r.GetVector(&l));
                SHAPEDB_RETURN_IF_ERROR(r.GetVector(&sc));
                if (l.size() != where.size() || sc.size() != where.size()) {
                  return Status::Corruption("a shard's predictor rows are malformed");
                }
                for (std::size_t j = 0; j < where.size(); ++j) all.emplace_back(where[j], l[j], sc[j]);
                return Status::OK();
              }));
              std::sort(all.begin(), all.end());
              std::vector<double> l, sc;
              for (const auto& [where, li, si] : all) {
                l.push_back(li);
                sc.push_back(si);
              }
              FitPredictor(l, sc, fitted);
              return Status::OK();
            },
            &model));
      }
    }
    const Prediction prediction = Predict(model, std::move(like));
    tbb::parallel_for(std::size_t{0}, meshes.size(), [&](std::size_t i) {
      storage::DistinctionRecord& d = out.dist[k][i];
      d.generation = state.generation;
      std::vector<double> priority(static_cast<std::size_t>(points));
      const bool labelled = class_of_mesh[i] >= 0;
      for (int p = 0; p < points; ++p) {
        const std::size_t row = i * static_cast<std::size_t>(points) + static_cast<std::size_t>(p);
        d.scores.push_back(score[row]);
        d.likelihood.push_back(static_cast<float>(prediction.likelihood[static_cast<Eigen::Index>(row)]));
        d.predicted.push_back(static_cast<float>(prediction.predicted[row]));
        priority[static_cast<std::size_t>(p)] =
            SelectionPriority(out.state.unsupervised(), labelled ? score[row] : NAN, d.likelihood.back());
      }
      if (maintained) {
        // Records come from the one function incremental maintenance uses too.
        MaintainedState::MeshCache& c = ms->meshes.at(meshes[i].id);
        c.likelihood[k] = d.likelihood;
        c.predicted[k] = d.predicted;
        MeshScaleRecords r = MaintainedMeshRecords(*ms->scales[k], meshes[i].id, c, k, out.state, points);
        out.dist[k][i] = std::move(r.dist);
        out.rtds[k][i] = std::move(r.rtd);
        out.features[k][i] = std::move(r.features);
        return;
      }
      storage::RtdRecord& r = out.rtds[k][i];
      r.generation = state.generation;
      r.ranks = bd.rtd_ranks;
      if (listed(i)) {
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
    out.model_seconds += t.Seconds();
  }
  if (maintained) {
    ms->models = out.models;
    ms->state = out.state;
    out.maintained = std::move(ms);
  }
  return out;
}

Result<ComputedDistinction> ComputeBuildDistinction(const storage::Store& store, const storage::Store::Snapshot* snap,
                                                    const storage::DescriptorConfig& config,
                                                    const storage::DistinctionState& state, bool predict_classes,
                                                    const ClassOverride* classes, Shards* shards_in) {
  Shards& shards = shards_in != nullptr ? *shards_in : *LocalShards();
  SHAPEDB_ASSIGN_OR_RETURN(ComputedDistinction first,
                           ComputeDistinction(store, snap, config, state, nullptr, classes, &shards));
  // Every condition is the same on every shard (the state, and whether anything was computed),
  // so that all of them take part in the exchange of PredictClasses or none does.
  if (!predict_classes || !first.computed() || !first.state.maintained || first.state.unsupervised() ||
      !first.state.lists_every_mesh()) {
    return first;
  }
  using Predictions = std::vector<std::pair<std::uint64_t, std::string>>;
  SHAPEDB_ASSIGN_OR_RETURN(Predictions predicted,
                           PredictClasses(first, static_cast<std::size_t>(config.options.points), shards));
  if (predicted.empty()) return first;
  // The distinction again, each predicted mesh measured against its class (that state names the
  // predictions, which ComputeDistinction reads through DistinctionClassOf).
  storage::DistinctionState again = state;
  again.predicted_classes = std::move(predicted);
  const double distinction_seconds = first.distinction_seconds, model_seconds = first.model_seconds;
  first = ComputedDistinction();  // its lists and records freed: the build's peak stays one state's
  SHAPEDB_ASSIGN_OR_RETURN(ComputedDistinction second,
                           ComputeDistinction(store, snap, config, again, nullptr, classes, &shards));
  second.distinction_seconds += distinction_seconds;
  second.model_seconds += model_seconds;
  return second;
}

DescriptorType BuildDescriptor(const BuildOptions& options, const storage::DescriptorConfig& config,
                               const std::optional<storage::DistinctionState>& old_state) {
  if (options.descriptor) return *options.descriptor;
  if (old_state) return static_cast<DescriptorType>(old_state->descriptor_type);
  return config.options.fsd ? kDefaultDescriptor : DescriptorType::kHsd;
}

Result<storage::DistinctionState> DistinctionStateFor(const BuildOptions& options,
                                                      const storage::DescriptorConfig& config,
                                                      const std::optional<storage::DistinctionState>& old_state,
                                                      std::uint64_t pca_generation) {
  SHAPEDB_ASSIGN_OR_RETURN(const engine::DistinctionMetric metric, engine::ParseMetric(options.distinction_metric));
  SHAPEDB_RETURN_IF_ERROR(fields::Validate(options));
  const DescriptorType descriptor = BuildDescriptor(options, config, old_state);
  if (descriptor != DescriptorType::kHsd && descriptor != DescriptorType::kFsd) {
    return Status::InvalidArgument("distinction is computed on HSD or FSD descriptors");
  }
  if (descriptor == DescriptorType::kFsd && !config.options.fsd) {
    return Status::FailedPrecondition("this database does not describe FSDs (created with fsd = false)");
  }
  storage::DistinctionState state;
  state.generation = (old_state ? old_state->generation : 0) + 1;
  state.metric = engine::MetricName(metric);
  // The mode and R: as asked, or the database's own; a database never built becomes live.
  const bool keep = options.mode == BuildMode::kKeep && old_state.has_value();
  state.maintained = options.mode == BuildMode::kMaintained || (options.mode == BuildMode::kKeep && !keep) ||
                     (keep && old_state->maintained);
  if (options.truncation > 0) {
    state.truncation = static_cast<std::uint32_t>(options.truncation);
  } else if (keep) {
    state.truncation = old_state->truncation;
  } else {
    state.truncation = state.maintained ? static_cast<std::uint32_t>(kDefaultMaintainedR) : 0;
  }
  state.min_length = options.min_length;
  state.max_features = static_cast<std::uint32_t>(options.max_features);
  state.approximate_lists_from = state.maintained ? static_cast<std::uint64_t>(options.approximate_lists_from) : 0;
  state.descriptor_type = static_cast<std::uint8_t>(descriptor);
  state.pca_generation = pca_generation;
  // Unclassified meshes are in the lists too: with few labels, a partly labeled collection
  // was searched worse than with none (docs/benchmarks.md, "Partly labeled collections") while
  // its unclassified meshes had no lists and no RTDs of their own.
  state.lists_unclassified = true;
  return state;
}

Status BuildDistinction(storage::Store* store, const storage::DescriptorConfig& config, std::uint64_t pca_generation,
                        const BuildOptions& options, BuildReport* report, std::unique_ptr<MaintainedState>* maintained,
                        Shards& shards) {
  SHAPEDB_ASSIGN_OR_RETURN(std::optional<storage::DistinctionState> old_state, store->ReadDistinctionState(nullptr));
  SHAPEDB_ASSIGN_OR_RETURN(storage::DistinctionState state,
                           DistinctionStateFor(options, config, old_state, pca_generation));
  SHAPEDB_ASSIGN_OR_RETURN(
      ComputedDistinction c,
      ComputeBuildDistinction(*store, nullptr, config, state, options.predict_classes, nullptr, &shards));
  report->classified_meshes = c.state.classified_meshes;
  // What the distinction is (or, with fewer than two meshes, would be) computed on.
  report->descriptor = static_cast<DescriptorType>(state.descriptor_type);
  report->unsupervised = c.state.unsupervised();
  report->pseudo_classes = static_cast<std::uint64_t>(c.state.pseudo_classes.rows());
  report->predicted_classes = static_cast<std::uint64_t>(c.state.predicted_classes.size());
  if (!c.computed()) return Status::OK();
  report->distinction_seconds = c.distinction_seconds;
  report->model_seconds = c.model_seconds;
  std::vector<const index::RListMaintainer*> lists;
  if (c.maintained) {
    for (const auto& m : c.maintained->scales) lists.push_back(m.get());
  }
  SHAPEDB_RETURN_IF_ERROR(WriteDistinction(store, config, &c, lists, options, report, shards));
  if (c.maintained) {
    c.maintained->state = c.state;
    if (maintained != nullptr) *maintained = std::move(c.maintained);
  }
  return Status::OK();
}

Status WriteDistinction(storage::Store* store, const storage::DescriptorConfig& config, ComputedDistinction* computed,
                        const std::vector<const index::RListMaintainer*>& lists, const BuildOptions& options,
                        BuildReport* report, Shards& shards) {
  const ComputedDistinction& c = *computed;
  storage::DistinctionState state = c.state;
  state.seconds = c.distinction_seconds;
  const std::size_t scales = config.options.scales.size();
  const std::vector<MeshInfo>& meshes = c.meshes;
  if (state.maintained && lists.size() != scales) return Status::Internal("maintained lists missing for a scale");

  // Write: the models and an incomplete state (and, leaving a maintained mode or starting it
  // again, no stale R-lists), the meshes in groups, then the complete state.
  const engine::Stopwatch write_time;
  {
    storage::Store::Batch batch;
    for (std::size_t k = 0; k < scales; ++k) batch.PutLikelihood(static_cast<std::uint8_t>(k), c.models[k]);
    batch.PutDistinctionState(state);
    Status staged = store->DeleteEveryRList(&batch);
    if (staged.ok()) staged = store->Write(batch, false);
    SHAPEDB_RETURN_IF_ERROR(shards.Agree(staged));
  }
  // Each shard writes its own meshes (a cancellation on one stops every one after its part).
  SHAPEDB_RETURN_IF_ERROR(shards.Agree([&]() -> Status {
    constexpr std::size_t kGroup = 64;
    for (std::size_t g = 0; g < meshes.size(); g += kGroup) {
      storage::Store::Batch batch;
      for (std::size_t i = g; i < std::min(meshes.size(), g + kGroup); ++i) {
        for (std::size_t k = 0; k < scales; ++k) {
          const auto scale = static_cast<std::uint8_t>(k);
          batch.PutDistinction(scale, meshes[i].id, c.dist[k][i]);
          batch.PutRtd(scale, meshes[i].id, c.rtds[k][i]);
          batch.PutFeatures(scale, meshes[i].id, c.features[k][i]);
          if (!state.maintained) continue;
          for (std::uint32_t p = 0; p < static_cast<std::uint32_t>(config.options.points); ++p) {
            const index::Label l{meshes[i].id, p};
            if (lists[k]->ListLength(l) == 0) continue;  // unclassified: no list
            batch.PutRList(scale, meshes[i].id, p, MaintainedList(*lists[k], l, state.generation));
          }
        }
      }
      SHAPEDB_RETURN_IF_ERROR(store->Write(batch, false));
      if (options.progress && !options.progress(std::min(meshes.size(), g + kGroup), meshes.size())) {
        return Status::Cancelled("build cancelled while writing distinction; run it again to finish");
      }
    }
    return Status::OK();
  }()));
  // The complete state: on every shard or on none.
  state.complete = true;
  state.built_unix_ms = engine::NowUnixMs();
  if (!shards.single()) {
    // The state is every shard's alike, its time and timing shard 0's.
    ByteWriter w;
    w.Put(state.built_unix_ms);
    w.Put(state.seconds);
    const std::string bytes = shards.Broadcast(w.Take(), 0);
    ByteReader r(bytes);
    SHAPEDB_RETURN_IF_ERROR(shards.Agree(r.Get(&state.built_unix_ms)));
    SHAPEDB_RETURN_IF_ERROR(shards.Agree(r.Get(&state.seconds)));
  }
  storage::Store::Batch last;
  last.PutDistinctionState(state);
  SHAPEDB_RETURN_IF_ERROR(CommitEverywhere(shards, store, last, true));
  report->write_seconds = write_time.Seconds();
  report->distinction_generation = state.generation;
  report->maintained = state.maintained;
  report->truncation = static_cast<int>(state.truncation);
  report->descriptor = static_cast<DescriptorType>(state.descriptor_type);
  computed->state = state;
  return Status::OK();
}

}  // namespace shapedb
