// The write path: every mutation is staged into one atomic batch by the write helper, Write,
// which also makes distinction follow it (maintained, or marked stale) and drops the maintained
// state when a write that updated it fails; and Build, which holds the writer lock through its
// resumable steps.
#include <algorithm>
#include <charconv>
#include <filesystem>
#include <unordered_map>

#include "api/database_impl.h"
#include "api/descriptor_build.h"
#include "api/distinction_build.h"
#include "api/shard_exchange.h"
#include "api/wire.h"
#include "engine/common/stopwatch.h"
#include "shapedb/fields.h"
#include "storage/codec.h"

namespace shapedb {

Status DatabaseImpl::CommitBatch(const storage::Store::Batch& batch, bool sync) {
  return CommitEverywhere(*shards_, store_.get(), batch, sync);
}

Status DatabaseImpl::Write(bool sync, const std::function<Status(storage::Store::Batch*, MeshChange*)>& stage,
                           const std::function<void()>& committed) {
  SHAPEDB_RETURN_IF_ERROR(Writable());
  std::lock_guard<std::mutex> lock(write_mu_);
  const engine::Stopwatch time;
  last_write_ = {};
  storage::Store::Batch batch;
  MeshChange change;
  bool maintained_touched = false;
  // Every step's failure is every shard's (Agree) before the next step, whose exchanges every
  // shard must reach.
  const auto run = [&]() -> Status {
    SHAPEDB_RETURN_IF_ERROR(shards_->Agree(stage(&batch, &change)));
    if (change.kind == MeshChange::Kind::kNone) return Status::OK();
    bool live = false;
    if (change.kind == MeshChange::Kind::kReclassification) {
      // A whole new classification is not maintained incrementally: distinction is stale
      // until the next build (which starts maintenance again when asked to).
      maintained_.Drop();
    } else {
      const std::shared_ptr<const PcaSet> bases = pca_.Get();
      SHAPEDB_ASSIGN_OR_RETURN(live, maintained_.Ready(*bases));
      if (live) {
        maintained_touched = true;
        switch (change.kind) {
          case MeshChange::Kind::kInsert:
            SHAPEDB_RETURN_IF_ERROR(maintained_.Insert(*change.inserted, *bases, &batch, &last_write_));
            break;
          case MeshChange::Kind::kRemove:
            SHAPEDB_RETURN_IF_ERROR(maintained_.Remove(change.mesh, &batch, &last_write_));
            break;
          case MeshChange::Kind::kSetClass:
            SHAPEDB_RETURN_IF_ERROR(maintained_.SetClass(change.mesh, change.class_name, &batch, &last_write_));
            break;
          default: break;
        }
      }
    }
    if (!live) {
      // Any change to the meshes or their classes makes stored distinction stale.
      SHAPEDB_ASSIGN_OR_RETURN(std::optional<storage::DistinctionState> state, store_->ReadDistinctionState(nullptr));
      if (state && state->complete) {
        state->complete = false;
        batch.PutDistinctionState(*state);
      }
    }
    return Status::OK();
  };
  Status s = shards_->Agree(run());
  if (s.ok()) {
    const engine::Stopwatch commit;
    s = CommitBatch(batch, sync);
    last_write_.commit_seconds = commit.Seconds();
    last_write_.batch_bytes = batch.size_bytes();
  }
  if (s.ok() && committed) committed();
  // The one place of the rule: an in-memory state a failed write updated describes a state
  // that was never committed.
  if (!s.ok() && maintained_touched) maintained_.Drop();
  last_write_.seconds = time.Seconds();
  return s;
}

Result<PreparedMesh> DatabaseImpl::Prepare(Mesh mesh, std::uint64_t dropped, const ImportInfo* import,
                                           const InsertOptions& options) const {
  PreparedMesh p;
  if (!options.name.empty()) SHAPEDB_RETURN_IF_ERROR(ValidateName(options.name, "mesh name"));
  if (!options.class_name.empty()) SHAPEDB_RETURN_IF_ERROR(ValidateName(options.class_name, "class name"));
  SHAPEDB_ASSIGN_OR_RETURN(p.info.stats, ComputeMeshStats(mesh));
  p.info.name = options.name;
  p.info.class_name = options.class_name;
  p.info.source_path = options.source_path;
  p.info.vertex_count = static_cast<std::uint64_t>(mesh.V.rows());
  p.info.triangle_count = static_cast<std::uint64_t>(mesh.F.rows());
  p.info.dropped_degenerate = dropped;
  p.info.source_format = import ? MeshFormatName(import->format) : "memory";
  p.create_class = options.create_class;
  DescriptorOptions describe = config_.options;
  describe.sd = describe.hsd = describe.fsd = true;
  SHAPEDB_ASSIGN_OR_RETURN(p.description, Describe(mesh, describe));
  GlobalDescriptorOptions global;
  global.seed = config_.options.seed;
  global.sigma_voxels = config_.options.sigma_voxels;
  SHAPEDB_ASSIGN_OR_RETURN(p.global, DescribeGlobal(mesh, global));
  SHAPEDB_RETURN_IF_ERROR(Compress(&p, pca_.Get().get()));
  p.mesh = std::move(mesh);
  return p;
}

Status DatabaseImpl::CheckClassToInsert(const InsertOptions& options) const {
  if (options.class_name.empty() || options.create_class) return Status::OK();
  SHAPEDB_RETURN_IF_ERROR(ValidateName(options.class_name, "class name"));
  SHAPEDB_ASSIGN_OR_RETURN(std::optional<storage::ClassRecord> known, store_->ReadClass(nullptr, options.class_name));
  return known ? Status::OK() : UnknownClass(options.class_name);
}

bool DatabaseImpl::HoldsNextInsert() const {
  std::lock_guard<std::mutex> lock(write_mu_);
  return shards_->Owns(next_id_);
}

PreparedMesh HeldElsewhere(const InsertOptions& options) {
  PreparedMesh p;
  p.held = false;
  p.info.name = options.name;
  p.info.class_name = options.class_name;
  p.create_class = options.create_class;
  return p;
}

Result<MeshId> DatabaseImpl::Insert(const Mesh& mesh, const InsertOptions& options) {
  SHAPEDB_RETURN_IF_ERROR(Writable());
  SHAPEDB_RETURN_IF_ERROR(fields::Validate(options));
  // An unknown class fails before the mesh is described (the commit checks again, under the
  // writer lock).
  SHAPEDB_RETURN_IF_ERROR(CheckClassToInsert(options));
  // The shard the new id maps to describes it; the others know it by name and class.
  Result<PreparedMesh> p = HeldElsewhere(options);
  if (HoldsNextInsert()) {
    p = [&]() -> Result<PreparedMesh> {
      Mesh copy = mesh;
      SHAPEDB_ASSIGN_OR_RETURN(const std::uint64_t dropped,
                               ValidateMesh(copy, options.name.empty() ? "mesh" : options.name));
      return Prepare(std::move(copy), dropped, nullptr, options);
    }();
  }
  SHAPEDB_RETURN_IF_ERROR(shards_->Agree(p.status()));
  std::vector<PreparedMesh> one;
  one.push_back(std::move(p).value());
  SHAPEDB_ASSIGN_OR_RETURN(std::vector<MeshId> ids, CommitMeshes(std::move(one), options.write.sync));
  return ids.front();
}

std::string AbsoluteSourcePath(const std::string& path) {
  std::error_code ec;
  const std::filesystem::path absolute = std::filesystem::absolute(path, ec);
  return ec ? path : absolute.lexically_normal().string();
}

Result<MeshId> DatabaseImpl::InsertFile(const std::string& path, const InsertOptions& options) {
  SHAPEDB_RETURN_IF_ERROR(Writable());
  SHAPEDB_RETURN_IF_ERROR(fields::Validate(options));
  InsertOptions o = options;
  if (o.name.empty()) o.name = std::filesystem::path(path).stem().string();
  // Absolute, so the record names the file wherever the database is used from.
  if (o.source_path.empty()) o.source_path = AbsoluteSourcePath(path);
  // The shard the new id maps to reads and describes the file.
  Result<PreparedMesh> p = HeldElsewhere(o);
  const bool held = HoldsNextInsert();
  Result<ImportedMesh> imported = held ? ReadMeshFile(path, options_.read) : Result<ImportedMesh>(ImportedMesh{});
  SHAPEDB_RETURN_IF_ERROR(shards_->Agree(imported.status()));
  SHAPEDB_RETURN_IF_ERROR(ValidateName(o.name, "mesh name").WithContext(path));
  SHAPEDB_RETURN_IF_ERROR(CheckClassToInsert(o));
  if (held) p = Prepare(std::move(imported->mesh), imported->info.dropped_degenerate, &imported->info, o);
  SHAPEDB_RETURN_IF_ERROR(shards_->Agree(p.status()));
  std::vector<PreparedMesh> one;
  one.push_back(std::move(p).value());
  SHAPEDB_ASSIGN_OR_RETURN(std::vector<MeshId> ids, CommitMeshes(std::move(one), o.write.sync));
  return ids.front();
}

Result<std::uint32_t> DatabaseImpl::NextClassOrder() const {
  std::uint32_t next = 0;
  SHAPEDB_RETURN_IF_ERROR(store_->ForEachClass(nullptr, [&](const storage::ClassRecord& c) {
    next = std::max(next, c.order + 1);
    return Status::OK();
  }));
  return next;
}

Status UnknownClass(const std::string& class_name) {
  return Status::NotFound("no class '" + class_name + "' (create it explicitly: create_class)");
}

Status DatabaseImpl::EnsureClass(storage::Store::Batch* batch, const std::string& class_name, bool create,
                                 std::vector<std::string>* created) {
  if (class_name.empty()) return Status::OK();
  if (std::find(created->begin(), created->end(), class_name) != created->end()) return Status::OK();
  SHAPEDB_ASSIGN_OR_RETURN(std::optional<storage::ClassRecord> existing, store_->ReadClass(nullptr, class_name));
  if (existing) return Status::OK();
  if (!create) return UnknownClass(class_name);
  SHAPEDB_ASSIGN_OR_RETURN(std::uint32_t order, NextClassOrder());
  batch->PutClass(storage::ClassRecord{class_name, "", order + static_cast<std::uint32_t>(created->size())});
  created->push_back(class_name);
  return Status::OK();
}

Result<std::vector<MeshId>> DatabaseImpl::CommitMeshes(std::vector<PreparedMesh> meshes, bool sync) {
  std::vector<MeshId> ids;
  MeshId next = 0;
  SHAPEDB_RETURN_IF_ERROR(Write(
      sync,
      [&](storage::Store::Batch* batch, MeshChange* change) -> Status {
        ids.clear();
        next = next_id_;
        SHAPEDB_RETURN_IF_ERROR(StageMeshes(&meshes, batch, &next, &ids));
        change->kind = MeshChange::Kind::kInsert;
        change->inserted = &meshes;
        return Status::OK();
      },
      /*committed=*/[&] { next_id_ = next; }));  // only a committed write takes the ids
  return ids;
}

Result<std::vector<std::optional<MeshId>>> DatabaseImpl::LookupNames(const std::vector<std::string>& names) const {
  std::vector<std::optional<MeshId>> found(names.size());
  Status looked = Status::OK();
  for (std::size_t i = 0; i < names.size() && looked.ok(); ++i) {
    Result<std::optional<MeshId>> id = store_->LookupName(nullptr, names[i]);
    if (id.ok()) found[i] = *id;
    looked = id.status();
  }
  if (shards_->single()) {
    SHAPEDB_RETURN_IF_ERROR(looked);
    return found;
  }
  // A name is on the shard of the mesh it names, if any.
  ByteWriter w;
  PutStatus(&w, looked);
  for (const std::optional<MeshId>& id : found) w.Put<MeshId>(id.value_or(0));
  std::vector<std::optional<MeshId>> everywhere(names.size());
  Status agreed = Status::OK();
  SHAPEDB_RETURN_IF_ERROR(ForEachPart(shards_->AllGather(w.Take()), [&](std::size_t, ByteReader& r) -> Status {
    Status theirs;
    SHAPEDB_RETURN_IF_ERROR(GetStatus(&r, &theirs));
    if (agreed.ok()) agreed = theirs;
    for (std::optional<MeshId>& id : everywhere) {
      MeshId v = 0;
      SHAPEDB_RETURN_IF_ERROR(r.Get(&v));
      if (v != 0) id = v;
    }
    return Status::OK();
  }));
  SHAPEDB_RETURN_IF_ERROR(agreed);
  return everywhere;
}

Result<std::vector<char>> DatabaseImpl::AnyShard(const std::vector<char>& mine) const {
  if (shards_->single()) return mine;
  ByteWriter w;
  w.PutVector(mine);
  std::vector<char> any(mine.size(), 0);
  SHAPEDB_RETURN_IF_ERROR(ForEachPart(shards_->AllGather(w.Take()), [&](std::size_t, ByteReader& r) -> Status {
    std::vector<char> theirs;
    SHAPEDB_RETURN_IF_ERROR(r.GetVector(&theirs));
    if (theirs.size() != any.size()) return Status::Corruption("the shards answered for other names");
    for (std::size_t i = 0; i < any.size(); ++i) any[i] = static_cast<char>(any[i] | theirs[i]);
    return Status::OK();
  }));
  return any;
}

Status DatabaseImpl::StageMeshes(std::vector<PreparedMesh>* prepared, storage::Store::Batch* batch, MeshId* next_id,
                                 std::vector<MeshId>* ids) {
  std::vector<PreparedMesh>& meshes = *prepared;
  MeshId& next = *next_id;
  std::vector<std::string> names;
  for (PreparedMesh& p : meshes) {
    p.info.id = next++;
    if (p.info.name.empty()) p.info.name = "mesh" + std::to_string(p.info.id);
    names.push_back(p.info.name);
  }
  // Names are unique over every shard.
  SHAPEDB_ASSIGN_OR_RETURN(const std::vector<std::optional<MeshId>> taken, LookupNames(names));
  std::vector<std::string> created_classes;
  const std::int64_t now = engine::NowUnixMs();
  const std::shared_ptr<const PcaSet> bases = pca_.Get();
  for (std::size_t i = 0; i < meshes.size(); ++i) {
    PreparedMesh& p = meshes[i];
    const MeshId id = p.info.id;
    if (taken[i] || std::find(names.begin(), names.begin() + static_cast<std::ptrdiff_t>(i), p.info.name) !=
                        names.begin() + static_cast<std::ptrdiff_t>(i)) {
      return Status::AlreadyExists("a mesh named '" + p.info.name + "' already exists" +
                                   (taken[i] ? " (id " + std::to_string(*taken[i]) + ")" : ""));
    }
    // Classes are on every shard alike.
    SHAPEDB_RETURN_IF_ERROR(EnsureClass(batch, p.info.class_name, p.create_class, &created_classes));
    p.info.inserted_unix_ms = now;
    ids->push_back(id);
    if (!p.held) continue;
    batch->PutMesh(p.info);
    batch->PutGeometry(id, p.mesh);
    batch->PutName(p.info.name, id);
    if (!p.info.class_name.empty()) batch->PutMember(p.info.class_name, id);
    SHAPEDB_RETURN_IF_ERROR(Compress(&p, bases.get()));  // only when the bases changed since Prepare
    AddDescriptorRecords(batch, id, p, bases.get());
  }
  SHAPEDB_ASSIGN_OR_RETURN(storage::DatabaseMeta meta, store_->ReadMeta(nullptr));
  meta.next_mesh_id = next;
  batch->PutMeta(meta);
  return Status::OK();
}

Result<MeshInfo> DatabaseImpl::RecordEverywhere(MeshId id) const {
  const Result<MeshInfo> local = shards_->Owns(id) ? store_->ReadMesh(nullptr, id) : Result<MeshInfo>(MeshInfo{});
  return ShareResult(
      *shards_, shards_->OwnerOf(id), local, [](const MeshInfo& m) { return storage::EncodeMesh(m); },
      [](const std::string& bytes) { return storage::DecodeMesh(bytes); });
}

Status DatabaseImpl::Remove(MeshId id, const WriteOptions& options) {
  return Write(options.sync, [&](storage::Store::Batch* batch, MeshChange* change) -> Status {
    SHAPEDB_ASSIGN_OR_RETURN(MeshInfo info, StageRemove(id, batch));
    change->kind = MeshChange::Kind::kRemove;
    change->mesh = std::move(info);
    return Status::OK();
  });
}

Result<MeshInfo> DatabaseImpl::StageRemove(MeshId id, storage::Store::Batch* batch) {
  SHAPEDB_ASSIGN_OR_RETURN(MeshInfo info, RecordEverywhere(id));
  if (!shards_->Owns(id)) return info;
  batch->DeleteMesh(id);
  batch->DeleteGeometry(id);
  batch->DeleteName(info.name);
  if (!info.class_name.empty()) batch->DeleteMember(info.class_name, id);
  DeleteDescriptorRecords(batch, id, config_);
  // Its distinction records and maintained lists too, also when distinction is stale and
  // nothing else is updated.
  for (std::size_t k = 0; k < config_.options.scales.size(); ++k) {
    batch->DeleteScaleRecords(static_cast<std::uint8_t>(k), id, config_.options.points);
  }
  return info;
}

Status DatabaseImpl::SetClass(MeshId id, std::string_view class_name, const SetClassOptions& options) {
  const std::string cls(class_name);
  if (!cls.empty()) SHAPEDB_RETURN_IF_ERROR(ValidateName(cls, "class name"));
  return Write(options.write.sync, [&](storage::Store::Batch* batch, MeshChange* change) -> Status {
    SHAPEDB_ASSIGN_OR_RETURN(MeshInfo info, StageSetClass(id, cls, options.create_class, batch));
    if (info.class_name == cls) return Status::OK();  // nothing changes: an empty batch
    change->kind = MeshChange::Kind::kSetClass;
    change->mesh = std::move(info);
    change->class_name = cls;
    return Status::OK();
  });
}

Result<MeshInfo> DatabaseImpl::StageSetClass(MeshId id, const std::string& cls, bool create_class,
                                             storage::Store::Batch* batch) {
  SHAPEDB_ASSIGN_OR_RETURN(MeshInfo info, RecordEverywhere(id));
  if (info.class_name == cls) return info;
  std::vector<std::string> created;
  SHAPEDB_RETURN_IF_ERROR(EnsureClass(batch, cls, create_class, &created));
  if (!shards_->Owns(id)) return info;
  if (!info.class_name.empty()) batch->DeleteMember(info.class_name, id);
  if (!cls.empty()) batch->PutMember(cls, id);
  MeshInfo updated = info;
  updated.class_name = cls;
  batch->PutMesh(updated);
  return info;
}

namespace {

// The first `shown` of items, comma-separated, and how many more there are.
std::string Listed(const std::vector<std::string>& items, std::size_t shown = 10) {
  std::string out;
  for (std::size_t i = 0; i < items.size() && i < shown; ++i) {
    if (i > 0) out += ", ";
    out += items[i];
  }
  if (items.size() > shown) out += " and " + std::to_string(items.size() - shown) + " more";
  return out;
}

std::string ParentText(const std::string& parent) { return parent.empty() ? "top level" : "'" + parent + "'"; }

}  // namespace

Status DatabaseImpl::StageMergedClasses(const Classification& cla, storage::Store::Batch* batch,
                                        std::vector<std::string>* created) const {
  SHAPEDB_ASSIGN_OR_RETURN(std::uint32_t order, NextClassOrder());
  std::vector<std::string> clashes;
  for (const ClassNode& c : cla.classes) {
    SHAPEDB_ASSIGN_OR_RETURN(const std::optional<storage::ClassRecord> existing, store_->ReadClass(nullptr, c.name));
    if (!existing) {
      batch->PutClass(storage::ClassRecord{c.name, c.parent, order++});
      created->push_back(c.name);
    } else if (existing->parent != c.parent) {
      clashes.push_back("'" + c.name + "' (stored at " + ParentText(existing->parent) + ", given at " +
                        ParentText(c.parent) + ")");
    }
  }
  if (clashes.empty()) return Status::OK();
  return Status::InvalidArgument("classes under another parent than the stored one: " + Listed(clashes) +
                                 "; replacing the stored classification moves them, nothing was changed");
}

Result<ClassificationReport> DatabaseImpl::ImportClassification(const Classification& cla,
                                                                const ImportClassificationOptions& options) {
  SHAPEDB_RETURN_IF_ERROR(Writable());
  SHAPEDB_RETURN_IF_ERROR(ValidateClassification(cla));
  ClassificationReport report;
  SHAPEDB_RETURN_IF_ERROR(Write(options.write.sync, [&](storage::Store::Batch* batch, MeshChange* change) -> Status {
    report = {};
    // Every model and its class, in file order.
    std::vector<const std::string*> models, class_of_model;
    for (const ClassNode& c : cla.classes) {
      for (const std::string& model : c.models) {
        models.push_back(&model);
        class_of_model.push_back(&c.name);
      }
    }
    // The ways a model may name a mesh, in order of precedence: its names (MeshNamesOfModel),
    // then its id. A mesh is on one shard, so each shard looks up its own and the first way
    // any shard found decides, alike on every shard.
    const std::size_t ways = MeshNamesOfModel("").size() + 1;
    std::vector<std::optional<MeshId>> here(models.size() * ways);
    std::vector<char> found(here.size(), 0);
    for (std::size_t i = 0; i < models.size(); ++i) {
      const std::string& model = *models[i];
      const std::vector<std::string> names = MeshNamesOfModel(model);
      for (std::size_t k = 0; k < names.size(); ++k) {
        SHAPEDB_ASSIGN_OR_RETURN(here[i * ways + k], store_->LookupName(nullptr, names[k]));
      }
      MeshId id = 0;
      const auto [end, ec] = std::from_chars(model.data(), model.data() + model.size(), id);
      if (ec == std::errc() && end == model.data() + model.size() && shards_->Owns(id)) {
        Result<MeshInfo> stored = store_->ReadMesh(nullptr, id);
        if (stored.ok()) {
          here[i * ways + ways - 1] = id;
        } else if (!stored.status().IsNotFound()) {
          return stored.status();
        }
      }
      for (std::size_t k = 0; k < ways; ++k) found[i * ways + k] = here[i * ways + k] ? 1 : 0;
    }
    SHAPEDB_ASSIGN_OR_RETURN(found, AnyShard(found));
    std::vector<std::string> missing;
    std::unordered_map<MeshId, std::size_t> model_of_mesh;  // the meshes held here that models name
    std::vector<char> named_twice(models.size(), 0);
    for (std::size_t i = 0; i < models.size(); ++i) {
      std::size_t k = 0;
      while (k < ways && !found[i * ways + k]) ++k;
      if (k == ways) {
        missing.push_back(*models[i]);
        continue;
      }
      const std::optional<MeshId> id = here[i * ways + k];
      if (!id) continue;  // on another shard
      if (!model_of_mesh.emplace(*id, i).second) named_twice[i] = 1;
    }
    if (!missing.empty()) {
      return Status::NotFound(std::to_string(missing.size()) + " of the classification's models name no stored mesh " +
                              "(by name X or mX, or by id): " + Listed(missing) + "; nothing was changed");
    }
    SHAPEDB_ASSIGN_OR_RETURN(named_twice, AnyShard(named_twice));
    std::vector<std::string> twice;
    for (std::size_t i = 0; i < models.size(); ++i) {
      if (named_twice[i]) twice.push_back(*models[i]);
    }
    if (!twice.empty()) {
      return Status::InvalidArgument("models that name a mesh an earlier model names too: " + Listed(twice) +
                                     "; nothing was changed");
    }
    // The hierarchy: the classification's alone, or merged into the stored one.
    if (options.replace) {
      for (const ClassNode& c : cla.classes) {
        SHAPEDB_ASSIGN_OR_RETURN(const std::optional<storage::ClassRecord> existing,
                                 store_->ReadClass(nullptr, c.name));
        if (!existing) report.created_classes.push_back(c.name);
      }
      // Drop the old hierarchy and memberships wholesale; the batch rewrites them.
      SHAPEDB_RETURN_IF_ERROR(store_->DeleteClassification(batch));
      for (std::size_t i = 0; i < cla.classes.size(); ++i) {
        batch->PutClass(
            storage::ClassRecord{cla.classes[i].name, cla.classes[i].parent, static_cast<std::uint32_t>(i)});
      }
    } else {
      SHAPEDB_RETURN_IF_ERROR(StageMergedClasses(cla, batch, &report.created_classes));
    }
    SHAPEDB_RETURN_IF_ERROR(store_->ForEachMesh(nullptr, [&](const MeshInfo& m) {
      const auto it = model_of_mesh.find(m.id);
      const std::string cls = it != model_of_mesh.end() ? *class_of_model[it->second]
                              : options.replace         ? std::string()
                                                        : m.class_name;
      ++(cls.empty() ? report.unclassified : report.classified);
      if (options.replace) {
        if (!cls.empty()) batch->PutMember(cls, m.id);  // every membership was dropped
      } else if (cls != m.class_name) {
        if (!m.class_name.empty()) batch->DeleteMember(m.class_name, m.id);
        batch->PutMember(cls, m.id);  // merging names a class for every mesh it changes
      }
      if (cls != m.class_name) {
        ++report.reclassified;
        MeshInfo updated = m;
        updated.class_name = cls;
        batch->PutMesh(updated);
      }
      return Status::OK();
    }));
    // Only a change of meshes' classes touches distinction; new classes alone do not.
    if (options.replace || shards_->Sum(report.reclassified) > 0) {
      change->kind = MeshChange::Kind::kReclassification;
    }
    return Status::OK();
  }));
  report.classified = shards_->Sum(report.classified);
  report.unclassified = shards_->Sum(report.unclassified);
  report.reclassified = shards_->Sum(report.reclassified);
  return report;
}

Status DatabaseImpl::MergeClasses(const Classification& cla) {
  return Write(/*sync=*/false, [&](storage::Store::Batch* batch, MeshChange*) -> Status {
    std::vector<std::string> created;
    return StageMergedClasses(cla, batch, &created);  // classes alone: distinction is untouched
  });
}

Result<BuildReport> DatabaseImpl::Build(const BuildOptions& options) {
  SHAPEDB_RETURN_IF_ERROR(Writable());
  SHAPEDB_RETURN_IF_ERROR(fields::Validate(options));
  std::lock_guard<std::mutex> lock(write_mu_);
  // A build may replace the descriptors the maintained lists were built on, and replaces the
  // lists themselves.
  maintained_.Drop();
  BuildReport report;
  SHAPEDB_RETURN_IF_ERROR(BuildPca(store_.get(), config_, &pca_, options, &report, *shards_));
  std::unique_ptr<MaintainedState> state;
  SHAPEDB_RETURN_IF_ERROR(
      BuildDistinction(store_.get(), config_, pca_.Get()->state.generation, options, &report, &state, *shards_));
  maintained_.Adopt(std::move(state));
  return report;
}

}  // namespace shapedb
