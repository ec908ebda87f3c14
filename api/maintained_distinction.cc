#include "api/maintained_distinction.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <set>

#include "api/distinction_build.h"
#include "api/shard_exchange.h"
#include "api/wire.h"
#include "engine/common/parallel.h"
#include "engine/common/stopwatch.h"
#include "engine/distinction/rtd.h"
#include "engine/distinction/selection.h"

namespace shapedb {
namespace {

// A row-major matrix as the flat #P by d rows the maintainers take.
std::vector<float> Rows(const DescriptorMatrix& m) { return std::vector<float>(m.data(), m.data() + m.size()); }

// Likelihood and predicted distinction of each row under a scale's stored model, as stored.
void PredictStored(const storage::LikelihoodModel& model, const std::vector<float>& rows, int dim,
                   std::vector<float>* likelihood, std::vector<float>* predicted) {
  const Eigen::Index n = static_cast<Eigen::Index>(rows.size()) / dim;
  const Prediction p = Predict(model, engine::RowMatrixXf(Eigen::Map<const engine::RowMatrixXf>(rows.data(), n, dim)));
  likelihood->clear();
  predicted->clear();
  for (Eigen::Index r = 0; r < n; ++r) {
    likelihood->push_back(static_cast<float>(p.likelihood[r]));
    predicted->push_back(static_cast<float>(p.predicted[static_cast<std::size_t>(r)]));
  }
}

// Every list of a state has the same length: min(R, listed meshes - 1).
int ListLength(const index::RListMaintainer& m, const MaintainedState::MeshCache& c,
               const storage::DistinctionState& state) {
  const std::size_t others = m.mesh_count() - (c.listed ? 1 : 0);
  return static_cast<int>(std::min<std::size_t>(others, static_cast<std::size_t>(state.truncation)));
}

// The RTD row of one descriptor: its list's distance at each rank.
void RtdRow(const index::RListMaintainer& m, index::Label label, const std::vector<int>& ranks, float* row) {
  for (std::size_t j = 0; j < ranks.size(); ++j) {
    row[j] = static_cast<float>(m.ListDistance(label, static_cast<std::size_t>(ranks[j] - 1)));
  }
}

}  // namespace

storage::RListRecord MaintainedList(const index::RListMaintainer& m, index::Label label, std::uint64_t generation) {
  storage::RListRecord r;
  r.generation = generation;
  // Spare entries included: without them, the first removals after a reopen would search
  // again for every list they shorten below R (a cover-tree search each, minutes per removal
  // on the PSB set at R = 128).
  r.list = m.StoredList(label);
  return r;
}

MeshScaleRecords MaintainedMeshRecords(const index::RListMaintainer& m, MeshId id, const MaintainedState::MeshCache& c,
                                       std::size_t scale, const storage::DistinctionState& state, int points,
                                       bool with_rtd) {
  MeshScaleRecords out;
  out.dist.generation = out.rtd.generation = out.features.generation = state.generation;
  out.dist.likelihood = c.likelihood[scale];
  out.dist.predicted = c.predicted[scale];
  out.list_length = ListLength(m, c, state);
  // A mesh not in the lists has none; its ranks are fixed so that its records never depend
  // on how many meshes are.
  out.rtd_length = c.listed ? std::max(1, out.list_length) : 1;
  if (with_rtd) out.rtd.ranks = engine::RtdRanks(out.rtd_length);
  const bool rows = with_rtd && c.listed && out.list_length > 0;
  if (rows) out.rtd.distances.resize(static_cast<std::size_t>(points) * out.rtd.ranks.size());
  std::vector<double> priority(static_cast<std::size_t>(points));
  for (int p = 0; p < points; ++p) {
    const index::Label l{id, static_cast<std::uint32_t>(p)};
    const float score = c.classified ? static_cast<float>(m.Score(l)) : std::nanf("");
    out.dist.scores.push_back(score);
    priority[static_cast<std::size_t>(p)] =
        SelectionPriority(state.unsupervised(), score, c.likelihood[scale][static_cast<std::size_t>(p)]);
    if (rows) RtdRow(m, l, out.rtd.ranks, &out.rtd.distances[static_cast<std::size_t>(p) * out.rtd.ranks.size()]);
  }
  out.features.min_length = state.min_length * c.mean_distance;
  out.features.by_prediction = !c.classified;
  out.features.indices =
      engine::SelectSpread(c.positions, priority, out.features.min_length, static_cast<int>(state.max_features));
  return out;
}

MaintainedDistinction::MaintainedDistinction(const storage::Store* store, const storage::DescriptorConfig* config,
                                             std::shared_ptr<Shards> shards)
    : store_(store), config_(config), shards_(std::move(shards)) {}

Result<bool> MaintainedDistinction::Ready(const PcaSet& bases) {
  if (state_) return true;
  // Every shard holds the same state and bases: they all answer alike.
  SHAPEDB_ASSIGN_OR_RETURN(std::optional<storage::DistinctionState> state, store_->ReadDistinctionState(nullptr));
  if (!state || !state->maintained || !state->complete) return false;
  // Compressed descriptors of another PCA generation are not what the lists were built on.
  if (!bases.state.complete || bases.state.generation != state->pca_generation) return false;
  SHAPEDB_RETURN_IF_ERROR(shards_->Agree(Load(bases)));
  return true;
}

Status MaintainedDistinction::Load(const PcaSet& bases) {
  const engine::Stopwatch time;
  const auto snap = store_->GetSnapshot();
  SHAPEDB_ASSIGN_OR_RETURN(std::optional<storage::DistinctionState> state, store_->ReadDistinctionState(snap.get()));
  if (!state) return Status::Corruption("maintained distinction has no state");
  auto ms = std::make_unique<MaintainedState>();
  ms->state = *state;
  const std::size_t scales = config_->options.scales.size();
  const int points = config_->options.points;
  SHAPEDB_ASSIGN_OR_RETURN(std::optional<std::vector<storage::LikelihoodModel>> models,
                           store_->ReadLikelihoodModels(snap.get(), scales));
  if (!models) return Status::Corruption("maintained distinction is missing a likelihood model");
  ms->models = std::move(*models);
  std::vector<MeshInfo> meshes;  // with their distinction classes (the pseudo-classes when unsupervised)
  SHAPEDB_RETURN_IF_ERROR(store_->ForEachMesh(snap.get(), [&](const MeshInfo& m) {
    meshes.push_back(m);
    return Status::OK();
  }));
  for (MeshInfo& m : meshes) {
    SHAPEDB_ASSIGN_OR_RETURN(m.class_name, DistinctionClassOf(*store_, snap.get(), *state, m));
    MaintainedState::MeshCache& c = ms->meshes[m.id];
    SHAPEDB_ASSIGN_OR_RETURN(storage::SampleRecord s, store_->ReadSamples(snap.get(), m.id));
    c.positions = std::move(s.positions);
    c.mean_distance = s.mean_distance;
    c.classified = !m.class_name.empty();
    c.listed = InLists(*state, m.class_name);
    for (std::size_t k = 0; k < scales; ++k) {
      SHAPEDB_ASSIGN_OR_RETURN(std::optional<storage::DistinctionRecord> d,
                               store_->ReadDistinction(snap.get(), static_cast<std::uint8_t>(k), m.id));
      if (!d) return Status::Corruption("maintained distinction of mesh " + std::to_string(m.id) + " is missing");
      c.likelihood.push_back(std::move(d->likelihood));
      c.predicted.push_back(std::move(d->predicted));
    }
  }
  SHAPEDB_ASSIGN_OR_RETURN(const engine::DistinctionMetric metric, engine::ParseMetric(state->metric));
  // Every shard's listed meshes, in id order: class ids are numbered in that order on every
  // shard alike, and the other shards' meshes are known by their class (empty: none).
  std::vector<std::pair<MeshId, std::string>> everywhere;  // mesh, class
  for (const MeshInfo& m : meshes) {
    if (InLists(*state, m.class_name)) everywhere.emplace_back(m.id, m.class_name);
  }
  if (!shards_->single()) {
    SHAPEDB_ASSIGN_OR_RETURN(everywhere, AllClassified(*shards_, everywhere));
  }
  std::vector<std::pair<MeshId, int>> classified, remote;  // mesh, class id: held here, elsewhere
  std::set<MeshId> classified_ids;
  for (const auto& [id, cls] : everywhere) {
    const int class_id = cls.empty() ? -1 : ms->ClassId(cls);
    if (!shards_->Owns(id)) {
      remote.emplace_back(id, class_id);
      continue;
    }
    classified_ids.insert(id);
    classified.emplace_back(id, class_id);
  }
  // The scales are independent (their own descriptors, lists and cover tree): loaded in
  // parallel.
  std::vector<std::unique_ptr<index::RListMaintainer>> loaded(scales);
  std::vector<std::vector<std::vector<float>>> held(scales);  // per scale, the rows of `classified`
  SHAPEDB_RETURN_IF_ERROR(shards_->Agree(engine::ParallelForStatus(0, scales, [&](std::size_t k) -> Status {
    const auto scale = static_cast<std::uint8_t>(k);
    const storage::PcaRecord* basis = bases.Find(ms->descriptor(), k);
    if (basis == nullptr) return Status::Corruption("maintained distinction has no PCA basis at a scale");
    std::vector<index::RListMaintainer::BulkMesh> bulk;
    for (const auto& [id, class_id] : classified) {
      SHAPEDB_ASSIGN_OR_RETURN(storage::DescriptorBlock b, store_->ReadDescriptor(snap.get(), ms->kind(), scale, id));
      bulk.push_back({id, class_id, Rows(b.values)});
      if (!shards_->single()) held[k].push_back(bulk.back().descriptors);
    }
    index::RListOptions ro;
    ro.r = static_cast<int>(state->truncation);
    ro.metric = metric;
    ro.distributed = !shards_->single();
    ro.score_gains = state->score_gains;
    auto m = std::make_unique<index::RListMaintainer>(basis->model.output_dim(), ro);
    const std::string where = "scale index " + std::to_string(k);
    SHAPEDB_RETURN_IF_ERROR(m->BeginLoadHeld(std::move(bulk), remote).WithContext(where));
    // The scale's lists by one scan in key order (mesh, then point), each handed over as it is
    // read: point reads would each fold the list's pending edits separately, and holding a
    // whole scale's lists at once would double the state's memory.
    SHAPEDB_RETURN_IF_ERROR(
        store_->ForEachRList(snap.get(), scale, [&](MeshId id, std::uint32_t p, storage::RListRecord&& r) -> Status {
          if (!classified_ids.contains(id) || p >= static_cast<std::uint32_t>(points))
            return Status::OK();  // not loaded
          return m->LoadList({id, p}, r.list).WithContext(where);
        }));
    loaded[k] = std::move(m);
    return Status::OK();
  })));
  // On shards, the entries naming other shards' meshes get their distances as those meshes'
  // descriptors come round the ring, one shard's at a time.
  std::vector<MeshId> held_ids;
  for (const auto& [id, class_id] : classified) held_ids.push_back(id);
  SHAPEDB_RETURN_IF_ERROR(ForEachRemoteBlock(
      *shards_, held_ids, held,
      [&](std::size_t k, const auto& ids, const auto& rows) { return loaded[k]->MeasureBlock(ids, rows); }));
  SHAPEDB_RETURN_IF_ERROR(shards_->Agree(engine::ParallelForStatus(0, scales, [&](std::size_t k) -> Status {
    return loaded[k]->FinishLoad().WithContext("scale index " + std::to_string(k));
  })));
  for (auto& m : loaded) ms->scales.push_back(std::move(m));
  state_ = std::move(ms);
  load_seconds_ = time.Seconds();
  return Status::OK();
}

void MaintainedDistinction::Drop() { state_.reset(); }

MaintainedDistinction::Memory MaintainedDistinction::MemoryUse() const {
  Memory out;
  if (!state_) return out;
  for (const auto& m : state_->scales) {
    const index::RListMaintainer::Memory u = m->MemoryUse();
    out.lists += u.lists;
    out.per_list += u.per_list;
    out.descriptors += u.descriptors;
    out.trees += u.tree;
  }
  const auto floats = [](const std::vector<std::vector<float>>& v) {
    std::size_t n = v.capacity() * sizeof(std::vector<float>);
    for (const auto& x : v) n += x.capacity() * sizeof(float);
    return n;
  };
  for (const auto& [id, c] : state_->meshes) {
    // A map node: the pair and about four pointers of bookkeeping.
    out.meshes += sizeof(std::pair<const MeshId, MaintainedState::MeshCache>) + 4 * sizeof(void*) +
                  static_cast<std::size_t>(c.positions.size()) * sizeof(double) + floats(c.likelihood) +
                  floats(c.predicted);
    for (const auto& per_scale : c.stored) {
      for (const auto& encoded : per_scale) out.caches += encoded ? encoded->capacity() : 0;
    }
    out.caches += floats(c.rtd_rows) + c.rtd_length.capacity() * sizeof(int);
  }
  for (const storage::LikelihoodModel& m : state_->models) {
    out.models += static_cast<std::size_t>(m.gaussian.covariance.size() + m.gaussian.inverse_chol.size() +
                                           m.gaussian.mean.size()) *
                  sizeof(double);
  }
  return out;
}

void MaintainedDistinction::Adopt(std::unique_ptr<MaintainedState> state) {
  state_ = std::move(state);
  load_seconds_ = 0;
}

Status MaintainedDistinction::PutRecords(std::size_t scale, const index::RListChanges& changes,
                                         storage::Store::Batch* batch, WriteStats* stats) {
  MaintainedState* ms = state_.get();
  const auto k = static_cast<std::uint8_t>(scale);
  const int points = config_->options.points;
  std::vector<MeshId> ids;
  for (MeshId id : changes.meshes) {
    if (ms->meshes.contains(id)) ids.push_back(id);
  }
  // Each list's edits in the order they were made, found by label.
  std::vector<const index::RListChanges::Splice*> splices;
  splices.reserve(changes.splices.size());
  for (const auto& e : changes.splices) splices.push_back(&e);
  std::stable_sort(splices.begin(), splices.end(), [](const auto* a, const auto* b) { return a->label < b->label; });
  // Records are computed, encoded and compared with the stored ones in parallel (each task
  // reads the store and writes only its own mesh's cache), then added in order.
  static constexpr storage::ScaleRecord kRecords[] = {storage::ScaleRecord::kDistinction, storage::ScaleRecord::kRtd,
                                                      storage::ScaleRecord::kFeatures};
  struct Encoded {
    std::array<std::optional<std::string>, 3> records;  // by kRecords; nullopt: unchanged
    struct List {
      std::uint32_t point;
      std::string value;
      enum { kPut, kMerge, kDelete } op;
    };
    std::vector<List> lists;
  };
  std::vector<Encoded> encoded(ids.size());
  // Whether a record differs from the stored one (by the mesh's cached encodings when known,
  // else read back); out receives it when it does, and the cache what is stored after the write.
  const auto changed = [&](storage::ScaleRecord kind, MeshId id, std::string value, std::optional<std::string>* cached,
                           std::optional<std::string>* out) -> Status {
    if (!*cached) {
      SHAPEDB_ASSIGN_OR_RETURN(std::optional<std::string> old, store_->ReadScaleRecordBytes(nullptr, kind, k, id));
      if (!old) {
        *cached = value;
        *out = std::move(value);
        return Status::OK();
      }
      *cached = std::move(old);
    }
    if (**cached != value) {
      *cached = value;
      *out = std::move(value);
    }
    return Status::OK();
  };
  SHAPEDB_RETURN_IF_ERROR(engine::ParallelForStatus(0, ids.size(), [&](std::size_t i) -> Status {
    const MeshId id = ids[i];
    MaintainedState::MeshCache& c = ms->meshes.at(id);  // each task its own mesh
    if (c.stored.size() <= scale) c.stored.resize(scale + 1);
    if (c.rtd_length.size() <= scale) c.rtd_length.resize(scale + 1, -1);
    if (c.rtd_rows.size() <= scale) c.rtd_rows.resize(scale + 1);
    auto& cached = c.stored[scale];
    const index::RListMaintainer& m = *ms->scales[scale];
    MeshScaleRecords r = MaintainedMeshRecords(m, id, c, scale, ms->state, points, /*with_rtd=*/false);
    // The RTD rows, as MaintainedMeshRecords makes them: from the cache where the encoding
    // it mirrors is known and the length is the same, refreshing the rows whose first R
    // entries changed; all of them otherwise.
    r.rtd.ranks = engine::RtdRanks(r.rtd_length);
    std::vector<float>& rows = c.rtd_rows[scale];
    const std::size_t width = r.rtd.ranks.size();
    const auto refresh = [&](std::uint32_t p) { RtdRow(m, {id, p}, r.rtd.ranks, &rows[p * width]); };
    if (c.listed && r.list_length > 0) {
      if (cached[1] && c.rtd_length[scale] == r.rtd_length && rows.size() == static_cast<std::size_t>(points) * width) {
        for (auto it = changes.prefixes.lower_bound(index::Label{id, 0});
             it != changes.prefixes.end() && it->mesh == id; ++it) {
          if (it->point >= static_cast<std::uint32_t>(points)) continue;
          // A list edited in place changed only from its first splice on: the ranks before it
          // keep their distances, the others are measured again.
          const index::Label l = *it;
          std::uint32_t from = 0;
          if (!changes.replaced.contains(l)) {
            using Splice = index::RListChanges::Splice;
            auto s = std::lower_bound(splices.begin(), splices.end(), l,
                                      [](const Splice* a, const index::Label& b) { return a->label < b; });
            from = std::numeric_limits<std::uint32_t>::max();
            for (; s != splices.end() && (*s)->label == l; ++s) from = std::min(from, (*s)->position);
            if (from == std::numeric_limits<std::uint32_t>::max()) from = 0;
          }
          for (std::size_t j = 0; j < width; ++j) {
            const auto position = static_cast<std::size_t>(r.rtd.ranks[j] - 1);
            if (position < from) continue;
            rows[l.point * width + j] = static_cast<float>(m.ListDistance(l, position));
          }
        }
      } else {
        rows.assign(static_cast<std::size_t>(points) * width, 0.0f);
        for (int p = 0; p < points; ++p) refresh(static_cast<std::uint32_t>(p));
      }
      r.rtd.distances = rows;
    } else {
      rows.clear();
    }
    c.rtd_length[scale] = r.rtd_length;
    Encoded& e = encoded[i];
    const std::string values[] = {storage::EncodeDistinction(r.dist), storage::EncodeRtd(r.rtd),
                                  storage::EncodeFeatures(r.features)};
    for (std::size_t j = 0; j < 3; ++j)
      SHAPEDB_RETURN_IF_ERROR(changed(kRecords[j], id, values[j], &cached[j], &e.records[j]));
    for (int p = 0; p < points; ++p) {
      const index::Label l{id, static_cast<std::uint32_t>(p)};
      if (!c.listed) {
        e.lists.push_back({l.point, std::string(), Encoded::List::kDelete});
        continue;
      }
      if (!changes.lists.contains(l)) continue;
      using Splice = index::RListChanges::Splice;
      const auto first = std::lower_bound(splices.begin(), splices.end(), l,
                                          [](const Splice* a, const index::Label& b) { return a->label < b; });
      const auto last = std::upper_bound(first, splices.end(), l,
                                         [](const index::Label& a, const Splice* b) { return a < b->label; });
      if (changes.replaced.contains(l) || first == last) {
        e.lists.push_back(
            {l.point, storage::EncodeRList(MaintainedList(m, l, ms->state.generation)), Encoded::List::kPut});
        continue;
      }
      for (auto it = first; it != last; ++it) {
        const Splice& sp = **it;
        storage::RListEdit edit;
        edit.generation = ms->state.generation;
        edit.position = sp.position;
        edit.erase = sp.erase;
        if (sp.inserted) edit.inserted.emplace_back(sp.inserted->mesh, sp.inserted->point);
        edit.length = sp.length;
        e.lists.push_back({l.point, storage::EncodeRListEdit(edit), Encoded::List::kMerge});
      }
    }
    return Status::OK();
  }));
  for (std::size_t i = 0; i < ids.size(); ++i) {
    const Encoded& e = encoded[i];
    for (std::size_t j = 0; j < 3; ++j) {
      if (!e.records[j]) continue;
      batch->PutScaleRecordBytes(kRecords[j], k, ids[i], *e.records[j]);
      ++stats->records_written;
    }
    std::optional<std::uint32_t> last_point;
    for (const Encoded::List& l : e.lists) {
      switch (l.op) {
        case Encoded::List::kDelete: batch->DeleteRList(k, ids[i], l.point); continue;
        case Encoded::List::kPut: batch->PutRListBytes(k, ids[i], l.point, l.value); break;
        case Encoded::List::kMerge: batch->MergeRListEdit(k, ids[i], l.point, l.value); break;
      }
      if (l.point != last_point) ++stats->lists_changed;  // a list, not an edit
      last_point = l.point;
    }
  }
  return Status::OK();
}

Status MaintainedDistinction::AddToLists(MeshId id, int class_id, std::vector<std::vector<float>> rows,
                                         std::vector<index::RListChanges>* changes, WriteStats* stats) {
  MaintainedState* ms = state_.get();
  const std::size_t scales = ms->scales.size();
  const std::uint32_t owner = shards_->OwnerOf(id);
  const bool held = shards_->Owns(id);
  const engine::Stopwatch time;
  if (!shards_->single()) {
    // Every shard looks for the lists the new mesh enters among its own.
    ByteWriter w;
    if (held) {
      for (const std::vector<float>& r : rows) w.PutVector(r);
    }
    const std::string bytes = shards_->Broadcast(w.Take(), owner);
    Status got = Status::OK();
    if (!held) {
      ByteReader r(bytes);
      rows.assign(scales, {});
      for (std::size_t k = 0; k < scales && got.ok(); ++k) got = r.GetVector(&rows[k]);
    }
    SHAPEDB_RETURN_IF_ERROR(shards_->Agree(got));
  }
  if (rows.size() != scales) return Status::Internal("a mesh's rows at every scale");
  // The scales are independent: maintain them in parallel.
  std::vector<index::RListMaintainer::InsertPlan> plans(scales);
  SHAPEDB_RETURN_IF_ERROR(shards_->Agree(engine::ParallelForStatus(0, scales, [&](std::size_t k) -> Status {
    SHAPEDB_ASSIGN_OR_RETURN(plans[k], ms->scales[k]->PlanInsert(id, rows[k]));
    return Status::OK();
  })));
  // The new mesh's own lists: its nearest meshes over every shard (each mesh is on one shard
  // only, so the nearest of the union are the nearest of each shard's nearest).
  std::vector<std::vector<std::vector<index::MeshNeighbor>>> lists(scales);
  if (shards_->single()) {
    for (std::size_t k = 0; k < scales; ++k) lists[k] = std::move(plans[k].nearest_here);
  } else {
    ByteWriter w;
    for (std::size_t k = 0; k < scales; ++k) {
      w.Put<std::uint64_t>(plans[k].nearest_here.size());
      for (const auto& list : plans[k].nearest_here) w.PutVector(list);
    }
    const std::vector<std::string> parts = shards_->Gather(w.Take(), owner);
    Status merged = Status::OK();
    if (held) {
      for (std::size_t k = 0; k < scales; ++k) lists[k].resize(plans[k].nearest_here.size());
      merged = ForEachPart(parts, [&](std::size_t, ByteReader& r) -> Status {
        for (std::size_t k = 0; k < scales; ++k) {
          std::uint64_t n = 0;
          SHAPEDB_RETURN_IF_ERROR(r.Get(&n));
          if (n != lists[k].size()) return Status::Corruption("a shard answered for another mesh");
          std::vector<index::MeshNeighbor> part;
          for (auto& list : lists[k]) {
            SHAPEDB_RETURN_IF_ERROR(r.GetVector(&part));
            list.insert(list.end(), part.begin(), part.end());
          }
        }
        return Status::OK();
      });
      for (std::size_t k = 0; k < scales && merged.ok(); ++k) {
        for (auto& list : lists[k]) {
          std::sort(list.begin(), list.end());
          list.resize(std::min(list.size(), ms->scales[k]->capacity()));
        }
      }
    }
    SHAPEDB_RETURN_IF_ERROR(shards_->Agree(merged));
  }
  const Status applied = engine::ParallelForStatus(0, scales, [&](std::size_t k) {
    return ms->scales[k]->ApplyInsert(plans[k], id, class_id, held ? &rows[k] : nullptr, lists[k], &(*changes)[k]);
  });
  stats->maintain_seconds += time.Seconds();
  return shards_->Agree(applied);
}

Status MaintainedDistinction::RemoveFromLists(MeshId id, std::vector<index::RListChanges>* changes, WriteStats* stats) {
  MaintainedState* ms = state_.get();
  const std::size_t scales = ms->scales.size();
  const engine::Stopwatch time;
  const int class_id = ms->scales.empty() ? -1 : ms->scales[0]->ClassOf(id);
  std::vector<std::vector<index::Label>> again(scales);
  SHAPEDB_RETURN_IF_ERROR(shards_->Agree(engine::ParallelForStatus(0, scales, [&](std::size_t k) -> Status {
    SHAPEDB_ASSIGN_OR_RETURN(again[k], ms->scales[k]->BeginRemove(id, &(*changes)[k]));
    return Status::OK();
  })));
  // The lists the removal left short, searched again over every shard.
  std::vector<std::vector<std::vector<index::MeshNeighbor>>> lists(scales);
  if (shards_->single()) {
    SHAPEDB_RETURN_IF_ERROR(engine::ParallelForStatus(0, scales, [&](std::size_t k) {
      const index::RListMaintainer& m = *ms->scales[k];
      const index::RListMaintainer::SearchAgain asked = m.SearchAgainOf(again[k]);
      lists[k] = m.NearestHere(asked.rows, asked.exclude, m.capacity());
      return Status::OK();
    }));
  } else {
    SHAPEDB_ASSIGN_OR_RETURN(lists, SearchAgainEverywhere(*shards_, ms->scales, again));
  }
  const Status finished = engine::ParallelForStatus(0, scales, [&](std::size_t k) {
    return ms->scales[k]->FinishRemove(again[k], lists[k], class_id, &(*changes)[k]);
  });
  stats->maintain_seconds += time.Seconds();
  return shards_->Agree(finished);
}

Status MaintainedDistinction::Insert(const std::vector<PreparedMesh>& meshes, const PcaSet& bases,
                                     storage::Store::Batch* batch, WriteStats* stats) {
  MaintainedState* ms = state_.get();
  const std::size_t scales = config_->options.scales.size();
  std::vector<index::RListChanges> touched(scales);
  for (const PreparedMesh& p : meshes) {
    // Its distinction class (DistinctionClassOf): its own, or when unsupervised the pseudo-class
    // of its GHSD, which the shard that described it tells the others. A new mesh has no
    // predicted class: a build predicts them.
    std::string distinction_class = p.info.class_name;
    if (ms->state.unsupervised()) {
      if (p.held) {
        distinction_class = DistinctionClassOf(ms->state, p.info, p.global.ghsd.data(), p.global.ghsd.size());
      }
      if (!shards_->single()) distinction_class = shards_->Broadcast(distinction_class, shards_->OwnerOf(p.info.id));
    }
    const bool classified = !distinction_class.empty();
    const bool listed = InLists(ms->state, distinction_class);
    const int class_id = classified ? ms->ClassId(distinction_class) : -1;
    std::vector<std::vector<float>> rows(scales);
    Status described = Status::OK();
    if (p.held) {
      MaintainedState::MeshCache& c = ms->meshes[p.info.id];
      c.positions = p.description.positions;
      c.mean_distance = p.description.mean_distance;
      c.classified = classified;
      c.listed = listed;
      c.likelihood.resize(scales);
      c.predicted.resize(scales);
      for (std::size_t k = 0; k < scales && described.ok(); ++k) {
        // Exactly the compressed descriptors AddDescriptorRecords stores.
        const auto found = p.compressed.find({static_cast<int>(ms->descriptor()), static_cast<int>(k)});
        if (p.compressed_generation != bases.state.generation || found == p.compressed.end()) {
          described = Status::FailedPrecondition("maintained distinction needs complete PCA bases");
          break;
        }
        const DescriptorMatrix& compressed = found->second;
        rows[k] = Rows(compressed);
        PredictStored(ms->models[k], rows[k], static_cast<int>(compressed.cols()), &c.likelihood[k], &c.predicted[k]);
        touched[k].meshes.insert(p.info.id);
      }
    }
    SHAPEDB_RETURN_IF_ERROR(shards_->Agree(described));
    if (!listed) continue;
    std::vector<index::RListChanges> changes(scales);
    SHAPEDB_RETURN_IF_ERROR(AddToLists(p.info.id, class_id, std::move(rows), &changes, stats));
    for (std::size_t k = 0; k < scales; ++k) touched[k].Append(std::move(changes[k]));
  }
  const engine::Stopwatch time;
  Status written = Status::OK();
  for (std::size_t k = 0; k < scales && written.ok(); ++k) written = PutRecords(k, touched[k], batch, stats);
  stats->records_seconds += time.Seconds();
  return shards_->Agree(written);
}

Status MaintainedDistinction::Remove(const MeshInfo& info, storage::Store::Batch* batch, WriteStats* stats) {
  MaintainedState* ms = state_.get();
  const std::size_t scales = config_->options.scales.size();
  Status known = Status::OK();
  if (shards_->Owns(info.id)) {
    const auto found = ms->meshes.find(info.id);
    if (found == ms->meshes.end()) {
      known = Status::Internal("mesh " + std::to_string(info.id) + " is not in the maintained state");
    } else {
      ms->meshes.erase(found);  // its own records, lists included, are deleted by the caller
    }
  }
  SHAPEDB_RETURN_IF_ERROR(shards_->Agree(known));
  if (!InLists(ms->state, info.class_name)) return Status::OK();  // in no list
  std::vector<index::RListChanges> changes(scales);
  SHAPEDB_RETURN_IF_ERROR(RemoveFromLists(info.id, &changes, stats));
  const engine::Stopwatch time;
  Status written = Status::OK();
  for (std::size_t k = 0; k < scales && written.ok(); ++k) written = PutRecords(k, changes[k], batch, stats);
  stats->records_seconds += time.Seconds();
  return shards_->Agree(written);
}

Status MaintainedDistinction::SetClass(const MeshInfo& info, const std::string& class_name,
                                       storage::Store::Batch* batch, WriteStats* stats) {
  MaintainedState* ms = state_.get();
  // Unsupervised distinction is measured against pseudo-classes of shape, which a label does
  // not change: the labels count from the next build on (DistinctionInfo::unsupervised).
  if (ms->state.unsupervised()) return Status::OK();
  const std::size_t scales = config_->options.scales.size();
  const bool held = shards_->Owns(info.id);
  // In a state that lists every mesh, a mesh stays in the lists whatever its class: it leaves
  // them and comes back, so that every list it is in rescores (as a hit, a miss, or neither).
  // Its distinction class before and after: an unclassified mesh's is the class the build
  // predicted for it, if any (DistinctionClassOf), so that the state equals a recomputation.
  MeshInfo relabeled = info;
  relabeled.class_name = class_name;
  const std::string before = DistinctionClassOf(ms->state, info, nullptr, 0);
  const std::string after = DistinctionClassOf(ms->state, relabeled, nullptr, 0);
  const bool was = InLists(ms->state, before), now = InLists(ms->state, after);
  std::vector<std::vector<float>> rows(scales);
  Status read = Status::OK();
  if (held) {
    const auto found = ms->meshes.find(info.id);
    if (found == ms->meshes.end()) {
      read = Status::Internal("mesh " + std::to_string(info.id) + " is not in the maintained state");
    } else {
      found->second.classified = !after.empty();
      found->second.listed = now;
    }
    for (std::size_t k = 0; k < scales && read.ok() && now; ++k) {
      Result<storage::DescriptorBlock> b =
          store_->ReadDescriptor(nullptr, ms->kind(), static_cast<std::uint8_t>(k), info.id);
      if (!b.ok()) read = b.status();
      if (b.ok()) rows[k] = Rows(b->values);
    }
  }
  SHAPEDB_RETURN_IF_ERROR(shards_->Agree(read));
  std::vector<index::RListChanges> touched(scales);
  if (held) {
    for (auto& t : touched) t.meshes.insert(info.id);
  }
  if (was) {
    std::vector<index::RListChanges> removed(scales);
    SHAPEDB_RETURN_IF_ERROR(RemoveFromLists(info.id, &removed, stats));
    for (std::size_t k = 0; k < scales; ++k) touched[k].Append(std::move(removed[k]));
  }
  if (now) {
    std::vector<index::RListChanges> added(scales);
    SHAPEDB_RETURN_IF_ERROR(AddToLists(info.id, after.empty() ? -1 : ms->ClassId(after), std::move(rows),
                                       &added, stats));
    for (std::size_t k = 0; k < scales; ++k) touched[k].Append(std::move(added[k]));
  }
  // The mesh gone from the lists of others still names them as dependents only through
  // `removed`; meshes that disappeared from the maintainer are skipped.
  const engine::Stopwatch time;
  Status written = Status::OK();
  for (std::size_t k = 0; k < scales && written.ok(); ++k) written = PutRecords(k, touched[k], batch, stats);
  stats->records_seconds += time.Seconds();
  return shards_->Agree(written);
}

}  // namespace shapedb
