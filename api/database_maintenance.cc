// Maintained distinction (SPEC 3, dissertation chapter 6): a database built with
// BuildOptions::maintained keeps every classified descriptor's R-list in the store and in
// per-scale RListMaintainers, and every insert, remove and reclassification updates the lists,
// scores, RTD prefixes and feature selections it changes in the same atomic write. The
// in-memory state is rebuilt from the store at the first write after opening, and dropped
// whenever a write fails, so it never describes anything but a committed state.
#include <algorithm>
#include <chrono>
#include <cmath>

#include <tbb/parallel_for.h>

#include "api/database_impl.h"
#include "engine/distinction/rtd.h"
#include "engine/distinction/selection.h"

namespace shapedb {
namespace {

using Clock = std::chrono::steady_clock;
double Since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

// A row-major matrix as the flat #P by d rows the maintainers take.
std::vector<float> Rows(const DescriptorMatrix& m) { return std::vector<float>(m.data(), m.data() + m.size()); }

// Likelihood and predicted distinction of each row under a scale's stored model.
void Predict(const storage::LikelihoodModel& model, const std::vector<float>& rows, int dim,
             std::vector<float>* likelihood, std::vector<float>* predicted) {
  const Eigen::Index n = static_cast<Eigen::Index>(rows.size()) / dim;
  const engine::RowMatrixXf x = Eigen::Map<const engine::RowMatrixXf>(rows.data(), n, dim);
  const Eigen::VectorXd like = model.gaussian.LogLikelihood(x);
  likelihood->clear();
  predicted->clear();
  for (Eigen::Index r = 0; r < n; ++r) {
    likelihood->push_back(static_cast<float>(like[r]));
    predicted->push_back(static_cast<float>(model.Predict(like[r])));
  }
}

}  // namespace

storage::RListRecord MaintainedList(const index::RListMaintainer& m, index::Label label, std::uint64_t generation) {
  storage::RListRecord r;
  r.generation = generation;
  // Spare entries included: without them, the first removals after a reopen would search
  // again for every list they shorten below R (a cover-tree search each, minutes per removal
  // on the PSB set at R = 128).
  for (const index::MeshNeighbor& e : *m.List(label)) r.list.emplace_back(e.mesh, e.point);
  return r;
}

int MaintainedListLength(const index::RListMaintainer& m, const MaintainedState::MeshCache& c,
                         const storage::DistinctionState& state) {
  const std::size_t others = m.mesh_count() - (c.classified ? 1 : 0);
  return static_cast<int>(std::min<std::size_t>(others, static_cast<std::size_t>(state.truncation)));
}

int MaintainedRtdLength(const index::RListMaintainer& m, const MaintainedState::MeshCache& c,
                        const storage::DistinctionState& state) {
  // An unclassified mesh has no lists; its ranks are fixed so that its records never depend
  // on how many classified meshes there are.
  return c.classified ? std::max(1, MaintainedListLength(m, c, state)) : 1;
}

MeshScaleRecords MaintainedMeshRecords(const index::RListMaintainer& m, MeshId id, const MaintainedState::MeshCache& c,
                                       std::size_t scale, const storage::DistinctionState& state, int points,
                                       bool with_rtd) {
  MeshScaleRecords out;
  out.dist.generation = out.rtd.generation = out.features.generation = state.generation;
  out.dist.likelihood = c.likelihood[scale];
  out.dist.predicted = c.predicted[scale];
  const int length = MaintainedListLength(m, c, state);
  out.rtd_length = MaintainedRtdLength(m, c, state);
  if (with_rtd) out.rtd.ranks = engine::RtdRanks(out.rtd_length);
  std::vector<double> priority(static_cast<std::size_t>(points));
  for (int p = 0; p < points; ++p) {
    const index::Label l{id, static_cast<std::uint32_t>(p)};
    const float score = c.classified ? static_cast<float>(m.Score(l)) : std::nanf("");
    out.dist.scores.push_back(score);
    priority[static_cast<std::size_t>(p)] = c.classified ? score : c.predicted[scale][static_cast<std::size_t>(p)];
    if (!with_rtd || !c.classified || length == 0) continue;
    const std::vector<index::MeshNeighbor>& list = *m.List(l);
    for (int rank : out.rtd.ranks)
      out.rtd.distances.push_back(static_cast<float>(list[static_cast<std::size_t>(rank - 1)].distance));
  }
  out.features.min_length = state.min_length * c.mean_distance;
  out.features.by_prediction = !c.classified;
  out.features.indices =
      engine::SelectSpread(c.positions, priority, out.features.min_length, static_cast<int>(state.max_features));
  return out;
}

Result<MaintainedState*> DatabaseImpl::Maintained() {
  if (maintained_) return maintained_.get();
  SHAPEDB_ASSIGN_OR_RETURN(std::optional<storage::DistinctionState> state, ReadDistinctionState(nullptr));
  if (!state || !state->maintained || !state->complete) return nullptr;
  // Compressed descriptors of another PCA generation are not what the lists were built on.
  const std::shared_ptr<const PcaSet> bases = pca();
  if (!bases->state.complete || bases->state.generation != state->pca_generation) return nullptr;
  const auto start = Clock::now();
  const auto snap = store_->GetSnapshot();
  auto ms = std::make_unique<MaintainedState>();
  ms->state = *state;
  const std::size_t scales = config_.options.scales.size();
  const int points = config_.options.points;
  for (std::size_t k = 0; k < scales; ++k) {
    SHAPEDB_ASSIGN_OR_RETURN(
        std::optional<std::string> raw,
        store_->Get(snap.get(), storage::Family::kModels, storage::LikelihoodKey(static_cast<std::uint8_t>(k))));
    if (!raw)
      return Status::Corruption("maintained distinction has no likelihood model at scale index " + std::to_string(k));
    SHAPEDB_ASSIGN_OR_RETURN(storage::LikelihoodModel model, storage::DecodeLikelihood(*raw));
    ms->models.push_back(std::move(model));
  }
  std::vector<MeshInfo> meshes;
  SHAPEDB_RETURN_IF_ERROR(store_->ForEachMesh(snap.get(), [&](const MeshInfo& m) {
    meshes.push_back(m);
    return Status::OK();
  }));
  for (const MeshInfo& m : meshes) {
    MaintainedState::MeshCache& c = ms->meshes[m.id];
    SHAPEDB_ASSIGN_OR_RETURN(storage::SampleRecord s, store_->ReadSamples(snap.get(), m.id));
    c.positions = std::move(s.positions);
    c.mean_distance = s.mean_distance;
    c.classified = !m.class_name.empty();
    if (c.classified) ms->ClassId(m.class_name);
    for (std::size_t k = 0; k < scales; ++k) {
      SHAPEDB_ASSIGN_OR_RETURN(std::optional<std::string> raw,
                               store_->Get(snap.get(), storage::Family::kDistinction,
                                           storage::ScaleMeshKey(static_cast<std::uint8_t>(k), m.id)));
      if (!raw) return Status::Corruption("maintained distinction of mesh " + std::to_string(m.id) + " is missing");
      SHAPEDB_ASSIGN_OR_RETURN(storage::DistinctionRecord d, storage::DecodeDistinction(*raw));
      c.likelihood.push_back(std::move(d.likelihood));
      c.predicted.push_back(std::move(d.predicted));
    }
  }
  engine::DistinctionMetric metric = engine::DistinctionMetric::kDcg;
  SHAPEDB_ASSIGN_OR_RETURN(metric, engine::ParseMetric(state->metric));
  // Bulk meshes in id order, as LoadAll expects the lists; the same at every scale.
  std::vector<std::pair<MeshId, int>> classified;  // mesh, class id
  std::map<MeshId, std::size_t> ordinal;           // classified mesh -> its place in bulk
  for (const MeshInfo& m : meshes) {
    if (m.class_name.empty()) continue;
    ordinal[m.id] = classified.size();
    classified.emplace_back(m.id, ms->ClassId(m.class_name));
  }
  // The scales are independent (their own descriptors, lists and cover tree): loaded in
  // parallel.
  std::vector<std::unique_ptr<index::RListMaintainer>> loaded(scales);
  std::vector<Status> failures(scales);
  tbb::parallel_for(std::size_t{0}, scales, [&](std::size_t k) {
    failures[k] = [&]() -> Status {
      const auto scale = static_cast<std::uint8_t>(k);
      std::vector<index::RListMaintainer::BulkMesh> bulk;
      int dim = 0;
      for (const auto& [id, class_id] : classified) {
        SHAPEDB_ASSIGN_OR_RETURN(storage::DescriptorBlock b, store_->ReadDescriptor(snap.get(), ms->kind(), scale, id));
        dim = static_cast<int>(b.values.cols());
        bulk.push_back({id, class_id, Rows(b.values)});
      }
      // The scale's lists by one scan in key order (mesh, then point): point reads would each
      // fold the list's pending edits separately.
      std::vector<std::vector<index::RListMaintainer::StoredEntry>> lists(bulk.size() *
                                                                          static_cast<std::size_t>(points));
      std::vector<char> found(lists.size(), 0);
      SHAPEDB_RETURN_IF_ERROR(store_->ForEachRawWithPrefix(
          snap.get(), storage::Family::kReverse, std::string(1, static_cast<char>(scale)),
          [&](std::string_view key, std::string_view value) -> Status {
            std::uint8_t s = 0;
            std::uint64_t id = 0;
            std::uint32_t p = 0;
            const auto at = storage::ParseScaleMeshPointKey(key, &s, &id, &p) ? ordinal.find(id) : ordinal.end();
            if (at == ordinal.end() || p >= static_cast<std::uint32_t>(points))
              return Status::OK();  // not a list LoadAll takes
            Result<storage::RListRecord> r = storage::DecodeRList(value);
            if (!r.ok())
              return r.status().WithContext("R-list of mesh " + std::to_string(id) + " point " + std::to_string(p));
            const std::size_t i = at->second * static_cast<std::size_t>(points) + p;
            lists[i] = std::move(r->list);
            found[i] = 1;
            return Status::OK();
          }));
      for (std::size_t i = 0; i < found.size(); ++i) {
        if (!found[i]) {
          return Status::Corruption("R-list of mesh " +
                                    std::to_string(bulk[i / static_cast<std::size_t>(points)].mesh) + " point " +
                                    std::to_string(i % static_cast<std::size_t>(points)) + " is missing");
        }
      }
      index::RListOptions ro;
      ro.r = static_cast<int>(state->truncation);
      ro.metric = metric;
      auto m = std::make_unique<index::RListMaintainer>(std::max(dim, 1), ro);
      SHAPEDB_RETURN_IF_ERROR(m->LoadAll(std::move(bulk), lists).WithContext("scale index " + std::to_string(k)));
      loaded[k] = std::move(m);
      return Status::OK();
    }();
  });
  for (const Status& s : failures) SHAPEDB_RETURN_IF_ERROR(s);
  for (auto& m : loaded) ms->scales.push_back(std::move(m));
  maintained_ = std::move(ms);
  maintained_load_seconds_ = Since(start);
  return maintained_.get();
}

Status DatabaseImpl::PutMaintainedRecords(storage::Store::Batch* batch, MaintainedState* ms, std::size_t scale,
                                          const index::RListChanges& changes) {
  const auto k = static_cast<std::uint8_t>(scale);
  const int points = config_.options.points;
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
  struct Encoded {
    std::optional<std::string> dist, rtd, features;  // nullopt: unchanged
    struct List {
      std::string key, value;
      enum { kPut, kMerge, kDelete } op;
    };
    std::vector<List> lists;
    Status status;
  };
  std::vector<Encoded> encoded(ids.size());
  // Whether a record differs from the stored one (by the mesh's cached encodings when known,
  // else read back); out receives it when it does, and the cache what is stored after the write.
  const auto changed = [&](storage::Family family, const std::string& key, std::string value,
                           std::optional<std::string>* cached, std::optional<std::string>* out) -> Status {
    if (!*cached) {
      SHAPEDB_ASSIGN_OR_RETURN(std::optional<std::string> old, store_->Get(nullptr, family, key));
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
  tbb::parallel_for(std::size_t{0}, ids.size(), [&](std::size_t i) {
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
    const auto refresh = [&](std::uint32_t p) {
      const std::vector<index::MeshNeighbor>& list = *m.List({id, p});
      for (std::size_t j = 0; j < width; ++j) {
        rows[p * width + j] = static_cast<float>(list[static_cast<std::size_t>(r.rtd.ranks[j] - 1)].distance);
      }
    };
    if (c.classified && MaintainedListLength(m, c, ms->state) > 0) {
      if (cached[1] && c.rtd_length[scale] == r.rtd_length && rows.size() == static_cast<std::size_t>(points) * width) {
        for (auto it = changes.prefixes.lower_bound(index::Label{id, 0});
             it != changes.prefixes.end() && it->mesh == id; ++it) {
          if (it->point < static_cast<std::uint32_t>(points)) refresh(it->point);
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
    const std::string key = storage::ScaleMeshKey(k, id);
    e.status = changed(storage::Family::kDistinction, key, storage::EncodeDistinction(r.dist), &cached[0], &e.dist);
    if (e.status.ok()) e.status = changed(storage::Family::kRtd, key, storage::EncodeRtd(r.rtd), &cached[1], &e.rtd);
    if (e.status.ok())
      e.status = changed(storage::Family::kFeatures, key, storage::EncodeFeatures(r.features), &cached[2], &e.features);
    for (int p = 0; p < points; ++p) {
      const index::Label l{id, static_cast<std::uint32_t>(p)};
      std::string list_key = storage::ScaleMeshPointKey(k, id, l.point);
      if (!c.classified) {
        e.lists.push_back({std::move(list_key), std::string(), Encoded::List::kDelete});
        continue;
      }
      if (!changes.lists.contains(l)) continue;
      using Splice = index::RListChanges::Splice;
      const auto first = std::lower_bound(splices.begin(), splices.end(), l,
                                          [](const Splice* a, const index::Label& b) { return a->label < b; });
      const auto last = std::upper_bound(first, splices.end(), l,
                                         [](const index::Label& a, const Splice* b) { return a < b->label; });
      if (changes.replaced.contains(l) || first == last) {
        e.lists.push_back({std::move(list_key),
                           storage::EncodeRList(MaintainedList(*ms->scales[scale], l, ms->state.generation)),
                           Encoded::List::kPut});
        continue;
      }
      for (auto it = first; it != last; ++it) {
        const index::RListChanges::Splice& sp = **it;
        storage::RListEdit edit;
        edit.generation = ms->state.generation;
        edit.position = sp.position;
        edit.erase = sp.erase;
        if (sp.inserted) edit.inserted.emplace_back(sp.inserted->mesh, sp.inserted->point);
        edit.length = sp.length;
        e.lists.push_back({list_key, storage::EncodeRListEdit(edit), Encoded::List::kMerge});
      }
    }
  });
  for (std::size_t i = 0; i < ids.size(); ++i) {
    Encoded& e = encoded[i];
    SHAPEDB_RETURN_IF_ERROR(e.status);
    const std::string key = storage::ScaleMeshKey(k, ids[i]);
    for (auto [family, value] :
         {std::pair{storage::Family::kDistinction, &e.dist}, std::pair{storage::Family::kRtd, &e.rtd},
          std::pair{storage::Family::kFeatures, &e.features}}) {
      if (!*value) continue;
      batch->Put(family, key, **value);
      ++last_write_.records_written;
    }
    std::string last_key;
    for (const Encoded::List& l : e.lists) {
      switch (l.op) {
        case Encoded::List::kDelete: batch->Delete(storage::Family::kReverse, l.key); continue;
        case Encoded::List::kPut: batch->Put(storage::Family::kReverse, l.key, l.value); break;
        case Encoded::List::kMerge: batch->Merge(storage::Family::kReverse, l.key, l.value); break;
      }
      if (l.key != last_key) ++last_write_.lists_changed;  // a list, not an edit
      last_key = l.key;
    }
  }
  return Status::OK();
}

Status DatabaseImpl::MaintainInsert(storage::Store::Batch* batch, MaintainedState* ms,
                                    const std::vector<PreparedMesh>& meshes) {
  const std::size_t scales = config_.options.scales.size();
  const std::shared_ptr<const PcaSet> bases = pca();
  std::vector<index::RListChanges> touched(scales);
  const auto run = [&]() -> Status {
    for (const PreparedMesh& p : meshes) {
      MaintainedState::MeshCache& c = ms->meshes[p.info.id];
      c.positions = p.description.positions;
      c.mean_distance = p.description.mean_distance;
      c.classified = !p.info.class_name.empty();
      c.likelihood.resize(scales);
      c.predicted.resize(scales);
      const int class_id = c.classified ? ms->ClassId(p.info.class_name) : -1;
      std::vector<std::vector<float>> rows(scales);
      for (std::size_t k = 0; k < scales; ++k) {
        // Exactly the compressed descriptors AddDescriptorRecords stores.
        const auto found = p.compressed.find({static_cast<int>(ms->descriptor()), static_cast<int>(k)});
        if (p.compressed_generation != bases->state.generation || found == p.compressed.end()) {
          return Status::FailedPrecondition("maintained distinction needs complete PCA bases");
        }
        const DescriptorMatrix& compressed = found->second;
        rows[k] = Rows(compressed);
        Predict(ms->models[k], rows[k], static_cast<int>(compressed.cols()), &c.likelihood[k], &c.predicted[k]);
        touched[k].meshes.insert(p.info.id);
      }
      if (!c.classified) continue;
      // The scales are independent: maintain them in parallel.
      std::vector<index::RListChanges> changes(scales);
      std::vector<Status> status(scales);
      const auto t0 = Clock::now();
      tbb::parallel_for(std::size_t{0}, scales, [&](std::size_t k) {
        status[k] = ms->scales[k]->Insert(p.info.id, class_id, rows[k], &changes[k]);
      });
      last_write_.maintain_seconds += Since(t0);
      for (std::size_t k = 0; k < scales; ++k) {
        SHAPEDB_RETURN_IF_ERROR(status[k]);
        touched[k].Append(std::move(changes[k]));
      }
    }
    const auto t0 = Clock::now();
    for (std::size_t k = 0; k < scales; ++k) SHAPEDB_RETURN_IF_ERROR(PutMaintainedRecords(batch, ms, k, touched[k]));
    last_write_.records_seconds += Since(t0);
    return Status::OK();
  };
  Status s = run();
  if (!s.ok()) maintained_.reset();
  return s;
}

Status DatabaseImpl::MaintainRemove(storage::Store::Batch* batch, MaintainedState* ms, const MeshInfo& info) {
  const std::size_t scales = config_.options.scales.size();
  const auto run = [&]() -> Status {
    const auto found = ms->meshes.find(info.id);
    if (found == ms->meshes.end())
      return Status::Internal("mesh " + std::to_string(info.id) + " is not in the maintained state");
    const bool classified = found->second.classified;
    ms->meshes.erase(found);  // its own records, lists included, go with DeleteDistinctionRecords
    if (!classified) return Status::OK();
    std::vector<index::RListChanges> changes(scales);
    std::vector<Status> status(scales);
    auto t0 = Clock::now();
    tbb::parallel_for(std::size_t{0}, scales,
                      [&](std::size_t k) { status[k] = ms->scales[k]->Remove(info.id, &changes[k]); });
    last_write_.maintain_seconds += Since(t0);
    t0 = Clock::now();
    for (std::size_t k = 0; k < scales; ++k) {
      SHAPEDB_RETURN_IF_ERROR(status[k]);
      SHAPEDB_RETURN_IF_ERROR(PutMaintainedRecords(batch, ms, k, changes[k]));
    }
    last_write_.records_seconds += Since(t0);
    return Status::OK();
  };
  Status s = run();
  if (!s.ok()) maintained_.reset();
  return s;
}

Status DatabaseImpl::MaintainSetClass(storage::Store::Batch* batch, MaintainedState* ms, const MeshInfo& info,
                                      const std::string& cls) {
  const std::size_t scales = config_.options.scales.size();
  const auto run = [&]() -> Status {
    const auto found = ms->meshes.find(info.id);
    if (found == ms->meshes.end())
      return Status::Internal("mesh " + std::to_string(info.id) + " is not in the maintained state");
    MaintainedState::MeshCache& c = found->second;
    const bool was = c.classified;
    c.classified = !cls.empty();
    for (std::size_t k = 0; k < scales; ++k) {
      index::RListChanges touched;
      touched.meshes.insert(info.id);
      if (was) {
        index::RListChanges removed;
        SHAPEDB_RETURN_IF_ERROR(ms->scales[k]->Remove(info.id, &removed));
        touched.Append(std::move(removed));
      }
      if (c.classified) {
        index::RListChanges added;
        SHAPEDB_ASSIGN_OR_RETURN(storage::DescriptorBlock b,
                                 store_->ReadDescriptor(nullptr, ms->kind(), static_cast<std::uint8_t>(k), info.id));
        SHAPEDB_RETURN_IF_ERROR(ms->scales[k]->Insert(info.id, ms->ClassId(cls), Rows(b.values), &added));
        touched.Append(std::move(added));
      }
      // The mesh gone from the lists of others still names them as dependents only
      // through `removed`; meshes that disappeared from the maintainer are skipped.
      SHAPEDB_RETURN_IF_ERROR(PutMaintainedRecords(batch, ms, k, touched));
    }
    return Status::OK();
  };
  Status s = run();
  if (!s.ok()) maintained_.reset();
  return s;
}

Status DatabaseImpl::WriteMaintained(const storage::Store::Batch& batch, bool sync, MaintainedState* ms) {
  const auto t0 = Clock::now();
  Status s = store_->Write(batch, sync);
  last_write_.commit_seconds = Since(t0);
  last_write_.batch_bytes = batch.size_bytes();
  if (!s.ok() && ms != nullptr) maintained_.reset();
  return s;
}

Status DatabaseImpl::CheckDeep(CheckReport* report) const {
  CheckReport local;
  CheckReport& r = report ? *report : local;
  Status s = Check(&r);
  if (!s.ok() && !s.IsCorruption()) return s;
  const auto snap = store_->GetSnapshot();
  SHAPEDB_ASSIGN_OR_RETURN(std::optional<storage::DistinctionState> state, ReadDistinctionState(snap.get()));
  if (state && state->complete) {
    const std::size_t scales = config_.options.scales.size();
    std::vector<storage::LikelihoodModel> models;
    bool have_models = true;
    for (std::size_t k = 0; k < scales && have_models; ++k) {
      SHAPEDB_ASSIGN_OR_RETURN(
          std::optional<std::string> raw,
          store_->Get(snap.get(), storage::Family::kModels, storage::LikelihoodKey(static_cast<std::uint8_t>(k))));
      Result<storage::LikelihoodModel> m =
          raw ? storage::DecodeLikelihood(*raw) : Result<storage::LikelihoodModel>(Status::NotFound(""));
      have_models = m.ok();
      if (m.ok()) models.push_back(std::move(m).value());
    }
    if (!have_models) {
      r.problems.push_back("deep: likelihood models are missing or damaged; distinction cannot be recomputed");
    } else {
      SHAPEDB_ASSIGN_OR_RETURN(ComputedDistinction c, ComputeDistinction(snap.get(), *state, &models, nullptr));
      if (c.dist.empty()) c.meshes.clear();  // fewer than two classified meshes: nothing to compare
      const auto compare = [&](storage::Family family, const std::string& key, const std::string& want,
                               const std::string& what) -> Status {
        SHAPEDB_ASSIGN_OR_RETURN(std::optional<std::string> got, store_->Get(snap.get(), family, key));
        if (!got) {
          r.problems.push_back("deep: " + what + " is missing");
        } else if (*got != want) {
          r.problems.push_back("deep: " + what + " differs from a computation from scratch");
        }
        return Status::OK();
      };
      std::size_t want_lists = 0, stored_lists = 0;
      for (const auto& per_scale : c.lists) {
        for (const auto& per_mesh : per_scale) want_lists += per_mesh.size();
      }
      SHAPEDB_RETURN_IF_ERROR(
          store_->ForEachRaw(snap.get(), storage::Family::kReverse, [&](std::string_view, std::string_view) {
            ++stored_lists;
            return Status::OK();
          }));
      if (want_lists != stored_lists) {
        r.problems.push_back("deep: " + std::to_string(stored_lists) + " R-lists stored, " +
                             std::to_string(want_lists) + " expected");
      }
      for (std::size_t k = 0; k < scales; ++k) {
        for (std::size_t i = 0; i < c.meshes.size(); ++i) {
          const MeshId id = c.meshes[i].id;
          const std::string where = " of mesh " + std::to_string(id) + " at scale index " + std::to_string(k);
          const std::string key = storage::ScaleMeshKey(static_cast<std::uint8_t>(k), id);
          SHAPEDB_RETURN_IF_ERROR(compare(storage::Family::kDistinction, key, storage::EncodeDistinction(c.dist[k][i]),
                                          "distinction" + where));
          SHAPEDB_RETURN_IF_ERROR(compare(storage::Family::kRtd, key, storage::EncodeRtd(c.rtds[k][i]), "RTD" + where));
          SHAPEDB_RETURN_IF_ERROR(compare(storage::Family::kFeatures, key, storage::EncodeFeatures(c.features[k][i]),
                                          "feature selection" + where));
          if (!state->maintained) continue;
          // A stored list holds the exact first L meshes for some min(R, n) <= L <= R + spare
          // (spare entries spare most removals a search): it must be a prefix of the
          // from-scratch list, which holds R + spare.
          const std::size_t others = static_cast<std::size_t>(c.state.classified_meshes) - 1;
          const std::size_t at_least = std::min<std::size_t>(state->truncation, others);
          for (std::size_t p = 0; p < c.lists[k][i].size(); ++p) {
            const std::string what = "R-list of point " + std::to_string(p) + where;
            SHAPEDB_ASSIGN_OR_RETURN(std::optional<std::string> raw,
                                     store_->Get(snap.get(), storage::Family::kReverse,
                                                 storage::ScaleMeshPointKey(static_cast<std::uint8_t>(k), id,
                                                                            static_cast<std::uint32_t>(p))));
            if (!raw) {
              r.problems.push_back("deep: " + what + " is missing");
              continue;
            }
            Result<storage::RListRecord> got = storage::DecodeRList(*raw);
            const auto& want = c.lists[k][i][p].list;
            if (!got.ok() || got->list.size() < at_least || got->list.size() > want.size() ||
                !std::equal(got->list.begin(), got->list.end(), want.begin()) ||
                got->generation != c.lists[k][i][p].generation) {
              r.problems.push_back("deep: " + what + " differs from a computation from scratch");
            }
          }
        }
      }
    }
  }
  if (r.problems.empty()) return Status::OK();
  return Status::Corruption(std::to_string(r.problems.size()) + " problem(s) found, first: " + r.problems.front());
}

}  // namespace shapedb
