#include "api/feature_index.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <numeric>
#include <optional>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "engine/common/parallel.h"
#include "engine/common/random.h"
#include "engine/distinction/selection.h"
#include "engine/pds/ranking.h"
#include "engine/pds/search.h"

namespace shapedb {
namespace {

// One mesh's features at one scale, or null (both) when it has no distinction there yet.
struct MeshScaleFeatures {
  std::shared_ptr<const engine::PdsFeatures> full, selected;
  std::vector<double> priority, predicted;
  double min_length = 0;
};

// A mesh's distinction records at one scale, as stored (or as a build would store them).
struct ScaleRecords {
  std::optional<storage::RtdRecord> rtd;
  std::optional<storage::FeatureRecord> features;
  std::optional<storage::DistinctionRecord> dist;
};

// Where Assemble takes each mesh's records: (position in the meshes, the mesh, scale) -> its
// records.
using RecordSource = std::function<Result<ScaleRecords>(std::size_t, const MeshInfo&, std::uint8_t)>;

MeshScaleFeatures MakeMeshScale(const storage::SampleRecord& samples, const Eigen::Vector3d& center, double chord,
                                storage::DescriptorBlock desc, ScaleRecords rec, bool unsupervised,
                                bool in_population, int population) {
  MeshScaleFeatures out;
  if (!rec.rtd || !rec.features || !rec.dist) return out;  // inserted after the last build
  const storage::RtdRecord& r = *rec.rtd;
  const storage::FeatureRecord& f = *rec.features;
  const storage::DistinctionRecord& d = *rec.dist;
  for (std::size_t p = 0; p < d.scores.size(); ++p) {
    out.priority.push_back(SelectionPriority(unsupervised, d.scores[p], d.likelihood[p]));
    // What a fast query by id ranks its features by: as a query from a file would.
    out.predicted.push_back(QueryPriority(unsupervised, d.likelihood[p], d.predicted[p]));
  }
  out.min_length = f.min_length;
  engine::PdsFeatures all;
  all.positions = samples.positions;
  all.normals = samples.normals;
  all.descriptors = std::move(desc.values);
  all.ravg = samples.mean_distance;
  all.mean_chord = chord;
  all.center = center;
  all.distinction = out.priority;
  const std::size_t cols = r.ranks.size();
  if (r.distances.size() == cols * static_cast<std::size_t>(all.positions.rows())) {
    // A mesh's lists rank the other meshes of the population (InLists: every mesh, or in a
    // state stored before issue 36 the classified ones); a stored mapping that ends before
    // them is a maintained prefix, and its tail is extrapolated.
    for (Eigen::Index p = 0; p < all.positions.rows(); ++p) {
      const float* row = r.distances.data() + static_cast<std::size_t>(p) * cols;
      all.rtd.emplace_back(r.ranks, std::vector<float>(row, row + cols),
                           in_population ? population - 1 : 0);
    }
  }
  // A mesh not in the lists (unclassified, in a state that lists classified meshes only) has
  // no mapping: as a target, its side of C_rank is the query's (engine::CorrespondenceCost); as
  // a query by id, its RTDs are measured against the population as a query from a file's are
  // (QueryById). (Round 2
  // gave it an all-zero mapping, which maps every distance to the last rank: such targets lost
  // every pair to the rank threshold, and a query by id ranked them by id alone.)
  all.Finish();
  out.selected = std::make_shared<engine::PdsFeatures>(engine::SubsetFeatures(all, f.indices));
  out.full = std::make_shared<engine::PdsFeatures>(std::move(all));
  return out;
}

// The feature sets of `meshes` (in id order) on `snap`: samples and descriptors from the store,
// distinction records from `records`, then the classified sets and the candidate indexes.
// `state` says who is of the population distinction is measured over (InLists) and how
// features are selected; `classified_total` is the population every shard holds (< 0: these
// meshes', one shard's).
Result<std::shared_ptr<FeatureSets>> Assemble(const storage::Store& store, const storage::Store::Snapshot& snap,
                                              const storage::DescriptorConfig& config, DescriptorType descriptor,
                                              std::vector<MeshInfo> meshes, const RecordSource& records,
                                              std::vector<storage::LikelihoodModel> models,
                                              const storage::DistinctionState& state, int classified_total = -1) {
  const bool unsupervised = state.unsupervised();
  auto sets = std::make_shared<FeatureSets>();
  sets->descriptor = descriptor;
  sets->sequence = snap.sequence();
  const storage::DescriptorKind kind = storage::PcaKind(descriptor);
  const std::size_t scales = config.options.scales.size();
  sets->scales = config.options.scales;
  sets->meshes = std::move(meshes);
  const std::size_t n = sets->meshes.size();
  sets->full.assign(scales, std::vector<std::shared_ptr<const engine::PdsFeatures>>(n));
  sets->selected.assign(scales, std::vector<std::shared_ptr<const engine::PdsFeatures>>(n));
  sets->priority.assign(scales, std::vector<std::vector<double>>(n));
  sets->predicted.assign(scales, std::vector<std::vector<double>>(n));
  sets->min_length.assign(scales, std::vector<double>(n, 0.0));
  const auto in_population = [&](const MeshInfo& m) { return InLists(state, m.class_name); };
  sets->classified_here =
      static_cast<int>(std::count_if(sets->meshes.begin(), sets->meshes.end(), in_population));
  sets->classified_meshes = classified_total < 0 ? sets->classified_here : classified_total;
  sets->unsupervised = unsupervised;
  const int classified_meshes = sets->classified_meshes;
  SHAPEDB_RETURN_IF_ERROR(engine::ParallelForStatus(0, n, [&](std::size_t i) -> Status {
    const MeshInfo& m = sets->meshes[i];
    SHAPEDB_ASSIGN_OR_RETURN(const storage::SampleRecord samples, store.ReadSamples(&snap, m.id));
    const double chord = engine::MeanChordLength(samples.positions);
    for (std::size_t k = 0; k < scales; ++k) {
      const auto scale = static_cast<std::uint8_t>(k);
      SHAPEDB_ASSIGN_OR_RETURN(ScaleRecords rec, records(i, m, scale));
      SHAPEDB_ASSIGN_OR_RETURN(storage::DescriptorBlock desc, store.ReadDescriptor(&snap, kind, scale, m.id));
      MeshScaleFeatures f = MakeMeshScale(samples, m.stats.center, chord, std::move(desc), std::move(rec),
                                          unsupervised, in_population(m), classified_meshes);
      if (!f.full) continue;
      sets->full[k][i] = std::move(f.full);
      sets->selected[k][i] = std::move(f.selected);
      sets->priority[k][i] = std::move(f.priority);
      sets->predicted[k][i] = std::move(f.predicted);
      sets->min_length[k][i] = f.min_length;
    }
    return Status::OK();
  }));
  sets->likelihood = std::move(models);
  sets->classified.resize(scales);
  sets->population_index.assign(n, -1);
  for (std::size_t k = 0; k < scales; ++k) {
    engine::DescriptorSet& set = sets->classified[k];
    set.first_row.push_back(0);
    Eigen::Index rows = 0;
    for (std::size_t i = 0; i < n; ++i) {
      if (sets->full[k][i] && in_population(sets->meshes[i])) rows += sets->full[k][i]->descriptors.rows();
    }
    for (std::size_t i = 0; i < n; ++i) {
      if (!sets->full[k][i] || !in_population(sets->meshes[i])) continue;
      const engine::RowMatrixXf& d = sets->full[k][i]->descriptors;
      if (set.features.size() == 0) set.features.resize(rows, d.cols());
      set.features.middleRows(set.first_row.back(), d.rows()) = d;
      if (k == 0) sets->population_index[i] = set.mesh_count();
      set.first_row.push_back(set.first_row.back() + static_cast<int>(d.rows()));
      set.class_of_mesh.push_back(0);
    }
  }
  // The candidate indexes over the selected features, one per scale (independent: in parallel).
  sets->candidates.resize(scales);
  tbb::parallel_for(std::size_t{0}, scales, [&](std::size_t k) {
    sets->candidates[k] = std::make_unique<index::CandidateIndex>(CandidateRowsAt(*sets, k), n);
  });
  return sets;
}

}  // namespace

index::CandidateRows CandidateRowsAt(const FeatureSets& sets, std::size_t k) {
  index::CandidateRows rows;
  const std::size_t n = sets.meshes.size();
  Eigen::Index total = 0, dim = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (!sets.selected[k][i]) continue;
    total += sets.selected[k][i]->descriptors.rows();
    dim = sets.selected[k][i]->descriptors.cols();
  }
  rows.rows.resize(total, dim);
  Eigen::Index at = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (!sets.selected[k][i]) continue;
    const engine::RowMatrixXf& d = sets.selected[k][i]->descriptors;
    rows.rows.middleRows(at, d.rows()) = d;
    at += d.rows();
    rows.owner.insert(rows.owner.end(), static_cast<std::size_t>(d.rows()), static_cast<std::uint32_t>(i));
    for (double v : sets.selected[k][i]->radius_ratio) rows.radius_ratio.push_back(static_cast<float>(v));
    for (double v : sets.selected[k][i]->radial_normal) rows.radial_normal.push_back(static_cast<float>(v));
  }
  return rows;
}

