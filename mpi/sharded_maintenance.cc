#include "mpi/sharded_maintenance.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <mutex>
#include <set>

#include "api/maintained_distinction.h"
#include "engine/common/stopwatch.h"
#include "index/exact_lists.h"
#include "mpi/shard_lists.h"
#include "mpi/shard_peer.h"
#include "mpi/sharded_build.h"
#include "mpi/sharded_commit.h"
#include "storage/distinction_codec.h"

namespace shapedb::mpi {
namespace {

// A mesh from a file's bytes, as ReadMeshFile reads the file `path` names (its format by its
// extension): read from a temporary file of this rank's.
Result<ImportedMesh> ReadMeshBytes(const std::string& bytes, const std::string& path, const ReadMeshOptions& options) {
  const ScopedTempFile temp(bytes, std::filesystem::path(path).extension().string());
  SHAPEDB_RETURN_IF_ERROR(temp.status());
  Result<ImportedMesh> mesh = ReadMeshFile(temp.path(), options);
  if (!mesh.ok()) return mesh.status().WithContext(path);
  return mesh;
}

using index::Label;
using index::MeshNeighbor;

// One scale of the loaded state: this shard's lists and its classified meshes' descriptors.
struct ScaleState {
  std::unique_ptr<ShardLists> lists;
  std::map<MeshId, std::vector<float>> rows;  // #P by dim, row-major
  int dim = 0;
};

// What a sharded write works on, loaded at its start.
struct State {
  storage::DistinctionState state;
  std::vector<storage::LikelihoodModel> models;
  engine::DistinctionMetric metric = engine::DistinctionMetric::kDcg;
  int r = 0;
  std::size_t capacity = 0;
  int points = 0;
  storage::DescriptorKind kind = storage::DescriptorKind::kPcaHsd;
  GlobalClasses classes;
  std::vector<ScaleState> scales;
  std::map<MeshId, MaintainedState::MeshCache> caches;  // this shard's meshes
  std::set<std::string> class_names;                    // the hierarchy's classes
};

// The nearest descriptor of a mesh (#P by d rows) to x, the lower point on ties.
MeshNeighbor Nearest(const float* x, MeshId mesh, const std::vector<float>& rows, int d) {
  MeshNeighbor best{std::numeric_limits<double>::infinity(), mesh, 0};
  const std::size_t n = rows.size() / static_cast<std::size_t>(d);
  for (std::size_t p = 0; p < n; ++p) {
    const double dist = index::Distance(x, &rows[p * static_cast<std::size_t>(d)], d);
    if (dist < best.distance) best = {dist, mesh, static_cast<std::uint32_t>(p)};
  }
  return best;
}

// ListsOverAllShards with this rank's block of one scale.
Result<std::vector<std::vector<MeshNeighbor>>> ListsOverAllShards(const Comm& comm, const ScaleState& scale,
                                                                  const std::vector<float>& queries,
                                                                  const std::vector<MeshId>& exclude,
                                                                  std::size_t capacity) {
  std::vector<MeshId> ids;
  std::vector<float> flat;
  for (const auto& [id, rows] : scale.rows) {
    ids.push_back(id);
    flat.insert(flat.end(), rows.begin(), rows.end());
  }
  return mpi::ListsOverAllShards(comm, ids, flat, queries, exclude, scale.dim, capacity);
}

// Loads the state of a maintained sharded database (requires the shard's writer lock).
Status LoadState(const Comm& comm, DatabaseImpl* shard, State* st) {
  storage::Store* store = ShardPeer::store(*shard);
  const storage::DescriptorConfig& config = ShardPeer::config(*shard);
  const std::size_t scales = config.options.scales.size();
  st->points = config.options.points;
  Status s = [&]() -> Status {
    SHAPEDB_ASSIGN_OR_RETURN(std::optional<storage::DistinctionState> state, store->ReadDistinctionState(nullptr));
    if (!state || !state->maintained || !state->complete) {
      return Status::FailedPrecondition("the shards hold no complete maintained distinction: run build first");
    }
    st->state = *state;
    SHAPEDB_ASSIGN_OR_RETURN(std::optional<std::vector<storage::LikelihoodModel>> models,
                             store->ReadLikelihoodModels(nullptr, scales));
    if (!models) return Status::Corruption("a likelihood model is missing");
    st->models = std::move(*models);
    SHAPEDB_ASSIGN_OR_RETURN(st->metric, engine::ParseMetric(st->state.metric));
    st->r = static_cast<int>(st->state.truncation);
    index::RListOptions ro;
    ro.r = st->r;
    st->capacity = index::RListCapacity(ro);
    st->kind = storage::PcaKind(static_cast<DescriptorType>(st->state.descriptor_type));
    SHAPEDB_RETURN_IF_ERROR(store->ForEachClass(nullptr, [&](const storage::ClassRecord& c) {
      st->class_names.insert(c.name);
      return Status::OK();
    }));
    return store->ForEachMesh(nullptr, [&](const MeshInfo& m) {
      MaintainedState::MeshCache& c = st->caches[m.id];
      SHAPEDB_ASSIGN_OR_RETURN(storage::SampleRecord samples, store->ReadSamples(nullptr, m.id));
      c.positions = std::move(samples.positions);
      c.mean_distance = samples.mean_distance;
      c.classified = !m.class_name.empty();
      for (std::size_t k = 0; k < scales; ++k) {
        SHAPEDB_ASSIGN_OR_RETURN(std::optional<storage::DistinctionRecord> d,
                                 store->ReadDistinction(nullptr, static_cast<std::uint8_t>(k), m.id));
        if (!d) return Status::Corruption("the distinction of mesh " + std::to_string(m.id) + " is missing");
        c.likelihood.push_back(std::move(d->likelihood));
        c.predicted.push_back(std::move(d->predicted));
      }
      return Status::OK();
    });
  }();
  SHAPEDB_RETURN_IF_ERROR(comm.Agree(s));
  // Every shard's classified meshes, in id order.
  {
    std::vector<MeshInfo> own;
    std::vector<std::pair<MeshId, std::string>> all;
    SHAPEDB_RETURN_IF_ERROR(GatherMeshes(comm, *shard, &own, &all));
    for (const auto& [id, name] : all) {
      if (!name.empty()) st->classes.Add(id, name);
    }
  }
  st->scales.resize(scales);
  for (std::size_t k = 0; k < scales; ++k) {
    ScaleState& sc = st->scales[k];
    sc.lists = std::make_unique<ShardLists>(&st->classes, st->r, st->metric);
    const auto scale = static_cast<std::uint8_t>(k);
    s = [&]() -> Status {
      for (const auto& [id, c] : st->caches) {
        if (!c.classified) continue;
        SHAPEDB_ASSIGN_OR_RETURN(storage::DescriptorBlock b, store->ReadDescriptor(nullptr, st->kind, scale, id));
        sc.dim = static_cast<int>(b.values.cols());
        sc.rows[id] = std::vector<float>(b.values.data(), b.values.data() + b.values.size());
      }
      return store->ForEachRList(nullptr, scale, [&](MeshId id, std::uint32_t p, storage::RListRecord&& r) {
        if (!sc.rows.contains(id) || p >= static_cast<std::uint32_t>(st->points)) return Status::OK();
        std::vector<MeshNeighbor> list;
        for (const auto& [mesh, point] : r.list) list.push_back({std::nan(""), mesh, point});
        sc.lists->Set({id, p}, std::move(list));
        return Status::OK();
      });
    }();
    SHAPEDB_RETURN_IF_ERROR(comm.Agree(s));
    {
      ByteWriter w;
      w.Put<int>(sc.dim);
      for (const std::string& part : comm.AllGather(w.Take())) {
        ByteReader r(part);
        int d = 0;
        SHAPEDB_RETURN_IF_ERROR(r.Get(&d));
        sc.dim = std::max(sc.dim, d);
      }
    }
    // The lists' distances, measured again as every shard's block passes (as a database
    // measures them again when it loads its lists).
    std::vector<MeshId> ids;
    std::vector<float> flat;
    for (const auto& [id, rows] : sc.rows) {
      ids.push_back(id);
      flat.insert(flat.end(), rows.begin(), rows.end());
    }
    std::string block = PackBlock(ids, flat);
    for (int step = 0; step < comm.size(); ++step) {
      std::vector<MeshId> block_ids;
      std::vector<std::vector<float>> block_rows;
      SHAPEDB_RETURN_IF_ERROR(comm.Agree(UnpackBlock(block, &block_ids, &block_rows)));
      std::map<MeshId, const std::vector<float>*> in_block;
      for (std::size_t i = 0; i < block_ids.size(); ++i) in_block[block_ids[i]] = &block_rows[i];
      for (auto& [label, list] : sc.lists->lists()) {
        const float* x = &sc.rows.at(label.mesh)[static_cast<std::size_t>(label.point) * static_cast<std::size_t>(sc.dim)];
        for (MeshNeighbor& e : list) {
          const auto it = in_block.find(e.mesh);
          if (it == in_block.end()) continue;
          const std::size_t at = static_cast<std::size_t>(e.point) * static_cast<std::size_t>(sc.dim);
          if (at + static_cast<std::size_t>(sc.dim) > it->second->size()) continue;  // reported below
          e.distance = index::Distance(x, &(*it->second)[at], sc.dim);
        }
      }
      if (step + 1 < comm.size()) block = comm.RingShift(block);
    }
    Status measured = Status::OK();
    for (const auto& [label, list] : sc.lists->lists()) {
      for (const MeshNeighbor& e : list) {
        if (std::isnan(e.distance)) {
          measured = Status::Corruption("the R-list of mesh " + std::to_string(label.mesh) + " point " +
                                        std::to_string(label.point) + " names descriptor (" + std::to_string(e.mesh) +
                                        ", " + std::to_string(e.point) + ") that no shard holds");
        }
      }
    }
    SHAPEDB_RETURN_IF_ERROR(comm.Agree(measured));
  }
  return Status::OK();
}

// Adds to batch the records of this shard's touched meshes that differ from the stored ones,
// and the changed lists whole.
Status PutRecords(const State& st, storage::Store* store, const std::vector<std::set<MeshId>>& touched,
                  const std::vector<std::set<Label>>& changed, storage::Store::Batch* batch,
                  ShardedWriteReport* report) {
  static constexpr storage::ScaleRecord kRecords[] = {storage::ScaleRecord::kDistinction, storage::ScaleRecord::kRtd,
                                                      storage::ScaleRecord::kFeatures};
  for (std::size_t k = 0; k < st.scales.size(); ++k) {
    const auto scale = static_cast<std::uint8_t>(k);
    for (MeshId id : touched[k]) {
      const auto c = st.caches.find(id);
      if (c == st.caches.end()) continue;  // removed
      const MeshScaleRecords r = MaintainedMeshRecords(*st.scales[k].lists, id, c->second, k, st.state, st.points);
      const std::string values[] = {storage::EncodeDistinction(r.dist), storage::EncodeRtd(r.rtd),
                                    storage::EncodeFeatures(r.features)};
      for (std::size_t j = 0; j < 3; ++j) {
        SHAPEDB_ASSIGN_OR_RETURN(std::optional<std::string> old, store->ReadScaleRecordBytes(nullptr, kRecords[j], scale, id));
        if (old && *old == values[j]) continue;
        batch->PutScaleRecordBytes(kRecords[j], scale, id, values[j]);
        ++report->records_written;
      }
    }
    for (const Label& l : changed[k]) {
      if (!st.caches.contains(l.mesh)) continue;  // removed: its records go with it
      if (st.scales[k].lists->Find(l) == nullptr) {
        batch->DeleteRList(scale, l.mesh, l.point);  // it left every class: no lists of its own
      } else {
        batch->PutRList(scale, l.mesh, l.point, MaintainedList(*st.scales[k].lists, l, st.state.generation));
      }
      ++report->lists_changed;
    }
  }
  return Status::OK();
}

// A sharded write's start, on every rank: the database must be built; the shard's writer lock,
// held while this object lives; every shard's lists and this shard's meshes loaded.
class LoadedWrite {
 public:
  Status Start(const Comm& comm, OpenShard* shard) {
    if (!shard->manifest.built) {
      return Status::FailedPrecondition("the sharded database is not built: import the collection, then build");
    }
    lock_ = std::unique_lock<std::mutex>(ShardPeer::writer(*shard->impl));
    return LoadState(comm, shard->impl, &state);
  }
  State state;

