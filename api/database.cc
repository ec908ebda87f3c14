#include <algorithm>
#include <chrono>
#include <filesystem>
#include <map>
#include <unordered_map>

#include "api/database_impl.h"

namespace shapedb {
namespace {

std::int64_t NowUnixMs() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}

// "m1231" -> "1231"; other names are their own model id.
std::string ModelIdOfName(const std::string& name) {
  if (name.size() > 1 && name[0] == 'm' &&
      std::all_of(name.begin() + 1, name.end(), [](char c) { return c >= '0' && c <= '9'; })) {
    return name.substr(1);
  }
  return name;
}

}  // namespace

Status ValidateName(std::string_view name, const char* what) {
  if (name.empty()) return Status::InvalidArgument(std::string(what) + " is empty");
  if (name.size() > 1024) return Status::InvalidArgument(std::string(what) + " is longer than 1024 bytes");
  for (char c : name) {
    const auto u = static_cast<unsigned char>(c);
    if (u <= 32 || u == 127) {
      return Status::InvalidArgument(std::string(what) + " '" + std::string(name) +
                                     "' contains whitespace or a control character");
    }
  }
  return Status::OK();
}

Result<std::unique_ptr<Database>> Database::Open(const std::string& path, const Options& options) {
  return DatabaseImpl::OpenOn(path, options, nullptr);
}

Result<std::unique_ptr<Database>> DatabaseImpl::OpenOn(const std::string& path, const Options& options,
                                                       std::shared_ptr<rocksdb::Env> env) {
  storage::StoreOptions so;
  so.create_if_missing = options.create_if_missing;
  so.error_if_exists = options.error_if_exists;
  so.env = std::move(env);
  SHAPEDB_ASSIGN_OR_RETURN(std::unique_ptr<storage::Store> store, storage::Store::Open(path, so));
  SHAPEDB_ASSIGN_OR_RETURN(storage::DatabaseMeta meta, store->ReadMeta(nullptr));
  storage::DescriptorConfig config;
  std::shared_ptr<const PcaSet> pca;
  SHAPEDB_RETURN_IF_ERROR(DatabaseImpl::LoadDerivedState(store.get(), options, &config, &pca).WithContext(path));
  return std::unique_ptr<Database>(
      new DatabaseImpl(path, options, std::move(store), meta.next_mesh_id, std::move(config), std::move(pca)));
}

DatabaseImpl::DatabaseImpl(std::string path, Options options, std::unique_ptr<storage::Store> store, MeshId next_id,
                           storage::DescriptorConfig config, std::shared_ptr<const PcaSet> pca)
    : path_(std::move(path)),
      options_(std::move(options)),
      store_(std::move(store)),
      config_(std::move(config)),
      next_id_(next_id),
      pca_(std::move(pca)) {}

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
  DescriptorOptions describe = config_.options;
  describe.sd = describe.hsd = describe.fsd = true;
  SHAPEDB_ASSIGN_OR_RETURN(p.description, Describe(mesh, describe));
  GlobalDescriptorOptions global;
  global.seed = config_.options.seed;
  global.sigma_voxels = config_.options.sigma_voxels;
  SHAPEDB_ASSIGN_OR_RETURN(p.global, DescribeGlobal(mesh, global));
  SHAPEDB_RETURN_IF_ERROR(Compress(&p, pca().get()));
  p.mesh = std::move(mesh);
  return p;
}

Result<MeshId> DatabaseImpl::Insert(const Mesh& mesh, const InsertOptions& options) {
  Mesh copy = mesh;
  SHAPEDB_ASSIGN_OR_RETURN(const std::uint64_t dropped,
                           ValidateMesh(copy, options.name.empty() ? "mesh" : options.name));
  SHAPEDB_ASSIGN_OR_RETURN(PreparedMesh p, Prepare(std::move(copy), dropped, nullptr, options));
  std::vector<PreparedMesh> one;
  one.push_back(std::move(p));
  SHAPEDB_ASSIGN_OR_RETURN(std::vector<MeshId> ids, CommitMeshes(std::move(one), options.write.sync));
  return ids.front();
}

