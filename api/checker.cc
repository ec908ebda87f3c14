#include "api/checker.h"

#include <algorithm>

#include "api/distinction_build.h"

namespace shapedb {

Checker::Checker(const storage::Store* store, const storage::DescriptorConfig* config)
    : store_(store), config_(config) {}

Status Checker::CheckStore(CheckReport* report) const {
  const Status s = store_->Check(report);
  return s.ok() || s.IsCorruption() ? Status::OK() : s;
}

Status Checker::CheckIdCounter(MeshId next_id, CheckReport* report) const {
  // The in-memory id counter must never fall behind the store, or an id could be reused.
  Result<storage::DatabaseMeta> meta = store_->ReadMeta(nullptr);
  if (meta.ok() && meta->next_mesh_id != next_id) {
    report->problems.push_back("meta: next mesh id " + std::to_string(meta->next_mesh_id) +
                               " differs from the open database's " + std::to_string(next_id));
  }
  return Status::OK();
}

namespace {

// A sample of each scale's approximate lists (loaded from the store) against exact lists: every
// `stride`-th descriptor in mesh and point order, kDeepListSample per scale at most.
void SampleApproximateLists(const ComputedDistinction& c, double min_list_recall, CheckReport* report) {
  double recall = 0;
  std::uint64_t sampled = 0;
  for (std::size_t k = 0; k < c.maintained->scales.size(); ++k) {
    const index::RListMaintainer& lists = *c.maintained->scales[k];
    std::vector<index::Label> labels;
    for (const MeshInfo& m : c.meshes) {
      for (std::uint32_t p = 0;; ++p) {
        if (lists.ListLength({m.id, p}) == 0) break;
        labels.push_back({m.id, p});
      }
    }
    const std::size_t stride = std::max<std::size_t>(1, (labels.size() + Checker::kDeepListSample - 1) / Checker::kDeepListSample);
    for (std::size_t i = 0; i < labels.size(); i += stride) {
      const index::RListMaintainer::ListAudit audit = lists.AuditList(labels[i]);
      recall += audit.recall;
      ++sampled;
      if (!audit.nearest_points) {
        report->problems.push_back("deep: R-list of point " + std::to_string(labels[i].point) + " of mesh " +
                                   std::to_string(labels[i].mesh) + " at scale index " + std::to_string(k) +
                                   " names a descriptor that is not its mesh's nearest");
      }
    }
  }
  report->lists_sampled = sampled;
  report->list_recall = sampled > 0 ? recall / static_cast<double>(sampled) : 1.0;
  if (report->list_recall < min_list_recall) {
    report->problems.push_back("deep: approximate lists' recall@R " + std::to_string(report->list_recall) +
                               " over a sample of " + std::to_string(sampled) + " is below " +
                               std::to_string(min_list_recall));
  }
}

}  // namespace

Status Checker::CheckDistinction(CheckReport* report, Shards& shards, double min_list_recall) const {
  std::vector<std::string>& problems = report->problems;
  report->deep = true;
  const auto snap = store_->GetSnapshot();
  Result<std::optional<storage::DistinctionState>> read = store_->ReadDistinctionState(snap.get());
  SHAPEDB_RETURN_IF_ERROR(shards.Agree(read.status()));
  const std::optional<storage::DistinctionState>& state = *read;
  // Nothing current to compare while distinction is stale (on any shard).
  const bool current = state && state->complete;
  if (shards.Sum(current ? 1 : 0) != shards.count()) return Status::OK();
  const std::size_t scales = config_->options.scales.size();
  Result<std::optional<std::vector<storage::LikelihoodModel>>> models =
      store_->ReadLikelihoodModels(snap.get(), scales);
  SHAPEDB_RETURN_IF_ERROR(
      shards.Agree(!models.ok() && !models.status().IsCorruption() ? models.status() : Status::OK()));
  const bool usable = models.ok() && models->has_value();
  if (shards.Sum(usable ? 1 : 0) != shards.count()) {
    problems.push_back("deep: likelihood models are missing or damaged; distinction cannot be recomputed");
    return Status::OK();
  }
  const bool approximate = state->approximate_lists();
  Result<ComputedDistinction> computed =
      ComputeDistinction(*store_, snap.get(), *config_, *state, &**models, nullptr, &shards, approximate);
  if (approximate && computed.status().IsCorruption()) {
    problems.push_back("deep: the stored approximate lists cannot be loaded: " + computed.status().message());
    return Status::OK();
  }
  SHAPEDB_RETURN_IF_ERROR(computed.status());
  ComputedDistinction& c = *computed;
  report->deep_recomputed = true;
  if (approximate && c.maintained) SampleApproximateLists(c, min_list_recall, report);
  if (c.dist.empty()) c.meshes.clear();  // fewer than two classified meshes: nothing to compare
  // Every classified mesh's descriptors have a list at every scale (maintained mode only).
  std::size_t want_lists = 0;
  std::vector<const index::RListMaintainer*> lists;
  if (c.maintained) {
    for (const auto& m : c.maintained->scales) {
      want_lists += m->descriptor_count();
      lists.push_back(m.get());
    }
  }
  return CompareDistinction(*store_, snap.get(), *config_, *state, c, lists, want_lists, report);
}

Status CompareDistinction(const storage::Store& store, const storage::Store::Snapshot* snap,
                          const storage::DescriptorConfig& config, const storage::DistinctionState& stored_state,
                          const ComputedDistinction& c, const std::vector<const index::RListMaintainer*>& lists,
                          std::size_t want_lists, CheckReport* report) {
  std::vector<std::string>& problems = report->problems;
  const std::size_t scales = config.options.scales.size();
  SHAPEDB_ASSIGN_OR_RETURN(const std::uint64_t stored_lists, store.CountRLists(snap));
  if (want_lists != stored_lists) {
    problems.push_back("deep: " + std::to_string(stored_lists) + " R-lists stored, " + std::to_string(want_lists) +
                       " expected");
  }
  for (std::size_t k = 0; k < scales; ++k) {
    const auto scale = static_cast<std::uint8_t>(k);
    for (std::size_t i = 0; i < c.meshes.size(); ++i) {
      const MeshId id = c.meshes[i].id;
      const std::string where = " of mesh " + std::to_string(id) + " at scale index " + std::to_string(k);
      const struct {
        storage::ScaleRecord kind;
        std::string want;
        const char* what;
      } records[] = {
          {storage::ScaleRecord::kDistinction, storage::EncodeDistinction(c.dist[k][i]), "distinction"},
          {storage::ScaleRecord::kRtd, storage::EncodeRtd(c.rtds[k][i]), "RTD"},
          {storage::ScaleRecord::kFeatures, storage::EncodeFeatures(c.features[k][i]), "feature selection"},
      };
      for (const auto& r : records) {
        ++report->deep_records;
        SHAPEDB_ASSIGN_OR_RETURN(std::optional<std::string> got, store.ReadScaleRecordBytes(snap, r.kind, scale, id));
        if (!got) {
          problems.push_back("deep: " + std::string(r.what) + where + " is missing");
        } else if (*got != r.want) {
          problems.push_back("deep: " + std::string(r.what) + where + " differs from a computation from scratch");
        }
      }
      if (!stored_state.maintained) continue;
      // A stored list holds the exact first L meshes for some min(R, n) <= L <= R + spare
      // (spare entries spare most removals a search): it must be a prefix of the
      // from-scratch list, which holds R + spare.
      const std::size_t others = static_cast<std::size_t>(c.population) - 1;
      const std::size_t at_least = std::min<std::size_t>(stored_state.truncation, others);
      if (k >= lists.size()) return Status::Internal("the lists of a maintained scale are missing");
      const index::RListMaintainer& scratch = *lists[k];
      for (std::uint32_t p = 0; p < static_cast<std::uint32_t>(config.options.points); ++p) {
        if (scratch.ListLength({id, p}) == 0) continue;  // unclassified: no list
        const std::string what = "R-list of point " + std::to_string(p) + where;
        ++report->deep_records;
        Result<std::optional<storage::RListRecord>> got =
            store.ReadRList(snap, scale, id, static_cast<std::uint32_t>(p));
        if (!got.ok() && !got.status().IsCorruption()) return got.status();
        if (got.ok() && !got->has_value()) {
          problems.push_back("deep: " + what + " is missing");
          continue;
        }
        const std::vector<index::StoredEntry> want = scratch.StoredList({id, p});
        if (!got.ok() || (*got)->list.size() < at_least || (*got)->list.size() > want.size() ||
            !std::equal((*got)->list.begin(), (*got)->list.end(), want.begin()) ||
            (*got)->generation != stored_state.generation) {
          problems.push_back("deep: " + what + " differs from a computation from scratch");
        }
      }
    }
  }
  return Status::OK();
}

Status Checker::Verdict(const CheckReport& report) {
  if (report.problems.empty()) return Status::OK();
  return Status::Corruption(std::to_string(report.problems.size()) +
                            " problem(s) found, first: " + report.problems.front());
}

}  // namespace shapedb
