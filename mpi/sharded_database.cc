#include "mpi/sharded_database.h"

#include <algorithm>
#include <filesystem>
#include <functional>
#include <set>

#include "mpi/shard_peer.h"
#include "mpi/sharded_build.h"
#include "mpi/sharded_maintenance.h"
#include "mpi/sharded_commit.h"
#include "api/checker.h"
#include "storage/descriptor_codec.h"
#include "storage/distinction_codec.h"
#include "storage/keys.h"

namespace shapedb::mpi {
namespace fs = std::filesystem;

Status ShardedInit(const Comm& comm, const std::string& dir, const Options& options) {
  Status made = Status::OK();
  if (comm.rank() == 0) {
    std::error_code ec;
    if (fs::exists(ManifestPath(dir), ec)) {
      made = Status::AlreadyExists(dir + " already holds a sharded database");
    } else {
      fs::create_directories(dir, ec);
      if (ec) made = Status::IOError(dir + ": " + ec.message());
    }
  }
  SHAPEDB_RETURN_IF_ERROR(comm.Agree(made));
  Options o = options;
  o.create_if_missing = true;
  o.error_if_exists = true;
  Result<std::unique_ptr<Database>> db = Database::Open(ShardPath(dir, static_cast<std::uint32_t>(comm.rank())), o);
  SHAPEDB_RETURN_IF_ERROR(comm.Agree(db.status()));
  db->reset();
  ShardManifest m;
  m.shards = static_cast<std::uint32_t>(comm.size());
  return comm.Agree(comm.rank() == 0 ? WriteManifest(dir, m) : Status::OK());
}

Result<OpenShard> OpenShardOf(const Comm& comm, const std::string& dir, const Options& options) {
  OpenShard out;
  Result<ShardManifest> m = ReadManifest(dir);
  Status s = m.status();
  if (s.ok() && m->shards != static_cast<std::uint32_t>(comm.size())) {
    s = Status::InvalidArgument(dir + " has " + std::to_string(m->shards) + " shards: run it with mpirun -np " +
                                std::to_string(m->shards) + " (this run has " + std::to_string(comm.size()) +
                                " ranks)");
  }
  SHAPEDB_RETURN_IF_ERROR(comm.Agree(s));
  out.manifest = *m;
  Options o = options;
  o.create_if_missing = false;
  Result<std::unique_ptr<Database>> db = Database::Open(ShardPath(dir, static_cast<std::uint32_t>(comm.rank())), o);
  SHAPEDB_RETURN_IF_ERROR(comm.Agree(db.status()));
  out.db = std::move(*db);
  out.impl = dynamic_cast<DatabaseImpl*>(out.db.get());
  SHAPEDB_RETURN_IF_ERROR(comm.Agree(out.impl == nullptr ? Status::Internal("a shard is not a DatabaseImpl") : Status::OK()));
  // A sharded write a killed rank left half done: finished or dropped as the manifest says,
  // before anything reads the shard.
  bool applied = false;
  SHAPEDB_RETURN_IF_ERROR(comm.Agree(RecoverShard(&out, &applied)));
  Status reopened = Status::OK();
  if (applied) {
    out.impl = nullptr;
    out.db.reset();
    Result<std::unique_ptr<Database>> again = Database::Open(ShardPath(dir, static_cast<std::uint32_t>(comm.rank())), o);
    reopened = again.status();
    if (again.ok()) out.db = std::move(*again);
  }
  SHAPEDB_RETURN_IF_ERROR(comm.Agree(reopened));
  out.impl = dynamic_cast<DatabaseImpl*>(out.db.get());
  return out;
}

namespace {

// A built sharded database imports by maintained inserts (ShardedInsertMany), in groups of
// kImportGroupSize meshes as one database commits its imports. Only the classes it has: a new
// class would have to join the hierarchy of every shard and the lists' class sizes, which
// sharded inserts do not do.
Status ImportIntoBuilt(const Comm& comm, const std::string& dir, OpenShard* shard, const Classification& cla,
                       const std::string& model_dir, ShardedImportReport* report) {
  Result<std::vector<ClassInfo>> classes = shard->db->Classes();
  SHAPEDB_RETURN_IF_ERROR(comm.Agree(classes.status()));
  std::set<std::string> known;
  for (const ClassInfo& c : *classes) known.insert(c.name);
  for (const ClassNode& c : cla.classes) {
    if (!known.contains(c.name)) {
      return Status::FailedPrecondition("class '" + c.name +
                                        "' is new: a built sharded database imports into the classes it has "
                                        "(import new classes before the build)");
    }
  }
  std::vector<std::pair<std::string, ShardedInsertInput>> inputs;
  std::vector<std::pair<std::string, std::string>> missing;
  for (const ClassNode& c : cla.classes) {
    for (const std::string& model : c.models) {
      const std::optional<std::string> path = LocateModel(model_dir, model);
      if (!path) {
        missing.emplace_back(model, "no file for model " + model + " under " + model_dir);
        continue;
      }
      inputs.push_back({model, ShardedInsertInput{*path, c.name, std::filesystem::path(*path).stem().string(), ""}});
    }
  }
  SHAPEDB_RETURN_IF_ERROR(ShardedInsertMany(comm, dir, shard, inputs, kImportGroupSize, report));
  report->failures.insert(report->failures.begin(), missing.begin(), missing.end());
  return Status::OK();
}

}  // namespace

Status ShardedImport(const Comm& comm, const std::string& dir, OpenShard* shard, const std::string& cla_path,
                     const std::string& model_dir, ShardedImportReport* report) {
  Result<Classification> cla = ReadClassificationFile(cla_path);
  SHAPEDB_RETURN_IF_ERROR(comm.Agree(cla.status()));
  if (shard->manifest.built) return ImportIntoBuilt(comm, dir, shard, *cla, model_dir, report);
  std::uint64_t models = 0;
  for (const ClassNode& c : cla->classes) models += c.models.size();
  DatabaseImpl::ShardSlice slice;
  slice.first_id = shard->manifest.next_id;
  slice.shard = static_cast<std::uint32_t>(comm.rank());
  slice.shards = static_cast<std::uint32_t>(comm.size());
  ImportOptions io;
  io.skip_existing = false;  // names are unique per shard only; the .cla's ids decide
  Result<ImportReport> imported = shard->impl->ImportCollectionSlice(cla_path, model_dir, io, slice);
  SHAPEDB_RETURN_IF_ERROR(comm.Agree(imported.status()));
  report->inserted = comm.Sum(imported->inserted);
  report->first_id = slice.first_id;
  report->next_id = slice.first_id + models;
  ByteWriter w;
  w.Put<std::uint64_t>(imported->failures.size());
  for (const auto& [key, why] : imported->failures) {
    w.PutString(key);
    w.PutString(why);
  }
  for (const std::string& part : comm.Gather(w.Take(), 0)) {
    ByteReader r(part);
    std::uint64_t n = 0;
    SHAPEDB_RETURN_IF_ERROR(r.Get(&n));
    for (std::uint64_t i = 0; i < n; ++i) {
      std::string key, why;
      SHAPEDB_RETURN_IF_ERROR(r.GetString(&key));
      SHAPEDB_RETURN_IF_ERROR(r.GetString(&why));
      report->failures.emplace_back(std::move(key), std::move(why));
    }
  }
  shard->manifest.next_id = report->next_id;
  ++shard->manifest.generation;
  return comm.Agree(comm.rank() == 0 ? WriteManifest(dir, shard->manifest) : Status::OK());
}

Status MarkBuilt(const Comm& comm, const std::string& dir, OpenShard* shard) {
  shard->manifest.built = true;
  ++shard->manifest.generation;
  return comm.Agree(comm.rank() == 0 ? WriteManifest(dir, shard->manifest) : Status::OK());
}

namespace {

// What every shard must hold alike: the classes and the models family (PCA bases and state,
// likelihood models, distinction state, descriptor configuration), timestamps and timings
// left out. Raw bytes, in key order.
Result<std::string> ReplicatedRecords(const storage::Store& store) {
  std::string out;
  const auto add = [&](std::string_view k, std::string_view v) {
    out += std::to_string(k.size()) + ":" + std::string(k) + std::to_string(v.size()) + ":" + std::string(v);
  };
  SHAPEDB_RETURN_IF_ERROR(store.ForEachRaw(nullptr, storage::Family::kClasses, [&](std::string_view k, std::string_view v) {
    add(k, v);
    return Status::OK();
  }));
  SHAPEDB_RETURN_IF_ERROR(store.ForEachRaw(nullptr, storage::Family::kModels, [&](std::string_view k, std::string_view v) {
    if (k == storage::kPcaStateKey) {
      SHAPEDB_ASSIGN_OR_RETURN(storage::PcaState s, storage::DecodePcaState(v));
      s.started_unix_ms = s.completed_unix_ms = 0;
      add(k, storage::EncodePcaState(s));
    } else if (k == storage::kDistinctionStateKey) {
      SHAPEDB_ASSIGN_OR_RETURN(storage::DistinctionState s, storage::DecodeDistinctionState(v));
      s.built_unix_ms = 0;
      s.seconds = 0;
      add(k, storage::EncodeDistinctionState(s));
    } else {
      add(k, v);
    }
    return Status::OK();
  }));
  return out;
}

}  // namespace

namespace {

// The deep half of ShardedCheck on this rank: its problems go to `own`.
Status DeepCheck(const Comm& comm, OpenShard* shard, CheckReport* own, bool* recomputed) {
  const DatabaseImpl& db = *shard->impl;
  const storage::Store& store = *ShardPeer::const_store(db);
  const storage::DescriptorConfig& config = ShardPeer::config(db);
  std::vector<MeshInfo> meshes;
  std::vector<std::pair<MeshId, std::string>> all;
  SHAPEDB_RETURN_IF_ERROR(GatherMeshes(comm, db, &meshes, &all));
  Result<std::optional<storage::DistinctionState>> state = store.ReadDistinctionState(nullptr);
  SHAPEDB_RETURN_IF_ERROR(comm.Agree(state.status()));
  // Nothing current to compare while distinction is stale (on any shard).
  const bool current = state->has_value() && (*state)->complete && (*state)->maintained;
  *recomputed = comm.Sum(current ? 1 : 0) == static_cast<std::uint64_t>(comm.size());
  if (!*recomputed) return Status::OK();
  Result<std::optional<std::vector<storage::LikelihoodModel>>> models =
      store.ReadLikelihoodModels(nullptr, config.options.scales.size());
  Status loaded = models.status();
  if (loaded.ok() && !models->has_value()) loaded = Status::Corruption("a likelihood model is missing");
  SHAPEDB_RETURN_IF_ERROR(comm.Agree(loaded));
  ShardedComputed computed;
  SHAPEDB_RETURN_IF_ERROR(ComputeShardedDistinction(comm, db, meshes, all, **state, &**models, &computed));
  if (computed.c.dist.empty()) computed.c.meshes.clear();  // fewer than two classified meshes
  std::vector<const index::RListView*> lists;
  std::size_t want_lists = 0;
  for (const auto& v : computed.views) {
    lists.push_back(v.get());
    want_lists += v->lists().size();
  }
  own->deep = true;
  own->deep_recomputed = true;
  return comm.Agree(CompareDistinction(store, nullptr, config, **state, computed.c, lists, want_lists, own));
}

}  // namespace

Status ShardedCheck(const Comm& comm, OpenShard* shard, bool deep, ShardedCheckReport* report) {
  std::vector<std::string> problems;
  std::uint64_t meshes = 0;
  const storage::Store& store = *ShardPeer::store(*shard->impl);
  std::vector<MeshId> own_ids;
  Status listed = store.ForEachMesh(nullptr, [&](const MeshInfo& m) {
    own_ids.push_back(m.id);
    ++meshes;
    const std::uint32_t owner = OwnerOf(m.id, shard->manifest.shards);
    if (owner != static_cast<std::uint32_t>(comm.rank())) {
      problems.push_back("mesh " + std::to_string(m.id) + " is on shard " + std::to_string(comm.rank()) +
                         ", its id maps to shard " + std::to_string(owner));
    }
    if (m.id >= shard->manifest.next_id) {
      problems.push_back("mesh " + std::to_string(m.id) + " on shard " + std::to_string(comm.rank()) +
                         " is at or past the manifest's next id " + std::to_string(shard->manifest.next_id));
    }
    return Status::OK();
  });
  SHAPEDB_RETURN_IF_ERROR(comm.Agree(listed));
  // Every shard's meshes: a shard's R-lists name the meshes of all of them.
  std::vector<MeshId> elsewhere;
  {
    ByteWriter w;
    w.PutVector(own_ids);
    const std::vector<std::string> parts = comm.AllGather(w.Take());
    for (std::size_t r = 0; r < parts.size(); ++r) {
      if (r == static_cast<std::size_t>(comm.rank())) continue;
      std::vector<MeshId> ids;
      ByteReader in(parts[r]);
      SHAPEDB_RETURN_IF_ERROR(in.GetVector(&ids));
      elsewhere.insert(elsewhere.end(), ids.begin(), ids.end());
    }
    std::sort(elsewhere.begin(), elsewhere.end());
  }
  CheckReport own;
  const Status checked = store.Check(&own, [&](MeshId id) {
    return std::binary_search(elsewhere.begin(), elsewhere.end(), id);
  });
  Result<std::string> replicated = ReplicatedRecords(store);
  const Status local = !checked.ok() && !checked.IsCorruption() ? checked : replicated.status();
  SHAPEDB_RETURN_IF_ERROR(comm.Agree(local));
  if (deep) SHAPEDB_RETURN_IF_ERROR(DeepCheck(comm, shard, &own, &report->deep_recomputed));
  report->meshes = comm.Sum(meshes);
  ByteWriter w;
  w.Put<std::uint64_t>(own.problems.size());
  for (const std::string& p : own.problems) w.PutString(p);
  w.Put<std::uint64_t>(own.meshes);
  w.Put<std::uint64_t>(problems.size());
  for (const std::string& p : problems) w.PutString(p);
  w.Put<std::uint64_t>(std::hash<std::string>()(*replicated));
  const std::vector<std::string> parts = comm.Gather(w.Take(), 0);
  std::uint64_t first_hash = 0;
  for (std::size_t r = 0; r < parts.size(); ++r) {
    ByteReader in(parts[r]);
    CheckReport c;
    std::uint64_t n = 0, hash = 0;
    SHAPEDB_RETURN_IF_ERROR(in.Get(&n));
    for (std::uint64_t i = 0; i < n; ++i) {
      std::string p;
      SHAPEDB_RETURN_IF_ERROR(in.GetString(&p));
      c.problems.push_back(std::move(p));
    }
    SHAPEDB_RETURN_IF_ERROR(in.Get(&c.meshes));
    SHAPEDB_RETURN_IF_ERROR(in.Get(&n));
    for (std::uint64_t i = 0; i < n; ++i) {
      std::string p;
      SHAPEDB_RETURN_IF_ERROR(in.GetString(&p));
      report->problems.push_back(std::move(p));
    }
    SHAPEDB_RETURN_IF_ERROR(in.Get(&hash));
    if (r == 0) first_hash = hash;
    if (hash != first_hash) {
      report->problems.push_back("shard " + std::to_string(r) +
                                 " holds other classes, PCA bases, likelihood models or distinction state than shard 0");
    }
    report->shards.push_back(std::move(c));
  }
  return Status::OK();
}

}  // namespace shapedb::mpi
