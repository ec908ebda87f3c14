// Queries (SPEC 2): a mesh, a file or a stored mesh against every stored target by
// priority-driven search (engine::SearchAndRank, the ranking the evaluation uses too), on one
// snapshot; and classification by the best matches.
#include <algorithm>
#include <cmath>
#include <map>
#include <set>

#include "api/database_impl.h"
#include "api/shard_candidates.h"
#include "api/shard_exchange.h"
#include "engine/common/parallel.h"
#include "engine/common/stopwatch.h"
#include "engine/distinction/batch_distinction.h"
#include "engine/pds/ranking.h"

namespace shapedb {

Result<std::vector<char>> DatabaseImpl::TargetFilter(const storage::Store::Snapshot& snap, const FeatureSets& sets,
                                                     const QueryOptions& options) const {
  std::vector<char> admitted;
  if (options.within_class.empty() && options.within_ids.empty()) return admitted;
  admitted.assign(sets.meshes.size(), 1);
  if (!options.within_class.empty()) {
    // Classes are on every shard alike.
    SHAPEDB_ASSIGN_OR_RETURN(const std::vector<std::string> subtree, ClassSubtreeAt(snap, options.within_class));
    const std::set<std::string, std::less<>> names(subtree.begin(), subtree.end());
    for (std::size_t i = 0; i < sets.meshes.size(); ++i) admitted[i] = names.count(sets.meshes[i].class_name) > 0;
  }
  if (!options.within_ids.empty()) {
    // Every id names a stored mesh: an id that names none is a mistake, not an empty filter
    // (each shard answers for the ids that map to it).
    Status known = Status::OK();
    for (MeshId id : options.within_ids) {
      if (shards_->Owns(id) && sets.Find(id) < 0) {
        known = Status::NotFound("within_ids: no mesh with id " + std::to_string(id));
        break;
      }
    }
    SHAPEDB_RETURN_IF_ERROR(shards_->Agree(known));
    const std::set<MeshId> ids(options.within_ids.begin(), options.within_ids.end());
    for (std::size_t i = 0; i < sets.meshes.size(); ++i) admitted[i] = admitted[i] && ids.count(sets.meshes[i].id) > 0;
  }
  return admitted;
}

Result<std::vector<std::size_t>> DatabaseImpl::EligibleTargets(const FeatureSets& sets,
                                                               const std::vector<char>& admitted, int exclude,
                                                               const engine::PdsSettings& settings) const {
  SHAPEDB_ASSIGN_OR_RETURN(std::vector<std::size_t> scales, engine::ScalesToSearch(sets.scales, settings));
  // Every mesh with features at every requested scale but the query.
  std::vector<std::size_t> eligible;
  for (std::size_t i = 0; i < sets.meshes.size(); ++i) {
    bool ok = static_cast<int>(i) != exclude && (admitted.empty() || admitted[i]);
    for (std::size_t k : scales) ok = ok && sets.full[k][i] != nullptr;
    if (ok) eligible.push_back(i);
  }
  return eligible;
}

Result<QueryResult> DatabaseImpl::Search(const std::shared_ptr<const FeatureSets>& shared,
                                         const std::vector<char>& admitted,
                                         const std::vector<std::shared_ptr<const engine::PdsFeatures>>& query,
                                         const std::vector<std::vector<double>>& predicted, int exclude,
                                         const engine::PdsSettings& settings) const {
  const engine::Stopwatch time;
  const FeatureSets& sets = *shared;
  SHAPEDB_ASSIGN_OR_RETURN(std::vector<std::size_t> scales, engine::ScalesToSearch(sets.scales, settings));
  SHAPEDB_ASSIGN_OR_RETURN(const std::vector<std::size_t> eligible, EligibleTargets(sets, admitted, exclude, settings));
  std::vector<const engine::PdsFeatures*> query_at(scales.size());
  for (std::size_t s = 0; s < scales.size(); ++s) query_at[s] = query[scales[s]].get();
  if (!shards_->single()) return SearchShards(shared, eligible, query, query_at, scales, predicted, settings);
  if (eligible.empty()) {
    QueryResult empty;
    empty.stale = !sets.complete;
    return empty;
  }
  // The candidates, or every eligible target when exhaustive (then the top is exactly the
  // one the evaluation's full ranking gives).
  const std::vector<std::size_t> targets = SearchedTargets(sets, eligible, query_at, scales, settings);
  SHAPEDB_ASSIGN_OR_RETURN(QueryResult result, SearchAmong(sets, targets, query, predicted, settings));
  result.targets = eligible.size();
  result.seconds = time.Seconds();
  return result;
}

namespace {

void PutMatch(ByteWriter* w, const QueryMatch& m, const engine::TargetTally& t) {
  w->Put(m.id);
  w->PutString(m.name);
  w->PutString(m.class_name);
  w->Put(m.score);
  w->Put(m.cost);
  w->Put(m.matched);
  w->Put(m.complete_scales);
  w->Put(t);
  w->Put<std::uint64_t>(m.pairs.size());
  for (const MatchedPair& p : m.pairs) {
    w->Put(p.scale);
    w->Put(p.query_point);
    w->Put(p.target_point);
    for (int i = 0; i < 3; ++i) w->Put(p.query_position[i]);
    for (int i = 0; i < 3; ++i) w->Put(p.target_position[i]);
    w->Put(p.cost);
  }
}

Status GetMatch(ByteReader* r, QueryMatch* m, engine::TargetTally* t) {
  SHAPEDB_RETURN_IF_ERROR(r->Get(&m->id));
  SHAPEDB_RETURN_IF_ERROR(r->GetString(&m->name));
  SHAPEDB_RETURN_IF_ERROR(r->GetString(&m->class_name));
  SHAPEDB_RETURN_IF_ERROR(r->Get(&m->score));
  SHAPEDB_RETURN_IF_ERROR(r->Get(&m->cost));
  SHAPEDB_RETURN_IF_ERROR(r->Get(&m->matched));
  SHAPEDB_RETURN_IF_ERROR(r->Get(&m->complete_scales));
  SHAPEDB_RETURN_IF_ERROR(r->Get(t));
  std::uint64_t n = 0;
  SHAPEDB_RETURN_IF_ERROR(r->Get(&n));
  for (std::uint64_t j = 0; j < n; ++j) {
    MatchedPair p;
    SHAPEDB_RETURN_IF_ERROR(r->Get(&p.scale));
    SHAPEDB_RETURN_IF_ERROR(r->Get(&p.query_point));
    SHAPEDB_RETURN_IF_ERROR(r->Get(&p.target_point));
    for (int i = 0; i < 3; ++i) SHAPEDB_RETURN_IF_ERROR(r->Get(&p.query_position[i]));
    for (int i = 0; i < 3; ++i) SHAPEDB_RETURN_IF_ERROR(r->Get(&p.target_position[i]));
    SHAPEDB_RETURN_IF_ERROR(r->Get(&p.cost));
    m->pairs.push_back(std::move(p));
  }
  return Status::OK();
}

}  // namespace

Result<QueryResult> DatabaseImpl::SearchShards(const std::shared_ptr<const FeatureSets>& sets,
                                               const std::vector<std::size_t>& eligible,
                                               const std::vector<std::shared_ptr<const engine::PdsFeatures>>& query,
                                               const std::vector<const engine::PdsFeatures*>& query_at,
                                               const std::vector<std::size_t>& scales,
                                               const std::vector<std::vector<double>>& predicted,
                                               const engine::PdsSettings& settings) const {
  const engine::Stopwatch time;
  // The targets each shard searches: its candidates, as one database would choose them.
  std::vector<std::size_t> targets;
  std::uint64_t chosen = 0, eligible_total = 0;
  {
    std::lock_guard<std::mutex> lock(candidates_mu_);
    SHAPEDB_RETURN_IF_ERROR(ShardedSearchedTargets(*shards_, sets, eligible, query_at, scales, settings,
                                                   &shard_candidates_, &targets, &chosen, &eligible_total));
  }
  // Each shard's best `top`: the best `top` of all are among them.
  std::vector<engine::TargetTally> tallies;
  Result<QueryResult> mine = SearchAmong(*sets, targets, query, predicted, settings, &tallies);
  SHAPEDB_RETURN_IF_ERROR(shards_->Agree(mine.status()));
  ByteWriter w;
  w.Put<std::uint64_t>(mine->searched);
  w.Put<std::uint8_t>(mine->stale ? 1 : 0);
  w.Put<std::uint64_t>(mine->matches.size());
  for (std::size_t i = 0; i < mine->matches.size(); ++i) PutMatch(&w, mine->matches[i], tallies[i]);
  const std::vector<std::string> parts = shards_->Gather(w.Take(), 0);
  QueryResult merged;
  merged.targets = eligible_total;
  merged.candidates = chosen;
  Status decoded = Status::OK();
  if (shards_->index() == 0) {
    // Shard 0 merges them in the one order of targets.
    std::vector<std::pair<QueryMatch, engine::TargetTally>> all;
    decoded = ForEachPart(parts, [&](std::size_t, ByteReader& r) -> Status {
      std::uint64_t searched = 0, n = 0;
      std::uint8_t stale = 0;
      SHAPEDB_RETURN_IF_ERROR(r.Get(&searched));
      SHAPEDB_RETURN_IF_ERROR(r.Get(&stale));
      SHAPEDB_RETURN_IF_ERROR(r.Get(&n));
      for (std::uint64_t i = 0; i < n; ++i) {
        all.emplace_back();
        SHAPEDB_RETURN_IF_ERROR(GetMatch(&r, &all.back().first, &all.back().second));
      }
      merged.searched += searched;
      merged.stale = merged.stale || stale != 0;
      return Status::OK();
    });
    std::sort(all.begin(), all.end(), [&](const auto& a, const auto& b) {
      return engine::OrderedBefore(a.second, a.first.id, b.second, b.first.id, settings.missing_cost);
    });
    for (std::size_t r = 0; r < all.size() && r < static_cast<std::size_t>(settings.top); ++r) {
      merged.matches.push_back(std::move(all[r].first));
      merged.matches.back().rank = static_cast<int>(r + 1);
    }
  }
  SHAPEDB_RETURN_IF_ERROR(shards_->Agree(decoded));
  merged.seconds = time.Seconds();
  return merged;
}

Result<QueryResult> DatabaseImpl::SearchAmong(const FeatureSets& sets, const std::vector<std::size_t>& targets,
                                              const std::vector<std::shared_ptr<const engine::PdsFeatures>>& query,
                                              const std::vector<std::vector<double>>& predicted,
                                              const engine::PdsSettings& settings,
                                              std::vector<engine::TargetTally>* tallies) const {
  const engine::Stopwatch time;
  SHAPEDB_ASSIGN_OR_RETURN(std::vector<std::size_t> scales, engine::ScalesToSearch(sets.scales, settings));
  QueryResult result;
  result.stale = !sets.complete;
  result.targets = targets.size();
  result.candidates = targets.size();
  if (targets.empty()) return result;
  const TargetFeatures target_features(sets, targets, scales, settings);
  std::vector<engine::ScaleSearch> search(scales.size());
  for (std::size_t s = 0; s < scales.size(); ++s) {
    search[s].query = query[scales[s]].get();
    search[s].query_priority = &predicted[scales[s]];
    search[s].targets = target_features.AtScale(s);
    search[s].weight = engine::ScaleWeight(settings, scales[s]);
  }
  // Only the best `top` are needed: targets are searched in the order of their bounds, until
  // none can beat the top-th.
  std::size_t searched = 0;
  const engine::RankedTargets ranked =
      engine::SearchTop(search, settings, static_cast<std::size_t>(settings.top), &searched);
  result.searched = searched;
  const std::size_t top = std::min<std::size_t>(static_cast<std::size_t>(settings.top), ranked.order.size());
  double full_credit = 0;  // what a target whose every scale matched completely holds
  for (std::size_t k : scales) full_credit += settings.k * engine::ScaleWeight(settings, k);
  for (std::size_t r = 0; r < top; ++r) {
    const std::size_t t = ranked.order[r];
    const MeshInfo& m = sets.meshes[targets[t]];
    const engine::TargetTally& tally = ranked.tallies[t];
    QueryMatch match{m.id,
                     m.name,
                     m.class_name,
                     static_cast<int>(r + 1),
                     engine::RankingScore(tally, settings.missing_cost, full_credit),
                     tally.cost,
                     tally.matched,
                     tally.complete,
                     {}};
    if (tallies != nullptr) tallies->push_back(tally);
    if (!settings.pairs) {
      result.matches.push_back(std::move(match));
      continue;
    }
    for (std::size_t s = 0; s < scales.size(); ++s) {
      const engine::PdsFeatures& q = *search[s].query;
      const engine::PdsFeatures& f = target_features.At(s, t);
      for (const engine::Correspondence& c : ranked.matches[s][t].pairs) {
        match.pairs.push_back(MatchedPair{sets.scales[scales[s]], q.source_index[static_cast<std::size_t>(c.query)],
                                          f.source_index[static_cast<std::size_t>(c.target)],
                                          q.positions.row(c.query).transpose(), f.positions.row(c.target).transpose(),
                                          c.cost});
      }
    }
    result.matches.push_back(std::move(match));
  }
  result.seconds = time.Seconds();
  return result;
}

Result<std::shared_ptr<const FeatureSets>> DatabaseImpl::SearchSets(const storage::Store::Snapshot& snap) const {
  if (shards_->single()) return features_.At(snap);
  // The stored meshes' RTDs are prefixes of lists over every shard's classified meshes.
  const Result<int> here = features_.ClassifiedHere(snap);
  SHAPEDB_RETURN_IF_ERROR(shards_->Agree(here.status()));
  const auto total = static_cast<int>(shards_->Sum(static_cast<std::uint64_t>(*here)));
  Result<std::shared_ptr<const FeatureSets>> sets = features_.At(snap, total);
  SHAPEDB_RETURN_IF_ERROR(shards_->Agree(sets.status()));
  return sets;
}

Result<QueryResult> DatabaseImpl::QueryById(MeshId id, const QueryOptions& options) const {
  const engine::PdsSettings settings = engine::SettingsOf(options);
  SHAPEDB_RETURN_IF_ERROR(engine::ValidateSettings(settings));
  const auto snap = store_->GetSnapshot();
  const bool held = shards_->Owns(id);
  SHAPEDB_RETURN_IF_ERROR(shards_->Agree(held ? store_->ReadMesh(snap.get(), id).status() : Status::OK()));
  SHAPEDB_ASSIGN_OR_RETURN(std::shared_ptr<const FeatureSets> sets, SearchSets(*snap));
  const std::size_t scales = sets->scales.size();
  // The stored mesh's features, from its shard.
  std::vector<std::shared_ptr<const engine::PdsFeatures>> query(scales);
  std::vector<std::vector<double>> predicted(scales);
  const int pos = held ? sets->Find(id) : -1;
  Status found = [&]() -> Status {
    if (!held) return Status::OK();
    if (pos < 0) return Status::NotFound("no mesh with id " + std::to_string(id));
    for (std::size_t k = 0; k < scales; ++k) {
      query[k] = sets->full[k][static_cast<std::size_t>(pos)];
      if (!query[k])
        return Status::FailedPrecondition("mesh " + std::to_string(id) + " has no distinction yet: run build");
      predicted[k] = sets->predicted[k][static_cast<std::size_t>(pos)];
    }
    return Status::OK();
  }();
  SHAPEDB_RETURN_IF_ERROR(shards_->Agree(found));
  if (!shards_->single()) SHAPEDB_RETURN_IF_ERROR(ShareQuery(shards_->OwnerOf(id), &query, &predicted));
  SHAPEDB_ASSIGN_OR_RETURN(const std::vector<char> admitted, TargetFilter(*snap, *sets, options));
  if (!query.empty() && query.front()->rtd.empty()) {
    // An unclassified mesh has no retrieval lists of its own: its RTDs are measured against the
    // classified meshes, as those of the same mesh queried from its file are, so that both
    // queries rank alike (every shard holds the features now, and knows this alike).
    std::vector<std::shared_ptr<engine::PdsFeatures>> measured(scales);
    for (std::size_t k = 0; k < scales; ++k) measured[k] = std::make_shared<engine::PdsFeatures>(*query[k]);
    SHAPEDB_RETURN_IF_ERROR(MeasureQueryRtds(*sets, measured, settings));
    query.assign(measured.begin(), measured.end());
    if (!shards_->single()) SHAPEDB_RETURN_IF_ERROR(ShareQuery(0, &query, &predicted));  // measured on shard 0
  }
  return Search(sets, admitted, query, predicted, pos, settings);
}

Status DatabaseImpl::ShareQuery(std::uint32_t root, std::vector<std::shared_ptr<const engine::PdsFeatures>>* query,
                                std::vector<std::vector<double>>* predicted) const {
  ByteWriter w;
  if (shards_->index() == root) {
    for (std::size_t k = 0; k < query->size(); ++k) {
      PutFeatures(&w, *(*query)[k]);
      w.PutVector((*predicted)[k]);
    }
  }
  const std::string bytes = shards_->Broadcast(w.Take(), root);
  if (shards_->index() == root) return shards_->Agree(Status::OK());
  ByteReader r(bytes);
  Status got = Status::OK();
  for (std::size_t k = 0; k < query->size() && got.ok(); ++k) {
    auto f = std::make_shared<engine::PdsFeatures>();
    got = GetFeatures(&r, f.get());
    if (got.ok()) got = r.GetVector(&(*predicted)[k]);
    (*query)[k] = std::move(f);
  }
  return shards_->Agree(got);
}

Status DatabaseImpl::MeasureQueryRtds(const FeatureSets& sets,
                                      const std::vector<std::shared_ptr<engine::PdsFeatures>>& features,
                                      const engine::PdsSettings& settings) const {
  // Sharded, every shard measures against its own meshes, every one of them (not sampled).
  if (!shards_->single()) return QueryRtdsEverywhere(sets, features);
  // The query's own retrieval lists over the population (most of a query from a file, where
  // they are not sampled).
  return MeasureNewQueryRtds(sets, features, settings);
}

Status DatabaseImpl::QueryRtdsEverywhere(const FeatureSets& sets,
                                         const std::vector<std::shared_ptr<engine::PdsFeatures>>& features) const {
  const std::size_t scales = sets.scales.size();
  // Shard 0 described the query; every shard measures its descriptors against its classified
  // meshes, and shard 0 makes each descriptor's RTD of all those distances, as one database
  // does of its own.
  ByteWriter w;
  if (shards_->index() == 0) {
    for (std::size_t k = 0; k < scales; ++k) PutMatrix(&w, features[k]->descriptors);
  }
  const std::string descriptors = shards_->Broadcast(w.Take(), 0);
  ByteWriter distances;
  SHAPEDB_RETURN_IF_ERROR(shards_->Agree([&]() -> Status {
    ByteReader r(descriptors);
    for (std::size_t k = 0; k < scales; ++k) {
      engine::RowMatrixXf q;
      SHAPEDB_RETURN_IF_ERROR(GetMatrix(&r, &q));
      const engine::DescriptorSet& set = sets.classified[k];
      PutMatrix(&distances,
                set.mesh_count() == 0 ? engine::RowMatrixXf(q.rows(), 0) : engine::MinDistanceToMeshes(set, q, false));
    }
    return Status::OK();
  }()));
  const std::vector<std::string> parts = shards_->Gather(distances.Take(), 0);
  if (shards_->index() != 0) return shards_->Agree(Status::OK());
  return shards_->Agree([&]() -> Status {
    std::vector<ByteReader> readers;
    for (const std::string& part : parts) readers.emplace_back(part);
    for (std::size_t k = 0; k < scales; ++k) {
      std::vector<engine::RowMatrixXf> d(parts.size());
      Eigen::Index columns = 0;
      for (std::size_t r = 0; r < parts.size(); ++r) {
        SHAPEDB_RETURN_IF_ERROR(GetMatrix(&readers[r], &d[r]));
        columns += d[r].cols();
      }
      if (columns == 0) return Status::FailedPrecondition("the database has no classified mesh to rank against");
      engine::PdsFeatures& f = *features[k];
      std::vector<float> sorted;
      for (Eigen::Index p = 0; p < f.descriptors.rows(); ++p) {
        sorted.clear();
        for (const engine::RowMatrixXf& m : d) sorted.insert(sorted.end(), m.row(p).data(), m.row(p).data() + m.cols());
        std::sort(sorted.begin(), sorted.end());
        f.rtd.push_back(engine::RankToDifference::FromSorted(sorted.data(), static_cast<int>(sorted.size())));
      }
      f.Finish();
    }
    return Status::OK();
  }());
}

Result<QueryResult> DatabaseImpl::Query(const Mesh& mesh, const QueryOptions& options) const {
  const engine::PdsSettings settings = engine::SettingsOf(options);
  SHAPEDB_RETURN_IF_ERROR(engine::ValidateSettings(settings));
  const engine::Stopwatch time;
  Mesh copy = mesh;
  SHAPEDB_RETURN_IF_ERROR(ValidateMesh(copy, "query mesh").status());
  const auto snap = store_->GetSnapshot();
  SHAPEDB_ASSIGN_OR_RETURN(std::shared_ptr<const FeatureSets> sets, SearchSets(*snap));
  const std::shared_ptr<const PcaSet> bases = pca_.Get();
  if (!bases->state.complete) return Status::FailedPrecondition("queries need compressed descriptors: run build first");
  // Before describing the query: an unknown class fails at once.
  SHAPEDB_ASSIGN_OR_RETURN(const std::vector<char> admitted, TargetFilter(*snap, *sets, options));
  const std::size_t scales = sets->scales.size();
  std::vector<std::shared_ptr<engine::PdsFeatures>> features(scales);
  std::vector<std::vector<double>> predicted(scales);
  // Shard 0 describes the query (with one shard, the database itself).
  SHAPEDB_RETURN_IF_ERROR(shards_->Agree(
      shards_->index() == 0 ? DescribeQuery(copy, *sets, *bases, &features, &predicted) : Status::OK()));
  SHAPEDB_RETURN_IF_ERROR(MeasureQueryRtds(*sets, features, settings));
  std::vector<std::shared_ptr<const engine::PdsFeatures>> query(features.begin(), features.end());
  if (!shards_->single()) SHAPEDB_RETURN_IF_ERROR(ShareQuery(0, &query, &predicted));
  const double describe_seconds = time.Seconds();
  SHAPEDB_ASSIGN_OR_RETURN(QueryResult r, Search(sets, admitted, query, predicted, -1, settings));
  r.describe_seconds = describe_seconds;
  return r;
}

Status DatabaseImpl::DescribeQuery(const Mesh& mesh, const FeatureSets& sets, const PcaSet& bases,
                                   std::vector<std::shared_ptr<engine::PdsFeatures>>* features,
                                   std::vector<std::vector<double>>* predicted) const {
  DescriptorOptions describe = config_.options;
  describe.sd = false;
  describe.hsd = sets.descriptor == DescriptorType::kHsd;
  describe.fsd = sets.descriptor == DescriptorType::kFsd;
  SHAPEDB_ASSIGN_OR_RETURN(const ShapeDescription d, Describe(mesh, describe));
  SHAPEDB_ASSIGN_OR_RETURN(const MeshStats stats, ComputeMeshStats(mesh));
  const double chord = engine::MeanChordLength(d.positions);
  features->assign(sets.scales.size(), nullptr);
  predicted->assign(sets.scales.size(), {});
  // The scales are independent: compress at each in parallel.
  return engine::ParallelForStatus(0, sets.scales.size(), [&](std::size_t k) -> Status {
    const storage::PcaRecord* basis = bases.Find(sets.descriptor, k);
    if (basis == nullptr) return Status::FailedPrecondition("the PCA basis of a scale is missing: run build");
    auto f = std::make_shared<engine::PdsFeatures>();
    f->positions = d.positions;
    f->normals = d.normals;
    // As a stored mesh's would be.
    SHAPEDB_ASSIGN_OR_RETURN(f->descriptors, StoredCompression(*basis, sets.descriptor, d, k));
    f->ravg = d.mean_distance;
    f->mean_chord = chord;
    f->center = stats.center;
    (*predicted)[k] = QuerySelectionPriorities(sets.unsupervised, Predict(sets.likelihood[k], f->descriptors));
    (*features)[k] = std::move(f);
    return Status::OK();
  });
}

Result<ClassifyResult> ClassifyMatches(QueryResult q) {
  ClassifyResult out;
  // In order of first appearance, so that the stable sort breaks ties by the better match.
  std::vector<std::pair<std::string, double>> votes;
  double total = 0;
  for (std::size_t r = 0; r < q.matches.size(); ++r) {
    const std::string& name = q.matches[r].class_name;
    if (name.empty()) continue;
    const double w = 1.0 / static_cast<double>(r + 1);
    auto it = std::find_if(votes.begin(), votes.end(), [&](const auto& v) { return v.first == name; });
    if (it == votes.end()) {
      votes.emplace_back(name, w);
    } else {
      it->second += w;
    }
    total += w;
  }
  if (votes.empty()) return Status::FailedPrecondition("no classified mesh matched the query");
  for (const auto& [name, v] : votes) out.classes.push_back(ClassVote{name, v / total});
  std::stable_sort(out.classes.begin(), out.classes.end(),
                   [](const ClassVote& a, const ClassVote& b) { return a.score > b.score; });
  out.class_name = out.classes.front().class_name;
  out.score = out.classes.front().score;
  out.query = std::move(q);
  return out;
}

}  // namespace shapedb
