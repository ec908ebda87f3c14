#include "mpi/sharded_query.h"

#include <algorithm>

#include "api/feature_index.h"
#include "engine/distinction/batch_distinction.h"
#include "engine/common/stopwatch.h"
#include "engine/pds/ranking.h"
#include "mpi/shard_peer.h"

namespace shapedb::mpi {
namespace {

// A query's features at one scale, exactly: Finish() derives the rest again on the other side.
void PutFeatures(ByteWriter* w, const engine::PdsFeatures& f) {
  PutMatrix(w, f.positions);
  PutMatrix(w, f.normals);
  PutMatrix(w, f.descriptors);
  w->Put<std::uint64_t>(f.rtd.size());
  for (const engine::RankToDifference& r : f.rtd) {
    w->PutVector(r.ranks());
    w->PutVector(r.distances());
    w->Put<int>(r.others());
  }
  w->PutVector(f.source_index);
  w->PutVector(f.distinction);
  w->Put(f.ravg);
  w->Put(f.mean_chord);
  w->Put(f.center.x());
  w->Put(f.center.y());
  w->Put(f.center.z());
}

Status GetFeatures(ByteReader* r, engine::PdsFeatures* f) {
  SHAPEDB_RETURN_IF_ERROR(GetMatrix(r, &f->positions));
  SHAPEDB_RETURN_IF_ERROR(GetMatrix(r, &f->normals));
  SHAPEDB_RETURN_IF_ERROR(GetMatrix(r, &f->descriptors));
  std::uint64_t n = 0;
  SHAPEDB_RETURN_IF_ERROR(r->Get(&n));
  for (std::uint64_t i = 0; i < n; ++i) {
    std::vector<int> ranks;
    std::vector<float> distances;
    int others = 0;
    SHAPEDB_RETURN_IF_ERROR(r->GetVector(&ranks));
    SHAPEDB_RETURN_IF_ERROR(r->GetVector(&distances));
    SHAPEDB_RETURN_IF_ERROR(r->Get(&others));
    f->rtd.emplace_back(std::move(ranks), std::move(distances), others);
  }
  SHAPEDB_RETURN_IF_ERROR(r->GetVector(&f->source_index));
  SHAPEDB_RETURN_IF_ERROR(r->GetVector(&f->distinction));
  SHAPEDB_RETURN_IF_ERROR(r->Get(&f->ravg));
  SHAPEDB_RETURN_IF_ERROR(r->Get(&f->mean_chord));
  for (int i = 0; i < 3; ++i) SHAPEDB_RETURN_IF_ERROR(r->Get(&f->center[i]));
  f->Finish();
  return Status::OK();
}

void PutMatch(ByteWriter* w, const QueryMatch& m) {
  w->Put(m.id);
  w->PutString(m.name);
  w->PutString(m.class_name);
  w->Put(m.cost);
  w->Put(m.matched);
  w->Put(m.complete_scales);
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

Status GetMatch(ByteReader* r, QueryMatch* m) {
  SHAPEDB_RETURN_IF_ERROR(r->Get(&m->id));
  SHAPEDB_RETURN_IF_ERROR(r->GetString(&m->name));
  SHAPEDB_RETURN_IF_ERROR(r->GetString(&m->class_name));
  SHAPEDB_RETURN_IF_ERROR(r->Get(&m->cost));
  SHAPEDB_RETURN_IF_ERROR(r->Get(&m->matched));
  SHAPEDB_RETURN_IF_ERROR(r->Get(&m->complete_scales));
  std::uint64_t n = 0;
  SHAPEDB_RETURN_IF_ERROR(r->Get(&n));
  m->pairs.resize(n);
  for (MatchedPair& p : m->pairs) {
    SHAPEDB_RETURN_IF_ERROR(r->Get(&p.scale));
    SHAPEDB_RETURN_IF_ERROR(r->Get(&p.query_point));
    SHAPEDB_RETURN_IF_ERROR(r->Get(&p.target_point));
    for (int i = 0; i < 3; ++i) SHAPEDB_RETURN_IF_ERROR(r->Get(&p.query_position[i]));
    for (int i = 0; i < 3; ++i) SHAPEDB_RETURN_IF_ERROR(r->Get(&p.target_position[i]));
    SHAPEDB_RETURN_IF_ERROR(r->Get(&p.cost));
  }
  return Status::OK();
}

// The settings of a sharded query: the options' (the target filters are not sharded, and nor
// are scale weights: rank 0 merges the shards' best by their matches' counts and costs, and a
// weighted tally's credit does not travel with them).
Result<engine::PdsSettings> ShardedSettings(const QueryOptions& options) {
  if (!options.within_class.empty() || !options.within_ids.empty()) {
    return Status::InvalidArgument("a sharded query does not take within_class or within_ids");
  }
  if (!options.scale_weights.empty()) {
    return Status::InvalidArgument("a sharded query does not take scale_weights");
  }
  const engine::PdsSettings settings = engine::SettingsOf(options);
  SHAPEDB_RETURN_IF_ERROR(engine::ValidateSettings(settings));
  return settings;
}

// Every rank searches its candidates (or, exhaustive, all its targets) with the query's
// features (`bytes`: per scale PutFeatures and the predicted distinction), excluding its own
// target `position` (-1: none); rank 0 merges.
Status SearchAllShards(const Comm& comm, const DatabaseImpl& shard, const std::shared_ptr<const FeatureSets>& sets,
                       const std::string& bytes, int position, const engine::PdsSettings& settings,
                       ShardCandidateIndex* candidates, ShardedQueryResult* out);

}  // namespace

Status ShardedQueryById(const Comm& comm, const DatabaseImpl& shard, std::uint32_t shards, MeshId id,
                        const QueryOptions& options, ShardCandidateIndex* candidates, ShardedQueryResult* out) {
  *out = ShardedQueryResult();
  out->query = id;
  SHAPEDB_ASSIGN_OR_RETURN(const engine::PdsSettings settings, ShardedSettings(options));
  Result<std::shared_ptr<const FeatureSets>> sets = ShardPeer::Features(shard);
  SHAPEDB_RETURN_IF_ERROR(comm.Agree(sets.status()));
  const int owner = static_cast<int>(OwnerOf(id, shards));
  // The owner's features of the query mesh, for every rank.
  int position = -1;
  Result<std::string> sent = std::string();
  if (comm.rank() == owner) {
    position = (*sets)->Find(id);
    sent = [&]() -> Result<std::string> {
      if (position < 0) return Status::NotFound("no mesh with id " + std::to_string(id));
      ByteWriter w;
      w.Put<std::uint64_t>((*sets)->scales.size());
      for (std::size_t k = 0; k < (*sets)->scales.size(); ++k) {
        const auto& f = (*sets)->full[k][static_cast<std::size_t>(position)];
        if (!f) return Status::FailedPrecondition("mesh " + std::to_string(id) + " has no distinction yet: run build");
        PutFeatures(&w, *f);
        w.PutVector((*sets)->predicted[k][static_cast<std::size_t>(position)]);
      }
      return w.Take();
    }();
  }
  SHAPEDB_RETURN_IF_ERROR(comm.Agree(sent.status()));
  return SearchAllShards(comm, shard, *sets, comm.Broadcast(*sent, owner), position, settings, candidates, out);
}

Status ShardedQueryFile(const Comm& comm, const DatabaseImpl& shard, const std::string& path,
                        const QueryOptions& options, ShardCandidateIndex* candidates, ShardedQueryResult* out) {
  *out = ShardedQueryResult();
  SHAPEDB_ASSIGN_OR_RETURN(const engine::PdsSettings settings, ShardedSettings(options));
  Result<std::shared_ptr<const FeatureSets>> sets = ShardPeer::Features(shard);
  SHAPEDB_RETURN_IF_ERROR(comm.Agree(sets.status()));
  const std::shared_ptr<const PcaSet> bases = ShardPeer::bases(shard);
  const std::size_t scales = (*sets)->scales.size();
  // Rank 0 describes the query; every rank measures its descriptors against its classified
  // meshes; rank 0 makes each descriptor's RTD of all those distances, as one database would of
  // its own.
  std::vector<std::shared_ptr<engine::PdsFeatures>> features;
  std::vector<std::vector<double>> predicted;
  Result<std::string> described = std::string();
  if (comm.rank() == 0) {
    described = [&]() -> Result<std::string> {
      if (!bases->state.complete) return Status::FailedPrecondition("queries need compressed descriptors: run build");
      SHAPEDB_ASSIGN_OR_RETURN(ImportedMesh m, ReadMeshFile(path, ShardPeer::read_options(shard)));
      SHAPEDB_RETURN_IF_ERROR(ValidateMesh(m.mesh, "query mesh").status());
      SHAPEDB_RETURN_IF_ERROR(ShardPeer::DescribeQuery(shard, m.mesh, **sets, *bases, &features, &predicted));
      ByteWriter w;
      for (std::size_t k = 0; k < scales; ++k) PutMatrix(&w, features[k]->descriptors);
      return w.Take();
    }();
  }
  SHAPEDB_RETURN_IF_ERROR(comm.Agree(described.status()));
  const std::string descriptors = comm.Broadcast(*described, 0);
  ByteWriter distances;
  Status measured = [&]() -> Status {
    ByteReader r(descriptors);
    for (std::size_t k = 0; k < scales; ++k) {
      engine::RowMatrixXf q;
      SHAPEDB_RETURN_IF_ERROR(GetMatrix(&r, &q));
      const engine::DescriptorSet& set = (*sets)->classified[k];
      const engine::RowMatrixXf d =
          set.mesh_count() == 0 ? engine::RowMatrixXf(q.rows(), 0) : engine::MinDistanceToMeshes(set, q, false);
      PutMatrix(&distances, d);
    }
    return Status::OK();
  }();
  SHAPEDB_RETURN_IF_ERROR(comm.Agree(measured));
  const std::vector<std::string> parts = comm.Gather(distances.Take(), 0);
  Result<std::string> query = std::string();
  if (comm.rank() == 0) {
    query = [&]() -> Result<std::string> {
      std::vector<ByteReader> readers;
      for (const std::string& part : parts) readers.emplace_back(part);
      ByteWriter w;
      w.Put<std::uint64_t>(scales);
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
        PutFeatures(&w, f);
        w.PutVector(predicted[k]);
      }
      return w.Take();
    }();
  }
  SHAPEDB_RETURN_IF_ERROR(comm.Agree(query.status()));
  return SearchAllShards(comm, shard, *sets, comm.Broadcast(*query, 0), -1, settings, candidates, out);
}

namespace {

Status SearchAllShards(const Comm& comm, const DatabaseImpl& shard, const std::shared_ptr<const FeatureSets>& shared,
                       const std::string& bytes, int position, const engine::PdsSettings& settings,
                       ShardCandidateIndex* candidates, ShardedQueryResult* out) {
  const engine::Stopwatch time;
  const FeatureSets& sets = *shared;
  std::vector<std::shared_ptr<const engine::PdsFeatures>> query;
  std::vector<std::vector<double>> predicted;
  Status got = [&]() -> Status {
    ByteReader r(bytes);
    std::uint64_t scales = 0;
    SHAPEDB_RETURN_IF_ERROR(r.Get(&scales));
    if (scales != sets.scales.size()) return Status::Corruption("the shards describe at different scales");
    for (std::uint64_t k = 0; k < scales; ++k) {
      auto f = std::make_shared<engine::PdsFeatures>();
      SHAPEDB_RETURN_IF_ERROR(GetFeatures(&r, f.get()));
      query.push_back(std::move(f));
      predicted.emplace_back();
      SHAPEDB_RETURN_IF_ERROR(r.GetVector(&predicted.back()));
    }
    return Status::OK();
  }();
  SHAPEDB_RETURN_IF_ERROR(comm.Agree(got));
  // The targets each shard searches: its candidates, as one database would choose them.
  Result<std::vector<std::size_t>> eligible = ShardPeer::EligibleTargets(shard, sets, position, settings);
  SHAPEDB_RETURN_IF_ERROR(comm.Agree(eligible.status()));
  const Result<std::vector<std::size_t>> scales = engine::ScalesToSearch(sets.scales, settings);
  SHAPEDB_RETURN_IF_ERROR(comm.Agree(scales.status()));
  std::vector<const engine::PdsFeatures*> query_at;
  for (std::size_t k : *scales) query_at.push_back(query[k].get());
  std::vector<std::size_t> targets;
  std::uint64_t chosen = 0, eligible_total = 0;
  SHAPEDB_RETURN_IF_ERROR(ShardedSearchedTargets(comm, shared, *eligible, query_at, *scales, settings, candidates,
                                                 &targets, &chosen, &eligible_total));
  // Each shard's best `top`; the merged best `top` are among them.
  Result<QueryResult> mine = ShardPeer::SearchAmong(shard, sets, targets, query, predicted, settings);
  SHAPEDB_RETURN_IF_ERROR(comm.Agree(mine.status()));
  ByteWriter w;
  w.Put<std::uint64_t>(mine->searched);
  w.Put<std::uint8_t>(mine->stale ? 1 : 0);
  w.Put<std::uint64_t>(mine->matches.size());
  for (const QueryMatch& m : mine->matches) PutMatch(&w, m);
  const std::vector<std::string> parts = comm.Gather(w.Take(), 0);
  if (comm.rank() != 0) return comm.Agree(Status::OK());
  QueryResult& merged = out->result;
  Status decoded = Status::OK();
  for (const std::string& part : parts) {
    ByteReader r(part);
    std::uint64_t searched = 0, n = 0;
    std::uint8_t stale = 0;
    decoded = r.Get(&searched);
    if (decoded.ok()) decoded = r.Get(&stale);
    if (decoded.ok()) decoded = r.Get(&n);
    for (std::uint64_t i = 0; i < n && decoded.ok(); ++i) {
      merged.matches.emplace_back();
      decoded = GetMatch(&r, &merged.matches.back());
    }
    if (!decoded.ok()) break;
    merged.searched += searched;
    merged.stale = merged.stale || stale != 0;
  }
  const auto tally = [](const QueryMatch& m) {
    engine::TargetTally t;
    t.matched = m.matched;
    t.complete = m.complete_scales;
    t.cost = m.cost;
    t.credit = m.matched;  // every scale weighs 1 (ShardedSettings)
    return t;
  };
  std::stable_sort(merged.matches.begin(), merged.matches.end(), [&](const QueryMatch& a, const QueryMatch& b) {
    const engine::TargetTally ta = tally(a), tb = tally(b);
    if (engine::RanksBefore(ta, tb, settings.missing_cost)) return true;
    if (engine::RanksBefore(tb, ta, settings.missing_cost)) return false;
    return a.id < b.id;
  });
  if (merged.matches.size() > static_cast<std::size_t>(settings.top)) {
    merged.matches.resize(static_cast<std::size_t>(settings.top));
  }
  merged.targets = eligible_total;
  merged.candidates = chosen;
  merged.seconds = time.Seconds();
  return comm.Agree(decoded);
}

}  // namespace

}  // namespace shapedb::mpi
