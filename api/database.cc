// Database::Open and the reading half of the facade: records, classes, descriptors, PCA and
// distinction state, heat maps, storage sizes and the checks.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <set>

#include "api/database_impl.h"
#include "api/descriptor_build.h"
#include "api/distinction_build.h"
#include "api/shards.h"
#include "api/wire.h"
#include "engine/distinction/metrics.h"
#include "engine/distinction/vertex_distinction.h"
#include "engine/mesh/readers.h"
#include "shapedb/fields.h"

namespace shapedb {
std::string ModelOfMeshName(const std::string& name) {
  if (name.size() > 1 && name[0] == 'm' &&
      std::all_of(name.begin() + 1, name.end(), [](char c) { return c >= '0' && c <= '9'; })) {
    return name.substr(1);
  }
  return name;
}

std::vector<std::string> MeshNamesOfModel(const std::string& model) { return {model, "m" + model}; }

// ---- the Database methods every implementation shares: made of the virtual ones ----

Result<QueryResult> Database::QueryFile(const std::string& path, const QueryOptions& options) const {
  SHAPEDB_ASSIGN_OR_RETURN(ImportedMesh m, ReadMeshFile(path, read_options()));
  return Query(m.mesh, options);
}

Result<ClassifyResult> Database::Classify(const Mesh& mesh, const QueryOptions& options) const {
  SHAPEDB_ASSIGN_OR_RETURN(QueryResult q, Query(mesh, options));
  return ClassifyMatches(std::move(q));
}

Result<ClassifyResult> Database::ClassifyById(MeshId id, const QueryOptions& options) const {
  SHAPEDB_ASSIGN_OR_RETURN(QueryResult q, QueryById(id, options));
  return ClassifyMatches(std::move(q));
}

Status Database::ExportHeatmap(MeshId id, double scale, const std::string& path) const {
  SHAPEDB_ASSIGN_OR_RETURN(const SurfaceDistinction d, GetSurfaceDistinction(id, scale));
  SHAPEDB_ASSIGN_OR_RETURN(const Mesh mesh, GetGeometry(id));
  return engine::WriteColoredPly(path, mesh, engine::HeatColors(d.vertex_scores));
}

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
  // A program that serves sharded databases opens every path as one.
  if (const ShardedOpener opener = CurrentShardedOpener()) return opener(path, options);
  if (IsShardedDatabase(path)) return ShardedDatabaseNeedsOpener(path);
  return DatabaseImpl::TEST_OpenOn(path, options, nullptr);
}

Result<std::unique_ptr<Database>> DatabaseImpl::TEST_OpenOn(const std::string& path, const Options& options,
                                                            std::shared_ptr<rocksdb::Env> env) {
  SHAPEDB_ASSIGN_OR_RETURN(std::unique_ptr<DatabaseImpl> db, OpenOn(path, options, std::move(env), LocalShards()));
  return std::unique_ptr<Database>(std::move(db));
}

namespace {

// A shard's write left pending by a failure, finished or dropped as the last commit says
// (api/shards.h): applied with its generation when that commit reached it, else dropped.
Status RecoverPending(storage::Store* store, const Shards::Committed& committed) {
  SHAPEDB_ASSIGN_OR_RETURN(std::optional<storage::Store::Pending> pending, store->ReadPending(nullptr));
  if (!pending) return Status::OK();
  storage::Store::Batch apply;
  if (pending->generation <= committed.generation) {
    apply = std::move(pending->batch);
    apply.PutAppliedGeneration(pending->generation);
  }
  apply.DeletePending();
  return store->Write(apply, /*sync=*/true);
}

}  // namespace

