// Queries (SPEC 2): a mesh, a file or a stored mesh against every stored target by
// priority-driven search, on one snapshot; and classification by the best matches.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>

#include <tbb/parallel_for.h>

#include "api/database_impl.h"
#include "engine/distinction/selection.h"
#include "engine/pds/ranking.h"

namespace shapedb {
namespace {

using Clock = std::chrono::steady_clock;

double Since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

engine::PdsParams ParamsOf(const QueryOptions& o) {
  engine::PdsParams p;
  p.k = o.k;
  p.use_rank = o.use_rank;
  p.max_rank = o.max_rank;
  p.alpha_rank = o.alpha_rank;
  p.gamma_rank = o.gamma_rank;
  p.max_radius = o.max_radius;
  p.max_normal = o.max_normal;
  p.max_length = o.max_length;
  p.max_orient = o.max_orientation;
  p.min_length = o.min_length;
  return p;
}

Status ValidateQueryOptions(const QueryOptions& o) {
  if (o.top < 1) return Status::InvalidArgument("query top must be at least 1");
  if (o.k < 1 || o.k > 16) return Status::InvalidArgument("query k must be in [1, 16]");
  if (o.fast && o.fast_features < 1) return Status::InvalidArgument("fast_features must be at least 1");
  return Status::OK();
}

}  // namespace

Result<QueryResult> DatabaseImpl::Search(const PdsIndex& index,
                                         const std::vector<std::shared_ptr<const engine::PdsFeatures>>& query,
                                         const std::vector<std::vector<double>>& predicted, int exclude,
                                         const QueryOptions& options) const {
  SHAPEDB_RETURN_IF_ERROR(ValidateQueryOptions(options));
  const auto start = Clock::now();
  std::vector<std::size_t> scales;
  for (std::size_t k = 0; k < index.scales.size(); ++k) {
    if (options.scales.empty() ||
        std::find(options.scales.begin(), options.scales.end(), index.scales[k]) != options.scales.end()) {
      scales.push_back(k);
    }
  }
  if (scales.empty()) return Status::InvalidArgument("none of the requested scales is one of the database's");
  // Targets: every mesh with features at every requested scale, but the query itself.
  std::vector<std::size_t> targets;
  for (std::size_t i = 0; i < index.meshes.size(); ++i) {
    if (static_cast<int>(i) == exclude) continue;
    bool ok = true;
    for (std::size_t k : scales) ok = ok && index.full[k][i] != nullptr;
    if (ok) targets.push_back(i);
  }
  QueryResult result;
  result.stale = !index.complete;
  result.targets = targets.size();
  if (targets.empty()) return result;
  engine::PdsParams params = ParamsOf(options);
  const int top = std::min<int>(options.top, static_cast<int>(targets.size()));
  // Every target's best match at every scale, so that each is placed exactly by its tally
  // (engine/pds/ranking.h); the order of the targets without complete matches, most of them,
  // depends on the depth of their partial matches, which only a search to the end gives.
  std::vector<std::vector<engine::TargetMatch>> per_scale(scales.size());
  std::vector<std::shared_ptr<const engine::PdsFeatures>> query_used(scales.size());
  for (std::size_t s = 0; s < scales.size(); ++s) {
    const std::size_t k = scales[s];
    std::shared_ptr<const engine::PdsFeatures> q = query[k];
    if (options.fast) {
      const std::vector<int> rows =
          engine::SelectSpread(q->positions, predicted[k], options.min_length * q->ravg, options.fast_features);
      q = std::make_shared<engine::PdsFeatures>(engine::SubsetFeatures(*q, rows));
    }
    query_used[s] = q;
  }
  tbb::parallel_for(std::size_t{0}, scales.size(), [&](std::size_t s) {
    const std::size_t k = scales[s];
    std::vector<const engine::PdsFeatures*> t;
    for (std::size_t i : targets) t.push_back(options.distinct ? index.selected[k][i].get() : index.full[k][i].get());
    engine::PdsParams p = params;
    p.c = static_cast<int>(t.size());
    per_scale[s] = engine::PriorityDrivenSearch(*query_used[s], t, p);
  });
  // Targets are in id order, so ties go to the lower id.
  std::vector<engine::TargetTally> tallies(targets.size());
  for (const auto& r : per_scale) {
    for (std::size_t i = 0; i < r.size(); ++i) engine::AddToTally(r[i], &tallies[i]);
  }
  const std::vector<std::size_t> order = engine::RankTargets(tallies);
  for (int r = 0; r < top; ++r) {
    const std::size_t i = order[static_cast<std::size_t>(r)];
    const MeshInfo& m = index.meshes[targets[i]];
    QueryMatch match{m.id, m.name, m.class_name, tallies[i].cost, tallies[i].matched, tallies[i].complete, {}};
    for (std::size_t s = 0; s < scales.size(); ++s) {
      const std::size_t k = scales[s];
      const engine::PdsFeatures& t = options.distinct ? *index.selected[k][targets[i]] : *index.full[k][targets[i]];
      for (const engine::Correspondence& c : per_scale[s][i].pairs) {
        match.pairs.push_back(MatchedPair{
            index.scales[k], query_used[s]->source_index[static_cast<std::size_t>(c.query)],
            t.source_index[static_cast<std::size_t>(c.target)], query_used[s]->positions.row(c.query).transpose(),
            t.positions.row(c.target).transpose(), c.cost});
      }
    }
    result.matches.push_back(std::move(match));
  }
  result.seconds = Since(start);
  return result;
}

Result<QueryResult> DatabaseImpl::QueryById(MeshId id, const QueryOptions& options) const {
  const auto snap = store_->GetSnapshot();
  SHAPEDB_RETURN_IF_ERROR(store_->ReadMesh(snap.get(), id).status());
  SHAPEDB_ASSIGN_OR_RETURN(std::shared_ptr<const PdsIndex> index, PdsIndexAt(snap.get()));
  const int pos = index->Find(id);
  if (pos < 0) return Status::NotFound("no mesh with id " + std::to_string(id));
  std::vector<std::shared_ptr<const engine::PdsFeatures>> query(index->scales.size());
  std::vector<std::vector<double>> predicted(index->scales.size());
  for (std::size_t k = 0; k < index->scales.size(); ++k) {
    query[k] = index->full[k][static_cast<std::size_t>(pos)];
    if (!query[k])
      return Status::FailedPrecondition("mesh " + std::to_string(id) + " has no distinction yet: run build");
    predicted[k] = index->predicted[k][static_cast<std::size_t>(pos)];
  }
  return Search(*index, query, predicted, pos, options);
}

Result<QueryResult> DatabaseImpl::Query(const Mesh& mesh, const QueryOptions& options) const {
  SHAPEDB_RETURN_IF_ERROR(ValidateQueryOptions(options));
  const auto start = Clock::now();
  Mesh copy = mesh;
  SHAPEDB_RETURN_IF_ERROR(ValidateMesh(copy, "query mesh").status());
  const auto snap = store_->GetSnapshot();
  SHAPEDB_ASSIGN_OR_RETURN(std::shared_ptr<const PdsIndex> index, PdsIndexAt(snap.get()));
  const std::shared_ptr<const PcaSet> bases = pca();
  if (!bases->state.complete) return Status::FailedPrecondition("queries need compressed descriptors: run build first");
  DescriptorOptions describe = config_.options;
  describe.sd = false;
  describe.hsd = index->descriptor == DescriptorType::kHsd;
  describe.fsd = index->descriptor == DescriptorType::kFsd;
  SHAPEDB_ASSIGN_OR_RETURN(const ShapeDescription d, Describe(copy, describe));
  SHAPEDB_ASSIGN_OR_RETURN(const MeshStats stats, ComputeMeshStats(copy));
  const double chord = engine::MeanChordLength(d.positions);
  std::vector<std::shared_ptr<const engine::PdsFeatures>> query(index->scales.size());
  std::vector<std::vector<double>> predicted(index->scales.size());
  // The scales are independent: compress and rank the query's descriptors at each in parallel
  // (the retrieval lists against every classified descriptor are most of a query from a file).
  std::vector<Status> failures(index->scales.size());
  tbb::parallel_for(std::size_t{0}, index->scales.size(), [&](std::size_t k) {
    failures[k] = [&]() -> Status {
      const storage::PcaRecord* basis = bases->Find(index->descriptor, k);
      if (basis == nullptr) return Status::FailedPrecondition("the PCA basis of a scale is missing: run build");
      auto f = std::make_shared<engine::PdsFeatures>();
      f->positions = d.positions;
      f->normals = d.normals;
      SHAPEDB_ASSIGN_OR_RETURN(f->descriptors,
                               StoredCompression(*basis, index->descriptor, d, k));  // as a stored mesh's would be
      f->ravg = d.mean_distance;
      f->mean_chord = chord;
      f->center = stats.center;
      // The query's own retrieval lists, against every classified mesh.
      const engine::DescriptorSet& set = index->classified[k];
      if (set.mesh_count() == 0)
        return Status::FailedPrecondition("the database has no classified mesh to rank against");
      const engine::RowMatrixXf dist = engine::MinDistanceToMeshes(set, f->descriptors, false);
      std::vector<float> sorted(static_cast<std::size_t>(dist.cols()));
      for (Eigen::Index p = 0; p < dist.rows(); ++p) {
        for (Eigen::Index m = 0; m < dist.cols(); ++m) sorted[static_cast<std::size_t>(m)] = dist(p, m);
        std::sort(sorted.begin(), sorted.end());
        f->rtd.push_back(engine::RankToDifference::FromSorted(sorted.data(), static_cast<int>(sorted.size())));
      }
      f->Finish();
      const Eigen::VectorXd like = index->likelihood[k].gaussian.LogLikelihood(f->descriptors);
      for (Eigen::Index p = 0; p < like.size(); ++p) predicted[k].push_back(index->likelihood[k].Predict(like[p]));
      query[k] = std::move(f);
      return Status::OK();
    }();
  });
  for (const Status& s : failures) SHAPEDB_RETURN_IF_ERROR(s);
  const double describe_seconds = Since(start);
  SHAPEDB_ASSIGN_OR_RETURN(QueryResult r, Search(*index, query, predicted, -1, options));
  r.describe_seconds = describe_seconds;
  return r;
}

Result<QueryResult> DatabaseImpl::QueryFile(const std::string& path, const QueryOptions& options) const {
  SHAPEDB_ASSIGN_OR_RETURN(ImportedMesh m, ReadMeshFile(path, options_.read));
  return Query(m.mesh, options);
}

Result<ClassifyResult> DatabaseImpl::Classify(const Mesh& mesh, const QueryOptions& options) const {
  SHAPEDB_ASSIGN_OR_RETURN(QueryResult q, Query(mesh, options));
  ClassifyResult out;
  std::map<std::string, double> votes;
  double total = 0;
  for (std::size_t r = 0; r < q.matches.size(); ++r) {
    if (q.matches[r].class_name.empty()) continue;
    const double w = 1.0 / static_cast<double>(r + 1);
    votes[q.matches[r].class_name] += w;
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
