#include "api/shard_candidates.h"

#include <algorithm>

#include <tbb/parallel_for.h>

#include "api/wire.h"

namespace shapedb {
namespace {

// What every shard tells the others about its shard: its meshes and, per scale, how many
// selected features (index rows) each has.
struct ShardRows {
  std::vector<MeshId> ids;
  std::vector<std::vector<std::uint32_t>> counts;  // per scale, per mesh
};

std::string EncodeShardRows(const FeatureSets& sets) {
  ByteWriter w;
  std::vector<MeshId> ids;
  for (const MeshInfo& m : sets.meshes) ids.push_back(m.id);
  w.PutVector(ids);
  w.Put<std::uint64_t>(sets.scales.size());
  for (std::size_t k = 0; k < sets.scales.size(); ++k) {
    std::vector<std::uint32_t> counts(sets.meshes.size(), 0);
    for (std::size_t i = 0; i < sets.meshes.size(); ++i) {
      if (sets.selected[k][i]) counts[i] = static_cast<std::uint32_t>(sets.selected[k][i]->descriptors.rows());
    }
    w.PutVector(counts);
  }
  return w.Take();
}

Status DecodeShardRows(const std::string& bytes, std::size_t scales, ShardRows* out) {
  ByteReader r(bytes);
  SHAPEDB_RETURN_IF_ERROR(r.GetVector(&out->ids));
  std::uint64_t n = 0;
  SHAPEDB_RETURN_IF_ERROR(r.Get(&n));
  if (n != scales) return Status::Corruption("the shards' feature sets have different scales");
  out->counts.resize(scales);
  for (auto& c : out->counts) {
    SHAPEDB_RETURN_IF_ERROR(r.GetVector(&c));
    if (c.size() != out->ids.size()) return Status::Corruption("a shard's row counts are malformed");
  }
  return Status::OK();
}

// Shard 0's centroids at one scale from the sample rows every shard sent (`parts`: per shard the
// sample positions it holds, then their rows), as one database fits them on its own sample.
Result<std::string> FitCentroidsOfParts(const std::vector<std::string>& parts, std::size_t sample_size,
                                        std::size_t groups) {
  index::CandidateMatrix sample;
  std::vector<char> filled(sample_size, 0);
  for (const std::string& part : parts) {
    ByteReader r(part);
    std::vector<std::uint64_t> which;
    index::CandidateMatrix rows;
    SHAPEDB_RETURN_IF_ERROR(r.GetVector(&which));
    SHAPEDB_RETURN_IF_ERROR(GetMatrix(&r, &rows));
    if (static_cast<Eigen::Index>(which.size()) != rows.rows())
      return Status::Corruption("a shard's sample is malformed");
    if (which.empty()) continue;
    if (sample.size() == 0) sample.resize(static_cast<Eigen::Index>(sample_size), rows.cols());
    if (rows.cols() != sample.cols()) return Status::Corruption("the shards' features have different dimensions");
    for (std::size_t i = 0; i < which.size(); ++i) {
      if (which[i] >= sample_size || filled[which[i]]) return Status::Corruption("a shard's sample is malformed");
      filled[which[i]] = 1;
      sample.row(static_cast<Eigen::Index>(which[i])) = rows.row(static_cast<Eigen::Index>(i));
    }
  }
  if (std::count(filled.begin(), filled.end(), 1) != static_cast<std::ptrdiff_t>(sample_size)) {
    return Status::Corruption("the shards' samples do not make up the whole sample");
  }
  ByteWriter w;
  PutMatrix(&w, sample_size == 0 ? index::CandidateMatrix() : index::FitCentroids(sample, groups));
  return w.Take();
}

}  // namespace

Status BuildShardCandidates(Shards& shards, std::shared_ptr<const FeatureSets> sets, ShardCandidateIndex* out) {
  *out = ShardCandidateIndex();
  const std::size_t scales = sets->scales.size();
  const std::vector<std::string> all = shards.AllGather(EncodeShardRows(*sets));
  std::vector<ShardRows> rows_of(all.size());
  Status decoded = Status::OK();
  for (std::size_t r = 0; r < all.size() && decoded.ok(); ++r) decoded = DecodeShardRows(all[r], scales, &rows_of[r]);
  // Every mesh by global position (id order, as one database orders them), with its rows.
  std::vector<std::pair<MeshId, std::size_t>> order;  // id, shard
  for (std::size_t r = 0; r < rows_of.size() && decoded.ok(); ++r) {
    for (MeshId id : rows_of[r].ids) order.emplace_back(id, r);
  }
  std::sort(order.begin(), order.end());
  for (std::size_t i = 1; i < order.size() && decoded.ok(); ++i) {
    if (order[i].first == order[i - 1].first)
      decoded = Status::Corruption("mesh " + std::to_string(order[i].first) + " is on two shards");
  }
  SHAPEDB_RETURN_IF_ERROR(shards.Agree(decoded));
  for (const auto& [id, shard] : order) out->ids.push_back(id);
  for (const MeshInfo& m : sets->meshes) {
    out->global_of.push_back(
        static_cast<std::uint32_t>(std::lower_bound(out->ids.begin(), out->ids.end(), m.id) - out->ids.begin()));
  }
  std::vector<std::size_t> at(rows_of.size(), 0);  // per shard, its next mesh in id order
  std::vector<std::size_t> shard_index(order.size());
  for (std::size_t g = 0; g < order.size(); ++g) shard_index[g] = at[order[g].second]++;
  for (std::size_t k = 0; k < scales; ++k) {
    // The global row offset of each mesh's first row at this scale.
    std::vector<std::size_t> offset(order.size() + 1, 0);
    for (std::size_t g = 0; g < order.size(); ++g) {
      offset[g + 1] = offset[g] + rows_of[order[g].second].counts[k][shard_index[g]];
    }
    const std::size_t total = offset.back();
    const std::vector<std::size_t> sample = index::CentroidSample(total);
    index::CandidateRows rows = CandidateRowsAt(*sets, k);
    // This shard's rows in the sample, with their places in it.
    std::vector<std::uint64_t> which;
    std::vector<Eigen::Index> local;
    Eigen::Index row = 0;
    for (std::size_t i = 0; i < sets->meshes.size(); ++i) {
      if (!sets->selected[k][i]) continue;
      const std::size_t first = offset[out->global_of[i]];
      for (Eigen::Index j = 0; j < sets->selected[k][i]->descriptors.rows(); ++j, ++row) {
        const auto it = std::lower_bound(sample.begin(), sample.end(), first + static_cast<std::size_t>(j));
        if (it != sample.end() && *it == first + static_cast<std::size_t>(j)) {
          which.push_back(static_cast<std::uint64_t>(it - sample.begin()));
          local.push_back(row);
        }
      }
    }
    index::CandidateMatrix mine(static_cast<Eigen::Index>(local.size()), rows.rows.cols());
    for (std::size_t i = 0; i < local.size(); ++i) mine.row(static_cast<Eigen::Index>(i)) = rows.rows.row(local[i]);
    ByteWriter w;
    w.PutVector(which);
    PutMatrix(&w, mine);
    const std::vector<std::string> parts = shards.Gather(w.Take(), 0);
    Result<std::string> fitted = std::string();
    if (shards.index() == 0) fitted = FitCentroidsOfParts(parts, sample.size(), index::CandidateGroups(total));
    SHAPEDB_RETURN_IF_ERROR(shards.Agree(fitted.status()));
    const std::string centroids_bytes = shards.Broadcast(*fitted, 0);
    index::CandidateMatrix centroids;
    ByteReader r(centroids_bytes);
    SHAPEDB_RETURN_IF_ERROR(shards.Agree(GetMatrix(&r, &centroids)));
    out->scales.push_back(
        std::make_unique<index::CandidateIndex>(std::move(rows), sets->meshes.size(), std::move(centroids)));
  }
  out->sets = std::move(sets);
  return Status::OK();
}

Status ShardedSearchedTargets(Shards& shards, const std::shared_ptr<const FeatureSets>& sets,
                              const std::vector<std::size_t>& eligible,
                              const std::vector<const engine::PdsFeatures*>& query,
                              const std::vector<std::size_t>& scales, const engine::PdsSettings& settings,
                              ShardCandidateIndex* cache, std::vector<std::size_t>* searched, std::uint64_t* chosen,
                              std::uint64_t* eligible_total) {
  *eligible_total = shards.Sum(eligible.size());
  if (settings.exhaustive || *eligible_total <= static_cast<std::uint64_t>(settings.candidates)) {
    *searched = eligible;
    *chosen = *eligible_total;
    return Status::OK();
  }
  if (shards.Sum(cache->sets != sets ? 1 : 0) > 0) SHAPEDB_RETURN_IF_ERROR(BuildShardCandidates(shards, sets, cache));
  // Each shard's nearest targets per scale and query feature, among its eligible ones.
  std::vector<char> allowed(sets->meshes.size(), 0);
  for (std::size_t t : eligible) allowed[t] = 1;
  const std::vector<index::CandidateQuery> queries = CandidateQueries(query, settings);
  std::vector<std::vector<std::vector<index::ScoredTarget>>> nearest(scales.size());
  tbb::parallel_for(std::size_t{0}, scales.size(), [&](std::size_t s) {
    nearest[s] = cache->scales[scales[s]]->NearestScoredTargets(queries[s], settings.candidate_neighbors,
                                                                settings.candidate_probes, &allowed);
  });
  ByteWriter w;
  for (auto& per_scale : nearest) {
    w.Put<std::uint64_t>(per_scale.size());
    for (std::vector<index::ScoredTarget>& list : per_scale) {
      for (index::ScoredTarget& t : list) t.target = cache->global_of[t.target];
      w.PutVector(list);
    }
  }
  const std::vector<std::string> parts = shards.Gather(w.Take(), 0);
  // Shard 0 merges them (one database's lists: nearest first, ties by position) and votes.
  Result<std::string> voted = std::string();
  if (shards.index() == 0) {
    voted = [&]() -> Result<std::string> {
      std::vector<ByteReader> readers;
      for (const std::string& part : parts) readers.emplace_back(part);
      std::vector<std::vector<std::vector<std::uint32_t>>> lists(scales.size());
      std::vector<index::ScoredTarget> merged, one;
      for (std::size_t s = 0; s < scales.size(); ++s) {
        std::uint64_t rows = 0;
        for (ByteReader& r : readers) {
          std::uint64_t n = 0;
          SHAPEDB_RETURN_IF_ERROR(r.Get(&n));
          if (n != static_cast<std::uint64_t>(query[s]->descriptors.rows()))
            return Status::Corruption("a shard answered for another query");
          rows = n;
        }
        lists[s].resize(rows);
        for (std::uint64_t q = 0; q < rows; ++q) {
          merged.clear();
          for (ByteReader& r : readers) {
            SHAPEDB_RETURN_IF_ERROR(r.GetVector(&one));
            merged.insert(merged.end(), one.begin(), one.end());
          }
          std::sort(merged.begin(), merged.end());
          merged.resize(std::min(merged.size(), static_cast<std::size_t>(std::max(settings.candidate_neighbors, 0))));
          for (const index::ScoredTarget& t : merged) {
            if (t.target >= cache->ids.size()) return Status::Corruption("a shard proposed an unknown target");
            lists[s][q].push_back(t.target);
          }
        }
      }
      ByteWriter out;
      out.PutVector(index::VoteForCandidates(lists, cache->ids.size(), static_cast<std::size_t>(settings.candidates)));
      return out.Take();
    }();
  }
  SHAPEDB_RETURN_IF_ERROR(shards.Agree(voted.status()));
  const std::string bytes = shards.Broadcast(*voted, 0);
  std::vector<std::uint32_t> candidates;
  ByteReader r(bytes);
  SHAPEDB_RETURN_IF_ERROR(shards.Agree(r.GetVector(&candidates)));
  *chosen = candidates.size();
  searched->clear();
  for (std::uint32_t g : candidates) {
    const int position = g < cache->ids.size() ? sets->Find(cache->ids[g]) : -1;
    if (position >= 0) searched->push_back(static_cast<std::size_t>(position));
  }
  return Status::OK();
}

}  // namespace shapedb