Result<std::unique_ptr<DatabaseImpl>> DatabaseImpl::OpenOn(const std::string& path, const Options& options,
                                                           std::shared_ptr<rocksdb::Env> env,
                                                           std::shared_ptr<Shards> shards) {
  storage::StoreOptions so;
  so.create_if_missing = options.create_if_missing;
  so.error_if_exists = options.error_if_exists;
  so.read_only = options.read_only;
  so.lock_wait_seconds = options.lock_wait_seconds;
  so.env = std::move(env);
  SHAPEDB_ASSIGN_OR_RETURN(std::unique_ptr<storage::Store> store, storage::Store::Open(path, so));
  SHAPEDB_ASSIGN_OR_RETURN(const Shards::Committed committed, shards->LastCommit());
  if (!shards->single() && !options.read_only) SHAPEDB_RETURN_IF_ERROR(RecoverPending(store.get(), committed));
  SHAPEDB_ASSIGN_OR_RETURN(storage::DatabaseMeta meta, store->ReadMeta(nullptr));
  if (!options.read_only && committed.next_id > meta.next_mesh_id) {
    // A database sharded by round 2 kept its id counter in the manifest, and its shards' own
    // counters behind it: the writer brings the shard's up to it once.
    meta.next_mesh_id = committed.next_id;
    storage::Store::Batch migrate;
    migrate.PutMeta(meta);
    SHAPEDB_RETURN_IF_ERROR(store->Write(migrate, /*sync=*/true));
  }
  storage::DescriptorConfig config;
  std::shared_ptr<const PcaSet> pca;
  SHAPEDB_RETURN_IF_ERROR(LoadDescriptorState(store.get(), options, &config, &pca).WithContext(path));
  return std::make_unique<DatabaseImpl>(path, options, std::move(store), meta.next_mesh_id, std::move(config),
                                        std::move(pca), std::move(shards));
}

Result<std::unique_ptr<Database>> OpenShard(const std::string& path, const Options& options,
                                            std::shared_ptr<Shards> shards) {
  Result<std::unique_ptr<DatabaseImpl>> db = DatabaseImpl::OpenOn(path, options, nullptr, shards);
  SHAPEDB_RETURN_IF_ERROR(shards->Agree(db.status().WithContext("shard " + std::to_string(shards->index()))));
  return std::unique_ptr<Database>(std::move(*db));
}

Result<std::uint64_t> AppliedGeneration(const Database& db) {
  const auto* impl = dynamic_cast<const DatabaseImpl*>(&db);
  if (impl == nullptr) return Status::InvalidArgument("not a shard of this library's databases");
  return impl->applied_generation();
}

Result<std::uint64_t> DatabaseImpl::applied_generation() const { return store_->ReadAppliedGeneration(nullptr); }

DatabaseImpl::DatabaseImpl(std::string path, Options options, std::unique_ptr<storage::Store> store, MeshId next_id,
                           storage::DescriptorConfig config, std::shared_ptr<const PcaSet> pca,
                           std::shared_ptr<Shards> shards)
    : path_(std::move(path)),
      options_(std::move(options)),
      shards_(std::move(shards)),
      store_(std::move(store)),
      config_(std::move(config)),
      pca_(std::move(pca)),
      features_(store_.get(), &config_),
      checker_(store_.get(), &config_),
      next_id_(next_id),
      maintained_(store_.get(), &config_, shards_) {}

DatabaseImpl::~DatabaseImpl() = default;

Status DatabaseImpl::Writable() const {
  if (!options_.read_only) return Status::OK();
  return Status::NotSupported(path_ + ": opened read-only; writes go through the database's writer");
}

Status DatabaseImpl::Refresh() {
  if (!options_.read_only) return Status::OK();
  std::lock_guard<std::mutex> lock(refresh_mu_);
  SHAPEDB_RETURN_IF_ERROR(store_->Refresh());
  // A build by the writer may have fitted new PCA bases, which queries from geometry compress
  // with; the feature index notices new data by itself (its cache is keyed by the sequence).
  storage::DescriptorConfig config;
  std::shared_ptr<const PcaSet> pca;
  SHAPEDB_RETURN_IF_ERROR(LoadDescriptorState(store_.get(), options_, &config, &pca).WithContext(path_));
  pca_.Publish(std::move(pca));
  // The id counter the checks compare with the stored one.
  SHAPEDB_ASSIGN_OR_RETURN(const storage::DatabaseMeta meta, store_->ReadMeta(nullptr));
  std::lock_guard<std::mutex> write_lock(write_mu_);
  next_id_ = meta.next_mesh_id;
  return Status::OK();
}

WriteStats DatabaseImpl::TEST_last_write() const {
  std::lock_guard<std::mutex> lock(write_mu_);
  return last_write_;
}