std::vector<index::CandidateQuery> CandidateQueries(const std::vector<const engine::PdsFeatures*>& query,
                                                    const engine::PdsSettings& settings) {
  std::vector<index::CandidateQuery> queries;
  for (const engine::PdsFeatures* f : query) {
    index::CandidateQuery q;
    q.rows = &f->descriptors;
    // Votes only from stored features that pass the correspondence's first two tests: the
    // neighbours' places go to features that can correspond (what raised the candidates'
    // recall most; docs/benchmarks.md, "Candidate stage").
    q.radius_ratio = &f->radius_ratio;
    q.radial_normal = &f->radial_normal;
    q.max_radius = settings.max_radius;
    q.max_normal = settings.max_normal;
    queries.push_back(q);
  }
  return queries;
}

int FeatureSets::Find(MeshId id) const {
  const auto it =
      std::lower_bound(meshes.begin(), meshes.end(), id, [](const MeshInfo& m, MeshId v) { return m.id < v; });
  return it != meshes.end() && it->id == id ? static_cast<int>(it - meshes.begin()) : -1;
}

FeatureIndex::FeatureIndex(const storage::Store* store, const storage::DescriptorConfig* config)
    : store_(store), config_(config) {}

Result<std::shared_ptr<const FeatureSets>> FeatureIndex::At(const storage::Store::Snapshot& snap,
                                                            int classified_total) const {
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (cache_ && cache_->sequence == snap.sequence() &&
        (classified_total < 0 || cache_->classified_meshes == classified_total)) {
      return cache_;
    }
  }
  SHAPEDB_ASSIGN_OR_RETURN(std::shared_ptr<const FeatureSets> sets, Load(snap, classified_total));
  std::lock_guard<std::mutex> lock(mu_);
  if (!cache_ || cache_->sequence <= sets->sequence) cache_ = sets;
  return sets;
}

