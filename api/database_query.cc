// Queries (SPEC 2): a mesh, a file or a stored mesh against every stored target by
// priority-driven search (engine::SearchAndRank, the ranking the evaluation uses too), on one
// snapshot; and classification by the best matches.
#include <algorithm>
#include <cmath>
#include <map>
#include <set>

#include "api/database_impl.h"
#include "engine/common/parallel.h"
#include "engine/common/stopwatch.h"
#include "engine/pds/ranking.h"

namespace shapedb {

Result<std::vector<char>> DatabaseImpl::TargetFilter(const storage::Store::Snapshot& snap, const FeatureSets& sets,
                                                     const QueryOptions& options) const {
  std::vector<char> admitted;
  if (options.within_class.empty() && options.within_ids.empty()) return admitted;
  admitted.assign(sets.meshes.size(), 1);
  if (!options.within_class.empty()) {
    SHAPEDB_ASSIGN_OR_RETURN(const std::vector<std::string> subtree, ClassSubtreeAt(snap, options.within_class));
    const std::set<std::string, std::less<>> names(subtree.begin(), subtree.end());
    for (std::size_t i = 0; i < sets.meshes.size(); ++i) admitted[i] = names.count(sets.meshes[i].class_name) > 0;
  }
  if (!options.within_ids.empty()) {
    // Every id names a stored mesh: an id that names none is a mistake, not an empty filter.
    for (MeshId id : options.within_ids) {
      if (sets.Find(id) < 0) return Status::NotFound("within_ids: no mesh with id " + std::to_string(id));
    }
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

Result<QueryResult> DatabaseImpl::Search(const FeatureSets& sets, const std::vector<char>& admitted,
                                         const std::vector<std::shared_ptr<const engine::PdsFeatures>>& query,
                                         const std::vector<std::vector<double>>& predicted, int exclude,
                                         const engine::PdsSettings& settings) const {
  const engine::Stopwatch time;
  SHAPEDB_ASSIGN_OR_RETURN(std::vector<std::size_t> scales, engine::ScalesToSearch(sets.scales, settings));
  SHAPEDB_ASSIGN_OR_RETURN(const std::vector<std::size_t> eligible, EligibleTargets(sets, admitted, exclude, settings));
  if (eligible.empty()) {
    QueryResult empty;
    empty.stale = !sets.complete;
    return empty;
  }
  std::vector<const engine::PdsFeatures*> query_at(scales.size());
  for (std::size_t s = 0; s < scales.size(); ++s) query_at[s] = query[scales[s]].get();
  // The candidates, or every eligible target when exhaustive (then the top is exactly the
  // one the evaluation's full ranking gives).
  const std::vector<std::size_t> targets = SearchedTargets(sets, eligible, query_at, scales, settings);
  SHAPEDB_ASSIGN_OR_RETURN(QueryResult result, SearchAmong(sets, targets, query, predicted, settings));
  result.targets = eligible.size();
  result.seconds = time.Seconds();
  return result;
}

Result<QueryResult> DatabaseImpl::SearchAmong(const FeatureSets& sets, const std::vector<std::size_t>& targets,
                                              const std::vector<std::shared_ptr<const engine::PdsFeatures>>& query,
                                              const std::vector<std::vector<double>>& predicted,
                                              const engine::PdsSettings& settings) const {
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
    QueryMatch match{m.id,       m.name,        m.class_name,   static_cast<int>(r + 1),
                     engine::RankingScore(tally, settings.missing_cost, full_credit),
                     tally.cost, tally.matched, tally.complete, {}};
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

Result<QueryResult> DatabaseImpl::QueryById(MeshId id, const QueryOptions& options) const {
  const engine::PdsSettings settings = engine::SettingsOf(options);
  SHAPEDB_RETURN_IF_ERROR(engine::ValidateSettings(settings));
  const auto snap = store_->GetSnapshot();
  SHAPEDB_RETURN_IF_ERROR(store_->ReadMesh(snap.get(), id).status());
  SHAPEDB_ASSIGN_OR_RETURN(std::shared_ptr<const FeatureSets> sets, features_.At(*snap));
  const int pos = sets->Find(id);
  if (pos < 0) return Status::NotFound("no mesh with id " + std::to_string(id));
  std::vector<std::shared_ptr<const engine::PdsFeatures>> query(sets->scales.size());
  std::vector<std::vector<double>> predicted(sets->scales.size());
  for (std::size_t k = 0; k < sets->scales.size(); ++k) {
    query[k] = sets->full[k][static_cast<std::size_t>(pos)];
    if (!query[k])
      return Status::FailedPrecondition("mesh " + std::to_string(id) + " has no distinction yet: run build");
    predicted[k] = sets->predicted[k][static_cast<std::size_t>(pos)];
  }
  SHAPEDB_ASSIGN_OR_RETURN(const std::vector<char> admitted, TargetFilter(*snap, *sets, options));
  return Search(*sets, admitted, query, predicted, pos, settings);
}

Result<QueryResult> DatabaseImpl::Query(const Mesh& mesh, const QueryOptions& options) const {
  const engine::PdsSettings settings = engine::SettingsOf(options);
  SHAPEDB_RETURN_IF_ERROR(engine::ValidateSettings(settings));
  const engine::Stopwatch time;
  Mesh copy = mesh;
  SHAPEDB_RETURN_IF_ERROR(ValidateMesh(copy, "query mesh").status());
  const auto snap = store_->GetSnapshot();
  SHAPEDB_ASSIGN_OR_RETURN(std::shared_ptr<const FeatureSets> sets, features_.At(*snap));
  const std::shared_ptr<const PcaSet> bases = pca_.Get();
  if (!bases->state.complete) return Status::FailedPrecondition("queries need compressed descriptors: run build first");
  // Before describing the query: an unknown class fails at once.
  SHAPEDB_ASSIGN_OR_RETURN(const std::vector<char> admitted, TargetFilter(*snap, *sets, options));
  std::vector<std::shared_ptr<engine::PdsFeatures>> features;
  std::vector<std::vector<double>> predicted;
  SHAPEDB_RETURN_IF_ERROR(DescribeQuery(copy, *sets, *bases, &features, &predicted));
  // The query's own retrieval lists, against every classified mesh (most of a query from a
  // file): the scales are independent.
  SHAPEDB_RETURN_IF_ERROR(engine::ParallelForStatus(0, sets->scales.size(), [&](std::size_t k) -> Status {
    const engine::DescriptorSet& set = sets->classified[k];
    if (set.mesh_count() == 0) return Status::FailedPrecondition("the database has no classified mesh to rank against");
    features[k]->rtd = QueryRankToDifference(set, features[k]->descriptors);
    features[k]->Finish();
    return Status::OK();
  }));
  const std::vector<std::shared_ptr<const engine::PdsFeatures>> query(features.begin(), features.end());
  const double describe_seconds = time.Seconds();
  SHAPEDB_ASSIGN_OR_RETURN(QueryResult r, Search(*sets, admitted, query, predicted, -1, settings));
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
    (*predicted)[k] = Predict(sets.likelihood[k], f->descriptors).predicted;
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