MaintainedDistinction::Memory DatabaseImpl::TEST_maintained_memory() const {
  std::lock_guard<std::mutex> lock(write_mu_);
  return maintained_.MemoryUse();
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

Result<std::vector<MeshInfo>> DatabaseImpl::List(const ListOptions& options) const {
  SHAPEDB_RETURN_IF_ERROR(fields::Validate(options));
  const auto snap = store_->GetSnapshot();
  std::set<std::string, std::less<>> classes;
  if (!options.class_name.empty()) {
    SHAPEDB_ASSIGN_OR_RETURN(const std::vector<std::string> subtree, ClassSubtreeAt(*snap, options.class_name));
    classes.insert(subtree.begin(), subtree.end());
  }
  std::vector<MeshInfo> out;
  SHAPEDB_RETURN_IF_ERROR(store_->ForEachMesh(snap.get(), [&](const MeshInfo& m) {
    if (m.id <= options.after || (options.limit && out.size() >= *options.limit)) return Status::OK();
    if (!classes.empty() && !classes.contains(m.class_name)) return Status::OK();
    out.push_back(m);
    return Status::OK();
  }));
  return out;
}

Result<std::vector<std::string>> DatabaseImpl::ClassSubtreeAt(const storage::Store::Snapshot& snap,
                                                              std::string_view root) const {
  std::vector<ClassInfo> classes;
  SHAPEDB_RETURN_IF_ERROR(store_->ForEachClass(&snap, [&](const storage::ClassRecord& c) {
    classes.push_back(ClassInfo{c.name, c.parent, 0});
    return Status::OK();
  }));
  return ClassSubtree(classes, root);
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
      node.models.push_back(ModelOfMeshName(m.name));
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

Result<StoredDescriptors> DatabaseImpl::GetDescriptors(MeshId id) const {
  const auto snap = store_->GetSnapshot();
  SHAPEDB_RETURN_IF_ERROR(store_->ReadMesh(snap.get(), id).status());
  StoredDescriptors out;
  SHAPEDB_ASSIGN_OR_RETURN(storage::SampleRecord samples, store_->ReadSamples(snap.get(), id));
  out.positions = std::move(samples.positions);
  out.normals = std::move(samples.normals);
  out.mean_distance = samples.mean_distance;
  out.radius = samples.radius;
  out.scales = config_.options.scales;
  SHAPEDB_ASSIGN_OR_RETURN(std::optional<storage::PcaState> stored_state, store_->ReadPcaState(snap.get()));
  const storage::PcaState state = stored_state.value_or(storage::PcaState{});
  for (std::size_t k = 0; k < out.scales.size(); ++k) {
    const auto scale = static_cast<std::uint8_t>(k);
    SHAPEDB_ASSIGN_OR_RETURN(storage::DescriptorBlock hsd,
                             store_->ReadDescriptor(snap.get(), storage::DescriptorKind::kRawHsd, scale, id));
    out.sd.push_back(SdOfHsd(hsd.values));
    out.hsd.push_back(std::move(hsd.values));
    if (!state.complete) continue;
    for (DescriptorType t : {DescriptorType::kSd, DescriptorType::kHsd, DescriptorType::kFsd}) {
      SHAPEDB_ASSIGN_OR_RETURN(storage::DescriptorBlock c,
                               store_->ReadDescriptor(snap.get(), storage::PcaKind(t), scale, id));
      out.compressed[static_cast<int>(t)].push_back(std::move(c.values));
    }
  }
  if (state.complete) out.pca_generation = state.generation;
  const auto global = [&](storage::DescriptorKind kind) -> Result<Eigen::VectorXf> {
    SHAPEDB_ASSIGN_OR_RETURN(storage::DescriptorBlock b, store_->ReadDescriptor(snap.get(), kind, 0, id));
    return Eigen::VectorXf(b.values.row(0).transpose());
  };
  SHAPEDB_ASSIGN_OR_RETURN(out.ghsd, global(storage::DescriptorKind::kGhsd));
  SHAPEDB_ASSIGN_OR_RETURN(out.d2, global(storage::DescriptorKind::kD2));
  SHAPEDB_ASSIGN_OR_RETURN(out.shells, global(storage::DescriptorKind::kShells));
  return out;
}

Result<PcaInfo> DatabaseImpl::GetPcaInfo() const {
  const std::shared_ptr<const PcaSet> set = pca_.Get();
  PcaInfo info;
  info.generation = set->state.generation;
  info.complete = set->state.complete;
  for (const auto& [key, rec] : set->bases) {
    PcaBasisInfo b;
    b.type = rec.type;
    b.scale = config_.options.scales.at(rec.scale_index);
    b.input_dim = rec.model.input_dim();
    b.output_dim = rec.model.output_dim();
    b.explained_variance = rec.model.total_variance > 0 ? rec.model.variances.sum() / rec.model.total_variance : 0;
    b.fitted_rows = rec.fitted_rows;
    b.fitted_meshes = rec.fitted_meshes;
    info.bases.push_back(b);
  }
  return info;
}

Result<MeshDistinction> DatabaseImpl::GetDistinction(MeshId id) const {
  const auto snap = store_->GetSnapshot();
  // Every shard of a sharded database answers (the mesh's owner returns): scores kept as gains
  // are normalized by their class's size over every shard, counted before anything may fail
  // on one shard only.
  Result<std::optional<storage::DistinctionState>> read = store_->ReadDistinctionState(snap.get());
  SHAPEDB_RETURN_IF_ERROR(shards_->Agree(read.status()));
  const std::optional<storage::DistinctionState> state = std::move(*read);
  std::map<std::string, int> class_sizes;
  engine::DistinctionMetric metric = engine::DistinctionMetric::kDcg;
  if (state && state->score_gains) {
    SHAPEDB_ASSIGN_OR_RETURN(class_sizes, DistinctionClassSizes(*store_, snap.get(), *state, *shards_));
    SHAPEDB_ASSIGN_OR_RETURN(metric, engine::ParseMetric(state->metric));
  }
  SHAPEDB_ASSIGN_OR_RETURN(const MeshInfo mesh, store_->ReadMesh(snap.get(), id));
  MeshDistinction out;
  if (state) {
    SHAPEDB_ASSIGN_OR_RETURN(out.distinction_class, DistinctionClassOf(*store_, snap.get(), *state, mesh));
  }
  const auto size = class_sizes.find(out.distinction_class);
  for (std::size_t k = 0; k < config_.options.scales.size(); ++k) {
    const auto scale = static_cast<std::uint8_t>(k);
    SHAPEDB_ASSIGN_OR_RETURN(std::optional<storage::DistinctionRecord> d,
                             store_->ReadDistinction(snap.get(), scale, id));
    SHAPEDB_ASSIGN_OR_RETURN(std::optional<storage::RtdRecord> r, store_->ReadRtd(snap.get(), scale, id));
    SHAPEDB_ASSIGN_OR_RETURN(std::optional<storage::FeatureRecord> f, store_->ReadFeatures(snap.get(), scale, id));
    if (!d || !r || !f) return Status::NotFound("mesh " + std::to_string(id) + " has no distinction yet (run build)");
    ScaleDistinction s;
    s.scale = config_.options.scales[k];
    s.scores = std::move(d->scores);
    if (state && state->score_gains) {
      // Kept as gains: each over the ideal of its class's size now (0 for a class of one).
      const int n = size == class_sizes.end() ? 0 : size->second;
      for (float& score : s.scores) {
        if (!std::isnan(score)) score = static_cast<float>(engine::NormalizeGain(metric, score, n));
      }
    }
    s.likelihood = std::move(d->likelihood);
    s.predicted = std::move(d->predicted);
    s.selected = std::move(f->indices);
    s.selected_by_prediction = f->by_prediction;
    s.rtd_ranks = r->ranks;
    const auto cols = static_cast<Eigen::Index>(r->ranks.size());
    s.rtd = Eigen::Map<const DescriptorMatrix>(r->distances.data(),
                                               static_cast<Eigen::Index>(r->distances.size()) / cols, cols);
    out.generation = d->generation;
    out.scales.push_back(std::move(s));
  }
  return out;
}

Result<DistinctionInfo> DatabaseImpl::GetDistinctionInfo() const {
  DistinctionInfo info;
  SHAPEDB_ASSIGN_OR_RETURN(std::optional<storage::DistinctionState> s, store_->ReadDistinctionState(nullptr));
  // Never built: what a first build would compute distinction on.
  info.descriptor = BuildDescriptor(BuildOptions{}, config_, s);
  if (!s) return info;
  info.generation = s->generation;
  info.complete = s->complete;
  info.metric = s->metric;
  info.truncation = static_cast<int>(s->truncation);
  info.classified_meshes = s->classified_meshes;
  info.unsupervised = s->unsupervised();
  info.pseudo_classes = static_cast<std::uint64_t>(s->pseudo_classes.rows());
  info.predicted_classes = static_cast<std::uint64_t>(s->predicted_classes.size());
  info.seconds = s->seconds;
  info.maintained = s->maintained;
  info.approximate_lists = s->approximate_lists();
  info.descriptor = static_cast<DescriptorType>(s->descriptor_type);
  info.load_seconds = maintained_.load_seconds();
  return info;
}

Result<std::vector<StorageItem>> DatabaseImpl::MeshStorage(MeshId id) const {
  const auto snap = store_->GetSnapshot();
  SHAPEDB_ASSIGN_OR_RETURN(MeshInfo info, store_->ReadMesh(snap.get(), id));
  return store_->MeshStorage(snap.get(), info, config_.options.scales.size());
}

Status DatabaseImpl::Backup(const std::string& dir) const {
  SHAPEDB_RETURN_IF_ERROR(Writable());
  if (dir.empty()) return Status::InvalidArgument("backup: no directory given");
  // Under the writer lock, so the copy is of one committed write, never of a build's middle
  // step between two batches that belong together (readers are not blocked).
  std::lock_guard<std::mutex> lock(write_mu_);
  return store_->Checkpoint(dir);
}

Status DatabaseImpl::Compact() {
  SHAPEDB_RETURN_IF_ERROR(Writable());
  std::lock_guard<std::mutex> lock(write_mu_);
  return store_->CompactAll();
}

Result<std::vector<std::string>> ClassSubtree(const std::vector<ClassInfo>& classes, std::string_view root) {
  std::vector<std::string> out;
  for (const ClassInfo& c : classes) {
    if (c.name == root) out.push_back(c.name);
  }
  if (out.empty()) return Status::NotFound("no class named '" + std::string(root) + "'");
  // Parents may come after their children in a hand-made hierarchy: repeat until no class
  // joins, each pass adding the children of classes already in.
  std::vector<char> in(classes.size(), 0);
  for (std::size_t i = 0; i < classes.size(); ++i) in[i] = classes[i].name == root;
  for (bool grew = true; grew;) {
    grew = false;
    for (std::size_t i = 0; i < classes.size(); ++i) {
      if (in[i] || classes[i].parent.empty()) continue;
      for (std::size_t j = 0; j < classes.size(); ++j) {
        if (in[j] && classes[j].name == classes[i].parent) {
          in[i] = 1;
          grew = true;
          break;
        }
      }
    }
  }
  for (std::size_t i = 0; i < classes.size(); ++i) {
    if (in[i] && classes[i].name != root) out.push_back(classes[i].name);
  }
  return out;
}

Status DatabaseImpl::Check(CheckReport* report) const { return RunChecks(/*deep=*/false, report); }

Status DatabaseImpl::CheckDeep(CheckReport* report) const { return RunChecks(/*deep=*/true, report); }

Status DatabaseImpl::RunChecks(bool deep, CheckReport* report) const {
  CheckReport local;
  CheckReport& r = report ? *report : local;
  if (!shards_->single()) return RunShardChecks(deep, &r);
  SHAPEDB_RETURN_IF_ERROR(checker_.CheckStore(&r));
  {
    std::lock_guard<std::mutex> lock(write_mu_);
    SHAPEDB_RETURN_IF_ERROR(checker_.CheckIdCounter(next_id_, &r));
  }
  if (deep) SHAPEDB_RETURN_IF_ERROR(checker_.CheckDistinction(&r, *shards_, options_.min_list_recall));
  return Checker::Verdict(r);
}

Status DatabaseImpl::RunShardChecks(bool deep, CheckReport* report) const {
  const std::string shard = "shard " + std::to_string(shards_->index());
  // Every mesh here is one whose id maps here, below the id counter.
  std::vector<std::string> problems;
  std::vector<MeshId> own;
  MeshId next = 0;
  {
    std::lock_guard<std::mutex> lock(write_mu_);
    next = next_id_;
  }
  SHAPEDB_RETURN_IF_ERROR(shards_->Agree(store_->ForEachMesh(nullptr, [&](const MeshInfo& m) {
    own.push_back(m.id);
    if (!shards_->Owns(m.id)) {
      problems.push_back("mesh " + std::to_string(m.id) + " is on " + shard + ", its id maps to shard " +
                         std::to_string(shards_->OwnerOf(m.id)));
    }
    if (m.id >= next) {
      problems.push_back("mesh " + std::to_string(m.id) + " on " + shard + " is at or past the id counter " +
                         std::to_string(next));
    }
    return Status::OK();
  })));
  // The other shards' meshes, which this shard's R-lists may name.
  std::vector<MeshId> elsewhere;
  {
    ByteWriter w;
    w.PutVector(own);
    SHAPEDB_RETURN_IF_ERROR(ForEachPart(shards_->AllGather(w.Take()), [&](std::size_t s, ByteReader& in) -> Status {
      std::vector<MeshId> ids;
      SHAPEDB_RETURN_IF_ERROR(in.GetVector(&ids));
      if (s != shards_->index()) elsewhere.insert(elsewhere.end(), ids.begin(), ids.end());
      return Status::OK();
    }));
    std::sort(elsewhere.begin(), elsewhere.end());
  }
  CheckReport mine;
  const Status checked =
      store_->Check(&mine, [&](MeshId id) { return std::binary_search(elsewhere.begin(), elsewhere.end(), id); });
  Result<std::string> replicated = store_->ReplicatedDigest(nullptr);
  Status io = !checked.ok() && !checked.IsCorruption() ? checked : replicated.status();
  if (io.ok()) {
    std::lock_guard<std::mutex> lock(write_mu_);
    io = checker_.CheckIdCounter(next_id_, &mine);
  }
  SHAPEDB_RETURN_IF_ERROR(shards_->Agree(io));
  if (deep) SHAPEDB_RETURN_IF_ERROR(checker_.CheckDistinction(&mine, *shards_, options_.min_list_recall));
  // Shard 0 gathers every shard's report, and compares what they hold alike.
  ByteWriter w;
  w.Put(mine.meshes);
  w.Put(mine.records);
  w.Put(mine.deep_records);
  w.Put<std::uint8_t>(mine.deep_recomputed ? 1 : 0);
  mine.problems.insert(mine.problems.end(), problems.begin(), problems.end());
  w.Put<std::uint64_t>(mine.problems.size());
  for (const std::string& p : mine.problems) w.PutString(p);
  w.PutString(*replicated);
  const std::vector<std::string> parts = shards_->Gather(w.Take(), 0);
  *report = CheckReport();
  report->classes = mine.classes;  // every shard holds every class
  report->deep = deep;
  if (shards_->index() != 0) return Checker::Verdict(mine);
  std::string first;
  bool recomputed = deep;
  SHAPEDB_RETURN_IF_ERROR(ForEachPart(parts, [&](std::size_t s, ByteReader& in) -> Status {
    std::uint64_t meshes = 0, records = 0, deep_records = 0, n = 0;
    std::uint8_t was = 0;
    SHAPEDB_RETURN_IF_ERROR(in.Get(&meshes));
    SHAPEDB_RETURN_IF_ERROR(in.Get(&records));
    SHAPEDB_RETURN_IF_ERROR(in.Get(&deep_records));
    SHAPEDB_RETURN_IF_ERROR(in.Get(&was));
    SHAPEDB_RETURN_IF_ERROR(in.Get(&n));
    report->meshes += meshes;
    report->records += records;
    report->deep_records += deep_records;
    recomputed = recomputed && was != 0;
    for (std::uint64_t i = 0; i < n; ++i) {
      std::string p;
      SHAPEDB_RETURN_IF_ERROR(in.GetString(&p));
      report->problems.push_back("shard " + std::to_string(s) + ": " + p);
    }
    std::string digest;
    SHAPEDB_RETURN_IF_ERROR(in.GetString(&digest));
    if (s == 0) first = std::move(digest);
    if (s != 0 && digest != first) {
      report->problems.push_back(
          "shard " + std::to_string(s) +
          " holds other classes, PCA bases, likelihood models or distinction state than shard 0");
    }
    return Status::OK();
  }));
  report->deep_recomputed = recomputed;
  return Checker::Verdict(*report);
}

}  // namespace shapedb