Result<int> FeatureIndex::ClassifiedHere(const storage::Store::Snapshot& snap) const {
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (cache_ && cache_->sequence == snap.sequence()) return cache_->classified_here;
  }
  // The population distinction is measured over (InLists).
  SHAPEDB_ASSIGN_OR_RETURN(std::optional<storage::DistinctionState> state, store_->ReadDistinctionState(&snap));
  int n = 0;
  SHAPEDB_RETURN_IF_ERROR(store_->ForEachMesh(&snap, [&](const MeshInfo& m) {
    n += state && InLists(*state, m.class_name) ? 1 : 0;
    return Status::OK();
  }));
  return n;
}

Result<std::shared_ptr<const FeatureSets>> FeatureIndex::Load(const storage::Store::Snapshot& snap,
                                                              int classified_total) const {
  SHAPEDB_ASSIGN_OR_RETURN(std::optional<storage::DistinctionState> state, store_->ReadDistinctionState(&snap));
  if (!state || state->generation == 0) {
    return Status::FailedPrecondition("priority-driven search needs distinction: run build first");
  }
  std::vector<MeshInfo> meshes;
  SHAPEDB_RETURN_IF_ERROR(store_->ForEachMesh(&snap, [&](const MeshInfo& m) {
    meshes.push_back(m);
    return Status::OK();
  }));
  const std::size_t scales = config_->options.scales.size();
  SHAPEDB_ASSIGN_OR_RETURN(std::optional<std::vector<storage::LikelihoodModel>> models,
                           store_->ReadLikelihoodModels(&snap, scales));
  if (!models) return Status::FailedPrecondition("the likelihood models are missing: run build");
  const RecordSource stored = [&](std::size_t, const MeshInfo& m, std::uint8_t scale) -> Result<ScaleRecords> {
    ScaleRecords r;
    SHAPEDB_ASSIGN_OR_RETURN(r.rtd, store_->ReadRtd(&snap, scale, m.id));
    SHAPEDB_ASSIGN_OR_RETURN(r.features, store_->ReadFeatures(&snap, scale, m.id));
    SHAPEDB_ASSIGN_OR_RETURN(r.dist, store_->ReadDistinction(&snap, scale, m.id));
    return r;
  };
  SHAPEDB_ASSIGN_OR_RETURN(std::shared_ptr<FeatureSets> sets,
                           Assemble(*store_, snap, *config_, static_cast<DescriptorType>(state->descriptor_type),
                                    std::move(meshes), stored, std::move(*models), *state, classified_total));
  sets->complete = state->complete;
  sets->generation = state->generation;
  return std::shared_ptr<const FeatureSets>(std::move(sets));
}