 private:
  std::unique_lock<std::mutex> lock_;
};

// What the meshes inserted since the last commit changed (per scale: the meshes whose records
// to write again, the lists changed) and this rank's prepared meshes.
struct Changes {
  explicit Changes(std::size_t scales) : touched(scales), changed(scales) {}
  std::vector<std::set<MeshId>> touched;
  std::vector<std::set<Label>> changed;
  std::vector<PreparedMesh> prepared;
};

// A classified mesh (`rows` per scale: its descriptors, #P by d; stored by `owner`) joins
// the lists of every shard, on every rank at once: the lists it enters, at its place, and its
// own lists over every shard's meshes (on the owner); its class grew, so every descriptor of
// the class is scored again. RListMaintainer::Insert's rules.
Status AddToLists(const Comm& comm, State* st, MeshId id, int owner, const std::string& class_name,
                  const std::vector<std::vector<float>>& rows, Changes* changes) {
  const std::size_t scales = st->scales.size();
  std::vector<std::set<MeshId>>& touched = changes->touched;
  std::vector<std::set<Label>>& changed = changes->changed;
  for (std::size_t k = 0; k < scales; ++k) {
    ScaleState& sc = st->scales[k];
    const int d = sc.dim;
    // The lists the new mesh enters, at its place.
    for (auto& [label, list] : sc.lists->lists()) {
      const float* x = &sc.rows.at(label.mesh)[static_cast<std::size_t>(label.point) * static_cast<std::size_t>(d)];
      const MeshNeighbor e = Nearest(x, id, rows[k], d);
      const bool enters = static_cast<int>(list.size()) < st->r ||
                          std::pair{e.distance, e.mesh} < std::pair{list.back().distance, list.back().mesh};
      if (!enters) continue;
      list.insert(std::upper_bound(list.begin(), list.end(), e), e);
      if (list.size() > st->capacity) list.resize(st->capacity);
      changed[k].insert(label);
      touched[k].insert(label.mesh);
    }
    // Its own lists, over the meshes of every shard (before it joins them).
    const std::size_t own_rows = rows[k].size() / static_cast<std::size_t>(d);
    std::vector<MeshId> exclude(own_rows, id);
    std::vector<std::vector<MeshNeighbor>> found;
    {
      std::vector<index::MeshRows> meshes;
      for (const auto& [mid, r] : sc.rows) meshes.push_back({mid, &r});
      found = index::ExactMeshListsOfRows(rows[k], exclude, meshes, d, st->capacity);
    }
    ByteWriter w;
    for (const auto& l : found) {
      w.Put<std::uint64_t>(l.size());
      for (const MeshNeighbor& n : l) {
        w.Put(n.distance);
        w.Put(n.mesh);
        w.Put(n.point);
      }
    }
    const std::vector<std::string> parts = comm.Gather(w.Take(), owner);
    Status merged = Status::OK();
    if (comm.rank() == owner) {
      std::vector<std::vector<MeshNeighbor>> lists(own_rows);
      for (const std::string& part : parts) {
        ByteReader r(part);
        for (std::size_t row = 0; row < own_rows && merged.ok(); ++row) {
          std::uint64_t n = 0;
          merged = r.Get(&n);
          for (std::uint64_t i = 0; i < n && merged.ok(); ++i) {
            MeshNeighbor e;
            merged = r.Get(&e.distance);
            if (merged.ok()) merged = r.Get(&e.mesh);
            if (merged.ok()) merged = r.Get(&e.point);
            lists[row].push_back(e);
          }
        }
      }
      for (std::size_t row = 0; row < own_rows; ++row) {
        std::sort(lists[row].begin(), lists[row].end());
        if (lists[row].size() > st->capacity) lists[row].resize(st->capacity);
        const Label l{id, static_cast<std::uint32_t>(row)};
        sc.lists->Set(l, std::move(lists[row]));
        changed[k].insert(l);
      }
      sc.rows[id] = rows[k];
    }
    SHAPEDB_RETURN_IF_ERROR(comm.Agree(merged));
  }
  st->classes.Add(id, class_name);
  // Its class grew: every descriptor of the class is scored again.
  const int c = st->classes.class_of.at(id);
  for (std::size_t k = 0; k < scales; ++k) {
    for (const auto& [mid, cls] : st->classes.class_of) {
      if (cls == c && st->caches.contains(mid)) touched[k].insert(mid);
    }
  }
  return Status::OK();
}

// A classified mesh leaves the lists of every shard, on every rank at once: its own lists
// and its entries in others', a list left shorter than R searched again over every shard;
// its class shrank, so every descriptor still in it is scored again.
// RListMaintainer::Remove's rules.
Status RemoveFromLists(const Comm& comm, State* st, MeshId id, Changes* changes) {
  const std::size_t scales = st->scales.size();
  std::vector<std::set<MeshId>>& touched = changes->touched;
  std::vector<std::set<Label>>& changed = changes->changed;
  const int c = st->classes.class_of.at(id);
  st->classes.Remove(id);
  const std::size_t others = st->classes.classified() - 1;  // for a list: every mesh but its own
  for (std::size_t k = 0; k < scales; ++k) {
    ScaleState& sc = st->scales[k];
    // Its own lists go (written as deletions while the mesh stays, unclassified).
    for (const auto& [label, list] : sc.lists->lists()) {
      if (label.mesh == id) changed[k].insert(label);
    }
    sc.lists->EraseMesh(id);
    sc.rows.erase(id);
    std::vector<Label> again;
    for (auto& [label, list] : sc.lists->lists()) {
      const auto it = std::find_if(list.begin(), list.end(), [&](const MeshNeighbor& e) { return e.mesh == id; });
      if (it == list.end()) continue;
      list.erase(it);
      changed[k].insert(label);
      touched[k].insert(label.mesh);
      // The spare entries are used up: search again, over every shard.
      if (static_cast<int>(list.size()) < st->r && list.size() < others) again.push_back(label);
    }
    if (comm.Sum(again.size()) == 0) continue;
    std::vector<float> queries;
    std::vector<MeshId> exclude;
    for (const Label& l : again) {
      const std::vector<float>& r = sc.rows.at(l.mesh);
      const std::size_t at = static_cast<std::size_t>(l.point) * static_cast<std::size_t>(sc.dim);
      queries.insert(queries.end(), r.begin() + static_cast<std::ptrdiff_t>(at),
                     r.begin() + static_cast<std::ptrdiff_t>(at + static_cast<std::size_t>(sc.dim)));
      exclude.push_back(l.mesh);
    }
    SHAPEDB_ASSIGN_OR_RETURN(std::vector<std::vector<MeshNeighbor>> lists,
                             ListsOverAllShards(comm, sc, queries, exclude, st->capacity));
    for (std::size_t i = 0; i < again.size(); ++i) sc.lists->Set(again[i], std::move(lists[i]));
  }
  // Its class shrank: every descriptor still in it is scored again.
  for (std::size_t k = 0; k < scales; ++k) {
    for (const auto& [mid, cls] : st->classes.class_of) {
      if (cls == c && st->caches.contains(mid)) touched[k].insert(mid);
    }
  }
  return Status::OK();
}

// Inserts one mesh under `id` into the loaded state, on every rank at once: the lists it
// enters and its own lists change in `st` and are noted in `changes`, the owner keeps its
// prepared records. A file that cannot be read or prepared (every rank agrees, before
// anything changes) comes back in *skipped, the state as it was.
Status InsertIntoState(const Comm& comm, DatabaseImpl* db, State* st, MeshId id, const ShardedInsertInput& input,
                       std::uint32_t shards, Changes* changes, Status* skipped) {
  *skipped = Status::OK();
  const std::string& path = input.path;
  const std::string& class_name = input.class_name;
  if (!class_name.empty() && !st->class_names.contains(class_name)) {
    *skipped = Status::NotFound("no class '" + class_name + "' (a sharded insert takes an existing class)");
    return Status::OK();
  }
  const int owner = static_cast<int>(OwnerOf(id, shards));
  const std::size_t scales = st->scales.size();
  // Rank 0 reads the file; the owner prepares the mesh; every rank gets its compressed
  // descriptors.
  Result<std::string> file = std::string();
  if (comm.rank() == 0) file = ReadWholeFile(path);
  if (Status read = comm.Agree(file.status()); !read.ok()) {
    *skipped = read;
    return Status::OK();
  }
  const std::string file_bytes = comm.Broadcast(*file, 0);
  std::vector<PreparedMesh>& prepared = changes->prepared;
  Result<std::string> sent = std::string();
  if (comm.rank() == owner) {
    sent = [&]() -> Result<std::string> {
      SHAPEDB_ASSIGN_OR_RETURN(ImportedMesh imported, ReadMeshBytes(file_bytes, path, ShardPeer::read_options(*db)));
      InsertOptions o;
      o.name = input.name.empty() ? std::filesystem::path(path).stem().string() : input.name;
      o.class_name = class_name;
      o.source_path = input.source_path.empty() ? AbsoluteSourcePath(path) : input.source_path;
      SHAPEDB_RETURN_IF_ERROR(ValidateName(o.name, "mesh name").WithContext(path));
      SHAPEDB_ASSIGN_OR_RETURN(PreparedMesh p,
                               ShardPeer::Prepare(*db, std::move(imported), o));
      p.assigned_id = id;
      ByteWriter w;
      for (std::size_t k = 0; k < scales; ++k) {
        const auto found = p.compressed.find({static_cast<int>(st->state.descriptor_type), static_cast<int>(k)});
        if (found == p.compressed.end()) return Status::FailedPrecondition("the shards' PCA bases are not complete");
        w.PutVector(std::vector<float>(found->second.data(), found->second.data() + found->second.size()));
      }
      prepared.push_back(std::move(p));
      return w.Take();
    }();
  }
  if (Status ready = comm.Agree(sent.status()); !ready.ok()) {
    *skipped = ready;
    return Status::OK();
  }
  const std::string bytes = comm.Broadcast(*sent, owner);
  std::vector<std::vector<float>> rows(scales);
  {
    ByteReader r(bytes);
    Status got = Status::OK();
    for (std::size_t k = 0; k < scales && got.ok(); ++k) got = r.GetVector(&rows[k]);
    SHAPEDB_RETURN_IF_ERROR(comm.Agree(got));
  }
  const bool classified = !class_name.empty();
  std::vector<std::set<MeshId>>& touched = changes->touched;
  if (classified) SHAPEDB_RETURN_IF_ERROR(AddToLists(comm, st, id, owner, class_name, rows, changes));
  if (comm.rank() == owner) {
    MaintainedState::MeshCache& c = st->caches[id];
    const PreparedMesh& p = prepared.back();
    c.positions = p.description.positions;
    c.mean_distance = p.description.mean_distance;
    c.classified = classified;
    for (std::size_t k = 0; k < scales; ++k) {
      const int d = st->scales[k].dim > 0 ? st->scales[k].dim : static_cast<int>(rows[k].size() / st->points);
      const auto n = static_cast<Eigen::Index>(rows[k].size() / static_cast<std::size_t>(d));
      const Eigen::VectorXd like = st->models[k].gaussian.LogLikelihood(
          Eigen::Map<const engine::RowMatrixXf>(rows[k].data(), n, d));
      c.likelihood.emplace_back();
      c.predicted.emplace_back();
      for (Eigen::Index i = 0; i < n; ++i) {
        c.likelihood.back().push_back(static_cast<float>(like[i]));
        c.predicted.back().push_back(static_cast<float>(st->models[k].Predict(like[i])));
      }
      touched[k].insert(id);
    }
  }
  return Status::OK();
}

// The records of the meshes inserted into the state since the last commit, committed on every
// shard at once with the manifest's next id `next_id`.
Status CommitInserted(const Comm& comm, const std::string& dir, OpenShard* shard, const State& st, Changes* changes,
                      MeshId next_id, ShardedWriteReport* report) {
  DatabaseImpl* db = shard->impl;
  storage::Store::Batch batch;
  Status staged = Status::OK();
  MeshId next = ShardPeer::next_id(*db);
  if (!changes->prepared.empty()) {
    std::vector<MeshId> ids;
    staged = ShardPeer::StageMeshes(*db, &changes->prepared, &batch, &next, &ids);
  }
  if (staged.ok()) staged = PutRecords(st, ShardPeer::store(*db), changes->touched, changes->changed, &batch, report);
  SHAPEDB_RETURN_IF_ERROR(comm.Agree(staged));
  ShardManifest m = shard->manifest;
  m.next_id = next_id;
  SHAPEDB_RETURN_IF_ERROR(CommitSharded(comm, dir, shard, batch, m));
  if (!changes->prepared.empty()) ShardPeer::set_next_id(*db, next);
  const std::size_t scales = st.scales.size();
  *changes = Changes(scales);
  return Status::OK();
}

}  // namespace

Status ShardedInsert(const Comm& comm, const std::string& dir, OpenShard* shard, const ShardedInsertInput& input,
                     ShardedWriteReport* report) {
  const engine::Stopwatch time;
  *report = ShardedWriteReport();
  DatabaseImpl* db = shard->impl;
  LoadedWrite write;
  SHAPEDB_RETURN_IF_ERROR(write.Start(comm, shard));
  State& st = write.state;
  report->load_seconds = time.Seconds();
  const MeshId id = shard->manifest.next_id;
  report->id = id;
  Changes changes(st.scales.size());
  Status skipped = Status::OK();
  SHAPEDB_RETURN_IF_ERROR(InsertIntoState(comm, db, &st, id, input, shard->manifest.shards, &changes, &skipped));
  SHAPEDB_RETURN_IF_ERROR(skipped);
  SHAPEDB_RETURN_IF_ERROR(CommitInserted(comm, dir, shard, st, &changes, id + 1, report));
  report->lists_changed = comm.Sum(report->lists_changed);
  report->records_written = comm.Sum(report->records_written);
  report->seconds = time.Seconds();
  return Status::OK();
}

Status ShardedInsertMany(const Comm& comm, const std::string& dir, OpenShard* shard,
                         const std::vector<std::pair<std::string, ShardedInsertInput>>& inputs, std::size_t group,
                         ShardedImportReport* report) {
  *report = ShardedImportReport();
  report->first_id = shard->manifest.next_id;
  report->next_id = shard->manifest.next_id;
  DatabaseImpl* db = shard->impl;
  LoadedWrite write;
  SHAPEDB_RETURN_IF_ERROR(write.Start(comm, shard));
  State& st = write.state;
  Changes changes(st.scales.size());
  ShardedWriteReport written;
  MeshId next = shard->manifest.next_id;
  std::size_t pending = 0;
  for (const auto& [key, input] : inputs) {
    Status skipped = Status::OK();
    SHAPEDB_RETURN_IF_ERROR(InsertIntoState(comm, db, &st, next, input, shard->manifest.shards, &changes, &skipped));
    if (!skipped.ok()) {
      report->failures.emplace_back(key, skipped.ToString());
      continue;
    }
    ++next;
    ++report->inserted;
    if (++pending == std::max<std::size_t>(group, 1)) {
      SHAPEDB_RETURN_IF_ERROR(CommitInserted(comm, dir, shard, st, &changes, next, &written));
      pending = 0;
    }
  }
  if (pending > 0) SHAPEDB_RETURN_IF_ERROR(CommitInserted(comm, dir, shard, st, &changes, next, &written));
  report->next_id = next;
  return Status::OK();
}

Status ShardedRemove(const Comm& comm, const std::string& dir, OpenShard* shard, MeshId id,
                     ShardedWriteReport* report) {
  const engine::Stopwatch time;
  *report = ShardedWriteReport();
  report->id = id;
  DatabaseImpl* db = shard->impl;
  LoadedWrite write;
  SHAPEDB_RETURN_IF_ERROR(write.Start(comm, shard));
  State& st = write.state;
  report->load_seconds = time.Seconds();
  const int owner = static_cast<int>(OwnerOf(id, shard->manifest.shards));
  storage::Store::Batch batch;
  Result<std::string> sent = std::string();
  if (comm.rank() == owner) {
    Result<MeshInfo> info = ShardPeer::StageRemove(*db, id, &batch);
    sent = info.ok() ? Result<std::string>(info->class_name) : Result<std::string>(info.status());
  }
  SHAPEDB_RETURN_IF_ERROR(comm.Agree(sent.status()));
  const std::string class_name = comm.Broadcast(*sent, owner);
  const std::size_t scales = st.scales.size();
  Changes changes(scales);
  st.caches.erase(id);
  if (!class_name.empty()) SHAPEDB_RETURN_IF_ERROR(RemoveFromLists(comm, &st, id, &changes));
  Status staged = PutRecords(st, ShardPeer::store(*db), changes.touched, changes.changed, &batch, report);
  SHAPEDB_RETURN_IF_ERROR(comm.Agree(staged));
  report->lists_changed = comm.Sum(report->lists_changed);
  report->records_written = comm.Sum(report->records_written);
  SHAPEDB_RETURN_IF_ERROR(CommitSharded(comm, dir, shard, batch, shard->manifest));
  report->seconds = time.Seconds();
  return Status::OK();
}

Status ShardedSetClass(const Comm& comm, const std::string& dir, OpenShard* shard, MeshId id,
                       const std::string& class_name, ShardedWriteReport* report) {
  const engine::Stopwatch time;
  *report = ShardedWriteReport();
  report->id = id;
  DatabaseImpl* db = shard->impl;
  LoadedWrite write;
  SHAPEDB_RETURN_IF_ERROR(write.Start(comm, shard));
  State& st = write.state;
  report->load_seconds = time.Seconds();
  if (!class_name.empty() && !st.class_names.contains(class_name)) {
    return Status::NotFound("no class '" + class_name + "' (a sharded set-class takes an existing class)");
  }
  const int owner = static_cast<int>(OwnerOf(id, shard->manifest.shards));
  const std::size_t scales = st.scales.size();
  // The owner stages the mesh's record and sends its old class and, when it joins a class, its
  // stored descriptors.
  storage::Store::Batch batch;
  Result<std::string> sent = std::string();
  if (comm.rank() == owner) {
    sent = [&]() -> Result<std::string> {
      SHAPEDB_ASSIGN_OR_RETURN(const MeshInfo old, ShardPeer::StageSetClass(*db, id, class_name, &batch));
      ByteWriter w;
      w.PutString(old.class_name);
      if (old.class_name != class_name && !class_name.empty()) {
        for (std::size_t k = 0; k < scales; ++k) {
          SHAPEDB_ASSIGN_OR_RETURN(storage::DescriptorBlock b, ShardPeer::store(*db)->ReadDescriptor(
                                                                   nullptr, st.kind, static_cast<std::uint8_t>(k), id));
          w.PutVector(std::vector<float>(b.values.data(), b.values.data() + b.values.size()));
        }
      }
      return w.Take();
    }();
  }
  SHAPEDB_RETURN_IF_ERROR(comm.Agree(sent.status()));
  const std::string bytes = comm.Broadcast(*sent, owner);
  std::string old_class;
  std::vector<std::vector<float>> rows(scales);
  {
    ByteReader r(bytes);
    Status got = r.GetString(&old_class);
    if (old_class != class_name && !class_name.empty()) {
      for (std::size_t k = 0; k < scales && got.ok(); ++k) got = r.GetVector(&rows[k]);
    }
    SHAPEDB_RETURN_IF_ERROR(comm.Agree(got));
  }
  if (old_class == class_name) {  // nothing changes
    report->seconds = time.Seconds();
    return Status::OK();
  }
  // As one database's maintainer does it: out of the lists under the old class, into them
  // under the new one.
  Changes changes(scales);
  if (!old_class.empty()) SHAPEDB_RETURN_IF_ERROR(RemoveFromLists(comm, &st, id, &changes));
  if (!class_name.empty()) SHAPEDB_RETURN_IF_ERROR(AddToLists(comm, &st, id, owner, class_name, rows, &changes));
  if (comm.rank() == owner) {
    st.caches.at(id).classified = !class_name.empty();
    for (std::size_t k = 0; k < scales; ++k) changes.touched[k].insert(id);
  }
  Status staged = PutRecords(st, ShardPeer::store(*db), changes.touched, changes.changed, &batch, report);
  SHAPEDB_RETURN_IF_ERROR(comm.Agree(staged));
  report->lists_changed = comm.Sum(report->lists_changed);
  report->records_written = comm.Sum(report->records_written);
  SHAPEDB_RETURN_IF_ERROR(CommitSharded(comm, dir, shard, batch, shard->manifest));
  report->seconds = time.Seconds();
  return Status::OK();
}

}  // namespace shapedb::mpi