Result<MeshId> DatabaseImpl::InsertFile(const std::string& path, const InsertOptions& options) {
  SHAPEDB_ASSIGN_OR_RETURN(ImportedMesh imported, ReadMeshFile(path, options_.read));
  InsertOptions o = options;
  if (o.name.empty()) o.name = std::filesystem::path(path).stem().string();
  if (o.source_path.empty()) o.source_path = path;
  SHAPEDB_RETURN_IF_ERROR(ValidateName(o.name, "mesh name").WithContext(path));
  SHAPEDB_ASSIGN_OR_RETURN(PreparedMesh p,
                           Prepare(std::move(imported.mesh), imported.info.dropped_degenerate, &imported.info, o));
  std::vector<PreparedMesh> one;
  one.push_back(std::move(p));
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

Status DatabaseImpl::EnsureClass(storage::Store::Batch* batch, const std::string& class_name,
                                 std::vector<std::string>* created) {
  if (class_name.empty()) return Status::OK();
  if (std::find(created->begin(), created->end(), class_name) != created->end()) return Status::OK();
  SHAPEDB_ASSIGN_OR_RETURN(std::optional<storage::ClassRecord> existing, store_->ReadClass(nullptr, class_name));
  if (existing) return Status::OK();
  SHAPEDB_ASSIGN_OR_RETURN(std::uint32_t order, NextClassOrder());
  batch->PutClass(storage::ClassRecord{class_name, "", order + static_cast<std::uint32_t>(created->size())});
  created->push_back(class_name);
  return Status::OK();
}

Result<std::vector<MeshId>> DatabaseImpl::CommitMeshes(std::vector<PreparedMesh> meshes, bool sync) {
  std::lock_guard<std::mutex> lock(write_mu_);
  const auto start = std::chrono::steady_clock::now();
  last_write_ = {};
  storage::Store::Batch batch;
  std::vector<MeshId> ids;
  std::vector<std::string> names_in_batch, created_classes;
  MeshId next = next_id_;
  const std::int64_t now = NowUnixMs();
  const std::shared_ptr<const PcaSet> bases = pca();
  for (PreparedMesh& p : meshes) {
    const MeshId id = next++;
    if (p.info.name.empty()) p.info.name = "mesh" + std::to_string(id);
    SHAPEDB_ASSIGN_OR_RETURN(std::optional<MeshId> taken, store_->LookupName(nullptr, p.info.name));
    if (taken || std::find(names_in_batch.begin(), names_in_batch.end(), p.info.name) != names_in_batch.end()) {
      return Status::AlreadyExists("a mesh named '" + p.info.name + "' already exists" +
                                   (taken ? " (id " + std::to_string(*taken) + ")" : ""));
    }
    names_in_batch.push_back(p.info.name);
    SHAPEDB_RETURN_IF_ERROR(EnsureClass(&batch, p.info.class_name, &created_classes));
    p.info.id = id;
    p.info.inserted_unix_ms = now;
    batch.PutMesh(p.info);
    batch.PutGeometry(id, p.mesh);
    batch.PutName(p.info.name, id);
    if (!p.info.class_name.empty()) batch.PutMember(p.info.class_name, id);
    SHAPEDB_RETURN_IF_ERROR(Compress(&p, bases.get()));  // only when the bases changed since Prepare
    AddDescriptorRecords(&batch, id, p, bases.get());
    ids.push_back(id);
  }
  SHAPEDB_ASSIGN_OR_RETURN(storage::DatabaseMeta meta, store_->ReadMeta(nullptr));
  meta.next_mesh_id = next;
  batch.PutMeta(meta);
  SHAPEDB_ASSIGN_OR_RETURN(MaintainedState * ms, Maintained());
  if (ms != nullptr) {
    SHAPEDB_RETURN_IF_ERROR(MaintainInsert(&batch, ms, meshes));
  } else {
    SHAPEDB_RETURN_IF_ERROR(MarkDistinctionStale(&batch));
  }
  SHAPEDB_RETURN_IF_ERROR(WriteMaintained(batch, sync, ms));
  next_id_ = next;
  last_write_.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return ids;
}

Status DatabaseImpl::Remove(MeshId id, const WriteOptions& options) {
  std::lock_guard<std::mutex> lock(write_mu_);
  const auto start = std::chrono::steady_clock::now();
  last_write_ = {};
  SHAPEDB_ASSIGN_OR_RETURN(MeshInfo info, store_->ReadMesh(nullptr, id));
  storage::Store::Batch batch;
  batch.DeleteMesh(id);
  batch.DeleteGeometry(id);
  batch.DeleteName(info.name);
  if (!info.class_name.empty()) batch.DeleteMember(info.class_name, id);
  DeleteDescriptorRecords(&batch, id);
  DeleteDistinctionRecords(&batch, id);
  SHAPEDB_ASSIGN_OR_RETURN(MaintainedState * ms, Maintained());
  if (ms != nullptr) {
    SHAPEDB_RETURN_IF_ERROR(MaintainRemove(&batch, ms, info));
  } else {
    SHAPEDB_RETURN_IF_ERROR(MarkDistinctionStale(&batch));
  }
  SHAPEDB_RETURN_IF_ERROR(WriteMaintained(batch, options.sync, ms));
  last_write_.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return Status::OK();
}

Status DatabaseImpl::SetClass(MeshId id, std::string_view class_name, const WriteOptions& options) {
  const std::string cls(class_name);
  if (!cls.empty()) SHAPEDB_RETURN_IF_ERROR(ValidateName(cls, "class name"));
  std::lock_guard<std::mutex> lock(write_mu_);
  const auto start = std::chrono::steady_clock::now();
  last_write_ = {};
  SHAPEDB_ASSIGN_OR_RETURN(MeshInfo info, store_->ReadMesh(nullptr, id));
  if (info.class_name == cls) return Status::OK();
  storage::Store::Batch batch;
  std::vector<std::string> created;
  SHAPEDB_RETURN_IF_ERROR(EnsureClass(&batch, cls, &created));
  if (!info.class_name.empty()) batch.DeleteMember(info.class_name, id);
  if (!cls.empty()) batch.PutMember(cls, id);
  SHAPEDB_ASSIGN_OR_RETURN(MaintainedState * ms, Maintained());
  if (ms != nullptr) {
    SHAPEDB_RETURN_IF_ERROR(MaintainSetClass(&batch, ms, info, cls));
  } else {
    SHAPEDB_RETURN_IF_ERROR(MarkDistinctionStale(&batch));
  }
  info.class_name = cls;
  batch.PutMesh(info);
  SHAPEDB_RETURN_IF_ERROR(WriteMaintained(batch, options.sync, ms));
  last_write_.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return Status::OK();
}

Result<MeshInfo> DatabaseImpl::Get(MeshId id) const { return store_->ReadMesh(nullptr, id); }

Result<Mesh> DatabaseImpl::GetGeometry(MeshId id) const {
  const auto snap = store_->GetSnapshot();
  SHAPEDB_RETURN_IF_ERROR(store_->ReadMesh(snap.get(), id).status());
  return store_->ReadGeometry(snap.get(), id);
}

Result<MeshId> DatabaseImpl::FindByName(std::string_view name) const {
  SHAPEDB_ASSIGN_OR_RETURN(std::optional<MeshId> id, store_->LookupName(nullptr, name));
  if (!id) return Status::NotFound("no mesh named '" + std::string(name) + "'");
  return *id;
}

Result<std::vector<MeshInfo>> DatabaseImpl::List() const {
  const auto snap = store_->GetSnapshot();
  std::vector<MeshInfo> out;
  SHAPEDB_RETURN_IF_ERROR(store_->ForEachMesh(snap.get(), [&](const MeshInfo& m) {
    out.push_back(m);
    return Status::OK();
  }));
  return out;
}

Result<std::vector<ClassInfo>> DatabaseImpl::Classes() const {
  const auto snap = store_->GetSnapshot();
  std::vector<std::pair<std::uint32_t, ClassInfo>> ordered;
  SHAPEDB_RETURN_IF_ERROR(store_->ForEachClass(snap.get(), [&](const storage::ClassRecord& c) {
    ClassInfo info{c.name, c.parent, 0};
    SHAPEDB_RETURN_IF_ERROR(store_->ForEachMember(snap.get(), c.name, [&](MeshId) {
      ++info.member_count;
      return Status::OK();
    }));
    ordered.emplace_back(c.order, std::move(info));
    return Status::OK();
  }));
  std::stable_sort(ordered.begin(), ordered.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  std::vector<ClassInfo> out;
  for (auto& [order, info] : ordered) out.push_back(std::move(info));
  return out;
}

Result<Classification> DatabaseImpl::GetClassification() const {
  const auto snap = store_->GetSnapshot();
  std::vector<std::pair<std::uint32_t, ClassNode>> ordered;
  SHAPEDB_RETURN_IF_ERROR(store_->ForEachClass(snap.get(), [&](const storage::ClassRecord& c) {
    ClassNode node{c.name, c.parent, {}};
    SHAPEDB_RETURN_IF_ERROR(store_->ForEachMember(snap.get(), c.name, [&](MeshId id) {
      SHAPEDB_ASSIGN_OR_RETURN(MeshInfo m, store_->ReadMesh(snap.get(), id));
      node.models.push_back(ModelIdOfName(m.name));
      return Status::OK();
    }));
    ordered.emplace_back(c.order, std::move(node));
    return Status::OK();
  }));
  std::stable_sort(ordered.begin(), ordered.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  Classification cla;
  for (auto& [order, node] : ordered) cla.classes.push_back(std::move(node));
  // Parents must precede children in a .cla; stored orders normally guarantee it, but a class
  // created later as a parent would not, so repair the order by a stable topological pass.
  std::vector<ClassNode> sorted;
  std::vector<bool> placed(cla.classes.size(), false);
  while (sorted.size() < cla.classes.size()) {
    const std::size_t before = sorted.size();
    for (std::size_t i = 0; i < cla.classes.size(); ++i) {
      if (placed[i]) continue;
      const std::string& parent = cla.classes[i].parent;
      if (parent.empty() ||
          std::any_of(sorted.begin(), sorted.end(), [&](const ClassNode& n) { return n.name == parent; })) {
        sorted.push_back(cla.classes[i]);
        placed[i] = true;
      }
    }
    if (sorted.size() == before) return Status::Corruption("stored class hierarchy has a cycle or a missing parent");
  }
  cla.classes = std::move(sorted);
  return cla;
}

Result<ClassificationReport> DatabaseImpl::ImportClassification(const Classification& cla,
                                                                const WriteOptions& options) {
  SHAPEDB_RETURN_IF_ERROR(ValidateClassification(cla));
  std::lock_guard<std::mutex> lock(write_mu_);
  storage::Store::Batch batch;
  // Drop the old hierarchy and memberships wholesale; the batch rewrites them.
  SHAPEDB_RETURN_IF_ERROR(
      store_->ForEachRaw(nullptr, storage::Family::kClasses, [&](std::string_view key, std::string_view) {
        batch.Delete(storage::Family::kClasses, key);
        return Status::OK();
      }));
  SHAPEDB_RETURN_IF_ERROR(
      store_->ForEachRaw(nullptr, storage::Family::kMembers, [&](std::string_view key, std::string_view) {
        batch.Delete(storage::Family::kMembers, key);
        return Status::OK();
      }));
  for (std::size_t i = 0; i < cla.classes.size(); ++i) {
    batch.PutClass(storage::ClassRecord{cla.classes[i].name, cla.classes[i].parent, static_cast<std::uint32_t>(i)});
  }
  std::unordered_map<MeshId, std::string> new_class;
  ClassificationReport report;
  for (const ClassNode& c : cla.classes) {
    for (const std::string& model : c.models) {
      SHAPEDB_ASSIGN_OR_RETURN(std::optional<MeshId> id, store_->LookupName(nullptr, model));
      if (!id) {
        SHAPEDB_ASSIGN_OR_RETURN(id, store_->LookupName(nullptr, "m" + model));
      }
      if (!id) {
        report.missing_models.push_back(model);
        continue;
      }
      new_class[*id] = c.name;
    }
  }
  SHAPEDB_RETURN_IF_ERROR(store_->ForEachMesh(nullptr, [&](const MeshInfo& m) {
    const auto it = new_class.find(m.id);
    const std::string cls = it == new_class.end() ? std::string() : it->second;
    if (cls.empty())
      ++report.unclassified;
    else {
      ++report.classified;
      batch.PutMember(cls, m.id);
    }
    if (cls != m.class_name) {
      MeshInfo updated = m;
      updated.class_name = cls;
      batch.PutMesh(updated);
    }
    return Status::OK();
  }));
  // A whole new classification is not maintained incrementally: distinction is stale until
  // the next build (which starts maintenance again when asked to).
  maintained_.reset();
  SHAPEDB_RETURN_IF_ERROR(MarkDistinctionStale(&batch));
  SHAPEDB_RETURN_IF_ERROR(store_->Write(batch, options.sync));
  return report;
}

Status DatabaseImpl::Check(CheckReport* report) const {
  CheckReport local;
  CheckReport& r = report ? *report : local;
  Status s = store_->Check(&r);
  if (!s.ok() && !s.IsCorruption()) return s;
  // The in-memory id counter must never fall behind the store, or an id could be reused.
  {
    std::lock_guard<std::mutex> lock(write_mu_);
    Result<storage::DatabaseMeta> meta = store_->ReadMeta(nullptr);
    if (meta.ok() && meta->next_mesh_id != next_id_) {
      r.problems.push_back("meta: next mesh id " + std::to_string(meta->next_mesh_id) +
                           " differs from the open database's " + std::to_string(next_id_));
    }
  }
  if (r.problems.empty()) return Status::OK();
  return Status::Corruption(std::to_string(r.problems.size()) + " problem(s) found, first: " + r.problems.front());
}

}  // namespace shapedb