Result<std::shared_ptr<FeatureSets>> FeatureSetsOf(const storage::Store& store, const storage::Store::Snapshot& snap,
                                                   const storage::DescriptorConfig& config,
                                                   const ComputedDistinction& c) {
  const RecordSource computed = [&](std::size_t i, const MeshInfo&, std::uint8_t scale) -> Result<ScaleRecords> {
    ScaleRecords r;
    if (c.dist.empty()) return r;  // fewer than two classified meshes: nothing was computed
    r.rtd = c.rtds[scale][i];
    r.features = c.features[scale][i];
    r.dist = c.dist[scale][i];
    return r;
  };
  SHAPEDB_ASSIGN_OR_RETURN(std::shared_ptr<FeatureSets> sets,
                           Assemble(store, snap, config, static_cast<DescriptorType>(c.state.descriptor_type), c.meshes,
                                    computed, c.models, c.state));
  sets->complete = true;
  sets->generation = c.state.generation;
  return sets;
}

std::vector<double> RandomPriorityOf(MeshId mesh, std::size_t scale, int points) {
  return engine::RandomPriorities(points, engine::DeriveSeed(0x52414e44ull, mesh * 16 + scale));
}

std::shared_ptr<FeatureSets> Reselected(const FeatureSets& sets, TargetSelection selection) {
  auto out = std::make_shared<FeatureSets>(sets);
  for (std::size_t k = 0; k < sets.scales.size(); ++k) {
    tbb::parallel_for(std::size_t{0}, sets.meshes.size(), [&](std::size_t i) {
      if (!sets.full[k][i] || !sets.selected[k][i]) return;
      const engine::PdsFeatures& all = *sets.full[k][i];
      std::vector<double> priority;
      if (selection == TargetSelection::kRandom) {
        priority = RandomPriorityOf(sets.meshes[i].id, k, static_cast<int>(all.positions.rows()));
      } else if (selection == TargetSelection::kPredicted) {
        priority = sets.predicted[k][i];
      } else {
        // §7's likelihood-based selections: the least likely descriptors first, or those
        // nearest the mesh's median likelihood (the dissertation's best-retrieving band).
        const Eigen::VectorXd l = sets.likelihood[k].gaussian.LogLikelihood(all.descriptors);
        std::vector<double> sorted(l.data(), l.data() + l.size());
        std::sort(sorted.begin(), sorted.end());
        const double median = sorted.empty() ? 0.0 : sorted[sorted.size() / 2];
        for (Eigen::Index p = 0; p < l.size(); ++p) {
          priority.push_back(selection == TargetSelection::kUnlikely ? -l[p] : -std::abs(l[p] - median));
        }
      }
      const std::vector<int> rows = engine::SelectSpread(all.positions, priority, sets.min_length[k][i],
                                                         static_cast<int>(sets.selected[k][i]->positions.rows()));
      out->selected[k][i] = std::make_shared<engine::PdsFeatures>(engine::SubsetFeatures(all, rows));
      out->priority[k][i] = priority;
      out->predicted[k][i] = std::move(priority);
    });
  }
  tbb::parallel_for(std::size_t{0}, sets.scales.size(), [&](std::size_t k) {
    out->candidates[k] = std::make_unique<index::CandidateIndex>(CandidateRowsAt(*out, k), sets.meshes.size());
  });
  return out;
}

std::vector<engine::RankToDifference> QueryRankToDifference(const engine::DescriptorSet& classified,
                                                            const engine::RowMatrixXf& descriptors) {
  const engine::RowMatrixXf dist = engine::MinDistanceToMeshes(classified, descriptors, false);
  std::vector<engine::RankToDifference> out;
  std::vector<float> sorted(static_cast<std::size_t>(dist.cols()));
  for (Eigen::Index p = 0; p < dist.rows(); ++p) {
    for (Eigen::Index m = 0; m < dist.cols(); ++m) sorted[static_cast<std::size_t>(m)] = dist(p, m);
    std::sort(sorted.begin(), sorted.end());
    out.push_back(engine::RankToDifference::FromSorted(sorted.data(), static_cast<int>(sorted.size())));
  }
  return out;
}

std::vector<engine::RankToDifference> SampledQueryRankToDifference(const engine::DescriptorSet& population,
                                                                  const engine::RowMatrixXf& descriptors,
                                                                  const std::vector<int>& exact, int sample) {
  const int n = population.mesh_count();
  std::vector<char> measured(static_cast<std::size_t>(n), 0);
  int exact_count = 0;
  for (int m : exact) {
    if (m >= 0 && m < n && !measured[static_cast<std::size_t>(m)]) measured[static_cast<std::size_t>(m)] = 1, ++exact_count;
  }
  const int others = n - exact_count;
  if (sample <= 0 || sample >= others) return QueryRankToDifference(population, descriptors);
  // `sample` of the others, evenly spread in population order (insertion order, so every part
  // of the collection is represented), each standing for others / sample of them.
  std::vector<int> rest;
  rest.reserve(static_cast<std::size_t>(others));
  for (int m = 0; m < n; ++m) {
    if (!measured[static_cast<std::size_t>(m)]) rest.push_back(m);
  }
  std::vector<int> chosen;  // population indices: the exact ones, then the sampled
  for (int m = 0; m < n; ++m) {
    if (measured[static_cast<std::size_t>(m)]) chosen.push_back(m);
  }
  for (int i = 0; i < sample; ++i) {
    chosen.push_back(rest[static_cast<std::size_t>(static_cast<std::int64_t>(i) * others / sample)]);
  }
  engine::DescriptorSet subset;
  Eigen::Index rows = 0;
  for (int m : chosen) rows += population.first_row[static_cast<std::size_t>(m) + 1] - population.first_row[static_cast<std::size_t>(m)];
  subset.features.resize(rows, population.features.cols());
  subset.first_row.push_back(0);
  for (int m : chosen) {
    const int r0 = population.first_row[static_cast<std::size_t>(m)];
    const int count = population.first_row[static_cast<std::size_t>(m) + 1] - r0;
    subset.features.middleRows(subset.first_row.back(), count) = population.features.middleRows(r0, count);
    subset.first_row.push_back(subset.first_row.back() + count);
    subset.class_of_mesh.push_back(0);
  }
  const engine::RowMatrixXf dist = engine::MinDistanceToMeshes(subset, descriptors, false);
  const auto stands_for = static_cast<float>(static_cast<double>(others) / sample);
  std::vector<engine::RankToDifference> out;
  std::vector<std::pair<float, float>> row(chosen.size());
  std::vector<float> sorted(chosen.size()), weights(chosen.size());
  for (Eigen::Index p = 0; p < dist.rows(); ++p) {
    for (std::size_t c = 0; c < chosen.size(); ++c) {
      row[c] = {dist(p, static_cast<Eigen::Index>(c)), c < static_cast<std::size_t>(exact_count) ? 1.f : stands_for};
    }
    std::sort(row.begin(), row.end());
    for (std::size_t c = 0; c < row.size(); ++c) sorted[c] = row[c].first, weights[c] = row[c].second;
    out.push_back(engine::RankToDifference::FromWeighted(sorted.data(), weights.data(), static_cast<int>(row.size()), n));
  }
  return out;
}

bool SamplesNewQueryRtds(const FeatureSets& sets, const engine::PdsSettings& settings) {
  return settings.rtd_sample > 0 && !sets.classified.empty() &&
         sets.classified.front().mesh_count() > settings.rtd_sample_from;
}

Status MeasureNewQueryRtds(const FeatureSets& sets, const std::vector<std::shared_ptr<engine::PdsFeatures>>& features,
                           const engine::PdsSettings& settings) {
  const std::size_t scales = sets.scales.size();
  if (features.size() != scales) return Status::Internal("a query's features for every scale");
  for (std::size_t k = 0; k < scales; ++k) {
    if (sets.classified[k].mesh_count() == 0) {
      return Status::FailedPrecondition("the database has no classified mesh to rank against");
    }
    features[k]->Finish();  // the candidate stage reads its geometric terms
  }
  const int population = sets.classified.front().mesh_count();
  std::vector<int> near;  // population indices (alike at every scale) of the query's candidates
  const bool sampled = SamplesNewQueryRtds(sets, settings);
  if (sampled) {
    std::vector<char> allowed(sets.meshes.size(), 0);
    for (std::size_t i = 0; i < sets.meshes.size(); ++i) allowed[i] = sets.population_index[i] >= 0;
    std::vector<const index::CandidateIndex*> indexes;
    std::vector<const engine::PdsFeatures*> query;
    for (std::size_t k = 0; k < scales; ++k) {
      indexes.push_back(sets.candidates[k].get());
      query.push_back(features[k].get());
    }
    for (std::uint32_t t : index::ProposeCandidates(indexes, CandidateQueries(query, settings), sets.meshes.size(),
                                                   settings.candidate_neighbors, settings.candidate_probes,
                                                   static_cast<std::size_t>(settings.candidates), &allowed)) {
      near.push_back(sets.population_index[t]);
    }
  }
  // The scales are independent.
  return engine::ParallelForStatus(0, scales, [&](std::size_t k) -> Status {
    if (sets.classified[k].mesh_count() != population) return Status::Internal("the population differs by scale");
    features[k]->rtd = sampled ? SampledQueryRankToDifference(sets.classified[k], features[k]->descriptors, near,
                                                              settings.rtd_sample)
                               : QueryRankToDifference(sets.classified[k], features[k]->descriptors);
    features[k]->Finish();
    return Status::OK();
  });
}

TargetFeatures::TargetFeatures(const FeatureSets& sets, std::vector<std::size_t> targets,
                               std::vector<std::size_t> scales, const engine::PdsSettings& settings)
    : targets_(std::move(targets)), scales_(std::move(scales)) {
  const bool reselect = settings.distinct && settings.max_target_features >= 0;
  features_.resize(scales_.size());
  for (std::size_t s = 0; s < scales_.size(); ++s) {
    const std::size_t k = scales_[s];
    features_[s].reserve(targets_.size());
    for (std::size_t t : targets_) {
      if (!settings.distinct) {
        features_[s].push_back(sets.full[k][t].get());
      } else if (!reselect) {
        features_[s].push_back(sets.selected[k][t].get());
      } else {
        const engine::PdsFeatures& all = *sets.full[k][t];
        const std::vector<int> rows = engine::SelectSpread(all.positions, sets.priority[k][t], sets.min_length[k][t],
                                                           settings.max_target_features);
        reselected_.push_back(std::make_unique<engine::PdsFeatures>(engine::SubsetFeatures(all, rows)));
        features_[s].push_back(reselected_.back().get());
      }
    }
  }
}

std::vector<std::size_t> SearchedTargets(const FeatureSets& sets, const std::vector<std::size_t>& eligible,
                                         const std::vector<const engine::PdsFeatures*>& query,
                                         const std::vector<std::size_t>& scales, const engine::PdsSettings& settings,
                                         std::vector<double>* votes) {
  if (settings.exhaustive || eligible.size() <= static_cast<std::size_t>(settings.candidates)) return eligible;
  std::vector<char> allowed(sets.meshes.size(), 0);
  for (std::size_t t : eligible) allowed[t] = 1;
  std::vector<const index::CandidateIndex*> indexes;
  for (std::size_t k : scales) indexes.push_back(sets.candidates[k].get());
  const std::vector<index::CandidateQuery> queries = CandidateQueries(query, settings);
  const std::vector<std::uint32_t> chosen = index::ProposeCandidates(
      indexes, queries, sets.meshes.size(), settings.candidate_neighbors, settings.candidate_probes,
      static_cast<std::size_t>(settings.candidates), &allowed, votes);
  return std::vector<std::size_t>(chosen.begin(), chosen.end());
}

TargetSearch CandidateTargets(const FeatureSets& sets, const TargetFeatures& targets,
                              const std::vector<const engine::PdsFeatures*>& query, int query_position,
                              const engine::PdsSettings& settings) {
  const std::vector<std::size_t>& all = targets.targets();
  std::vector<std::size_t> eligible;
  for (std::size_t t : all) {
    if (static_cast<int>(t) != query_position) eligible.push_back(t);
  }
  std::sort(eligible.begin(), eligible.end());
  std::vector<std::size_t> index_of(sets.meshes.size(), all.size());  // position -> index in targets()
  for (std::size_t i = 0; i < all.size(); ++i) index_of[all[i]] = i;
  TargetSearch out;
  for (std::size_t t : SearchedTargets(sets, eligible, query, targets.scales(), settings, &out.votes)) {
    out.searched.push_back(index_of[t]);
  }
  std::sort(out.searched.begin(), out.searched.end());
  return out;
}

std::vector<engine::TargetTally> TallyTargets(const TargetFeatures& targets,
                                              const std::vector<const engine::PdsFeatures*>& query,
                                              const std::vector<const std::vector<double>*>& predicted,
                                              const std::vector<std::size_t>& searched,
                                              const engine::PdsSettings& settings) {
  std::vector<engine::ScaleSearch> search(targets.scales().size());
  for (std::size_t s = 0; s < search.size(); ++s) {
    search[s].query = query[s];
    search[s].query_priority = predicted[s];
    search[s].weight = engine::ScaleWeight(settings, targets.scales()[s]);
    for (std::size_t i : searched) search[s].targets.push_back(targets.AtScale(s)[i]);
  }
  return engine::SearchAndRank(search, settings).tallies;
}

std::vector<std::size_t> OrderTargets(const TargetFeatures& targets, const TargetSearch& search,
                                      const std::vector<engine::TargetTally>& tallies, int query_position,
                                      double missing_cost) {
  const std::vector<std::size_t>& all = targets.targets();
  const std::size_t n = all.size();
  std::vector<std::size_t> out;
  out.reserve(n);
  std::vector<char> placed(n, 0);
  for (std::size_t r : engine::OrderByTally(tallies, missing_cost)) {
    out.push_back(search.searched[r]);
    placed[search.searched[r]] = 1;
  }
  // The targets that were no candidates follow, most votes first, then in order.
  std::vector<std::size_t> rest;
  for (std::size_t i = 0; i < n; ++i) {
    if (!placed[i] && static_cast<int>(all[i]) != query_position) rest.push_back(i);
  }
  const auto vote = [&](std::size_t i) { return search.votes.empty() ? 0.0 : search.votes[all[i]]; };
  std::stable_sort(rest.begin(), rest.end(), [&](std::size_t a, std::size_t b) { return vote(a) > vote(b); });
  out.insert(out.end(), rest.begin(), rest.end());
  return out;
}

std::vector<std::size_t> RankTargets(const FeatureSets& sets, const TargetFeatures& targets,
                                     const std::vector<const engine::PdsFeatures*>& query,
                                     const std::vector<const std::vector<double>*>& predicted, int query_position,
                                     const engine::PdsSettings& settings) {
  const TargetSearch search = CandidateTargets(sets, targets, query, query_position, settings);
  const std::vector<engine::TargetTally> tallies = TallyTargets(targets, query, predicted, search.searched, settings);
  return OrderTargets(targets, search, tallies, query_position, settings.missing_cost);
}

Result<std::vector<float>> PdsDistanceMatrix(const FeatureSets& sets, const std::vector<MeshId>& meshes,
                                             const engine::PdsSettings& settings) {
  SHAPEDB_RETURN_IF_ERROR(engine::ValidateSettings(settings));
  std::vector<std::size_t> pos;
  for (MeshId id : meshes) {
    const int p = sets.Find(id);
    if (p < 0) return Status::NotFound("mesh " + std::to_string(id) + " is not in the database");
    pos.push_back(static_cast<std::size_t>(p));
  }
  SHAPEDB_ASSIGN_OR_RETURN(std::vector<std::size_t> scales, engine::ScalesToSearch(sets.scales, settings));
  for (std::size_t k : scales) {
    for (std::size_t p : pos) {
      if (!sets.full[k][p]) {
        return Status::FailedPrecondition("mesh " + std::to_string(sets.meshes[p].id) +
                                          " has no distinction: run build");
      }
    }
  }
  const std::size_t n = meshes.size();
  std::vector<float> out(n * n, 0.0f);
  // Targets (reselected with another cap when the settings ask for one) once for every row.
  const TargetFeatures targets(sets, pos, scales, settings);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 1), [&](const tbb::blocked_range<std::size_t>& range) {
    for (std::size_t qi = range.begin(); qi != range.end(); ++qi) {
      std::vector<const engine::PdsFeatures*> query(scales.size());
      std::vector<const std::vector<double>*> predicted(scales.size());
      for (std::size_t s = 0; s < scales.size(); ++s) {
        query[s] = sets.full[scales[s]][pos[qi]].get();
        predicted[s] = &sets.predicted[scales[s]][pos[qi]];
      }
      const std::vector<std::size_t> order =
          RankTargets(sets, targets, query, predicted, static_cast<int>(pos[qi]), settings);
      for (std::size_t r = 0; r < order.size(); ++r) out[qi * n + order[r]] = static_cast<float>(r + 1);
      out[qi * n + qi] = 0.0f;
    }
  });
  return out;
}

}  // namespace shapedb
