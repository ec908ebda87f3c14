#include "mpi/sharded_database.h"

#include <algorithm>
#include <filesystem>
#include <map>
#include <memory>
#include <mutex>
#include <type_traits>

#include "mpi/message.h"
#include "shapedb/database.h"

namespace shapedb::mpi {
namespace {

namespace fs = std::filesystem;

// What rank 0 asks every rank to do.
enum class Op : std::uint8_t {
  kOpen,
  kClose,
  kExit,
  kInsert,
  kInsertFile,
  kRemove,
  kSetClass,
  kImportClassification,
  kImportCollection,
  kImportFolder,
  kBuild,
  kGet,
  kGetGeometry,
  kFindByName,
  kList,
  kClasses,
  kGetDescriptors,
  kGetDistinction,
  kMeshStorage,
  kQuery,
  kQueryById,
  kCheck,
  kCheckDeep,
  kBackup,
  kCompact,
  kRefresh,
};

// One call at a time over the ranks, whichever database and thread makes it.
std::mutex& CallMutex() {
  static std::mutex mu;
  return mu;
}

// Opens this rank's shard of the sharded database in `dir` (every rank at once), without the
// reader's check that every shard shows the same commit.
Result<std::unique_ptr<Database>> OpenShardOnRank(const Comm& comm, const std::string& dir, const Options& options) {
  Result<ShardManifest> manifest = ReadManifest(dir);
  bool create = false;
  Status checked = Status::OK();
  if (manifest.status().IsNotFound()) {
    std::error_code ec;
    if (fs::exists(dir, ec) && !fs::is_empty(dir, ec)) {
      checked = Status::InvalidArgument(dir + ": not a sharded database (no manifest.json), and not empty");
    } else if (!options.create_if_missing || options.read_only) {
      checked = Status::NotFound(dir + ": no sharded database here (its manifest.json is missing)");
    } else {
      create = true;
      manifest = ShardManifest{};
      manifest->shards = static_cast<std::uint32_t>(comm.size());
    }
  } else if (!manifest.ok()) {
    checked = manifest.status();
  } else if (options.error_if_exists) {
    checked = Status::AlreadyExists(dir + ": a sharded database is already there");
  } else if (manifest->shards != static_cast<std::uint32_t>(comm.size())) {
    checked = Status::InvalidArgument(dir + " has " + std::to_string(manifest->shards) +
                                      " shards: run it with mpirun -np " + std::to_string(manifest->shards) +
                                      " (this run has " + std::to_string(comm.size()) + " ranks)");
  }
  SHAPEDB_RETURN_IF_ERROR(comm.Agree(checked));
  if (create) {
    std::error_code ec;
    fs::create_directories(dir, ec);
    SHAPEDB_RETURN_IF_ERROR(comm.Agree(ec ? Status::IOError(dir + ": " + ec.message()) : Status::OK()));
  }
  auto shards = std::make_shared<MpiShards>(comm, dir, *manifest);
  SHAPEDB_ASSIGN_OR_RETURN(std::unique_ptr<Database> db,
                           OpenShard(ShardPath(dir, static_cast<std::uint32_t>(comm.rank())), options, shards));
  // The manifest last: a folder without one holds no database yet.
  if (create) SHAPEDB_RETURN_IF_ERROR(comm.Agree(comm.rank() == 0 ? WriteManifest(dir, *manifest) : Status::OK()));
  return db;
}

// After a reader's open or refresh: every shard shows the state of the same commit (a reader
// that caught a write between its shards' commits would pair one shard's state with another's
// older one).
Status SameCommitEverywhere(const Comm& comm, const Database& db) {
  const Result<std::uint64_t> applied = AppliedGeneration(db);
  SHAPEDB_RETURN_IF_ERROR(comm.Agree(applied.status()));
  const std::vector<std::string> all = comm.AllGather(Pack(*applied));
  for (const std::string& theirs : all) {
    if (theirs != all.front()) {
      return Status::FailedPrecondition(
          "the shards hold different commits (a write is being committed): refresh or open again");
    }
  }
  return Status::OK();
}

// Opens this rank's shard (every rank at once). A reader that finds the shards at different
// commits, when no writer holds them (a write that a failure left half applied), opens them
// once as their writer, which finishes or drops the write, then reads.
Result<std::unique_ptr<Database>> OpenOnRank(const Comm& comm, const std::string& dir, const Options& options) {
  Result<std::unique_ptr<Database>> db = OpenShardOnRank(comm, dir, options);
  if (!db.ok() || !options.read_only) return db;
  const Status same = SameCommitEverywhere(comm, **db);
  if (same.ok()) return db;
  db->reset();
  Options writer = options;
  writer.read_only = false;
  writer.create_if_missing = false;
  writer.lock_wait_seconds = 0;
  Result<std::unique_ptr<Database>> recovered = OpenShardOnRank(comm, dir, writer);
  if (!recovered.ok()) return same;  // a writer is at work: its commit will be whole
  recovered->reset();
  SHAPEDB_ASSIGN_OR_RETURN(std::unique_ptr<Database> again, OpenShardOnRank(comm, dir, options));
  SHAPEDB_RETURN_IF_ERROR(SameCommitEverywhere(comm, *again));
  return again;
}

// Runs one call on this rank's shard: the same function on every rank. Returns the result as a
// message (for Check: its status and report). `progress` is the caller's callback (rank 0's;
// callbacks do not travel).
std::string Execute(const Comm& comm, Database& db, const std::string& dir, Op op, const std::string& args,
                    const ProgressCallback& progress = nullptr) {
  const auto unpacked = [](const Status& s) { return PackStatus(s); };
  switch (op) {
    case Op::kInsert: {
      Mesh mesh;
      InsertOptions o;
      if (Status s = Unpack(args, &mesh, &o); !s.ok()) return unpacked(s);
      return PackResult(db.Insert(mesh, o));
    }
    case Op::kInsertFile: {
      std::string path;
      InsertOptions o;
      if (Status s = Unpack(args, &path, &o); !s.ok()) return unpacked(s);
      return PackResult(db.InsertFile(path, o));
    }
    case Op::kRemove: {
      MeshId id = 0;
      WriteOptions o;
      if (Status s = Unpack(args, &id, &o); !s.ok()) return unpacked(s);
      return PackStatus(db.Remove(id, o));
    }
    case Op::kSetClass: {
      MeshId id = 0;
      std::string cls;
      SetClassOptions o;
      if (Status s = Unpack(args, &id, &cls, &o); !s.ok()) return unpacked(s);
      return PackStatus(db.SetClass(id, cls, o));
    }
    case Op::kImportClassification: {
      Classification cla;
      ImportClassificationOptions o;
      if (Status s = Unpack(args, &cla, &o); !s.ok()) return unpacked(s);
      return PackResult(db.ImportClassification(cla, o));
    }
    case Op::kImportCollection: {
      std::string cla, models;
      ImportOptions o;
      if (Status s = Unpack(args, &cla, &models, &o); !s.ok()) return unpacked(s);
      o.progress = progress;
      return PackResult(db.ImportCollection(cla, models, o));
    }
    case Op::kImportFolder: {
      std::string folder;
      ImportFolderOptions o;
      if (Status s = Unpack(args, &folder, &o); !s.ok()) return unpacked(s);
      o.import.progress = progress;
      return PackResult(db.ImportFolder(folder, o));
    }
    case Op::kBuild: {
      BuildOptions o;
      if (Status s = Unpack(args, &o); !s.ok()) return unpacked(s);
      o.progress = progress;
      return PackResult(db.Build(o));
    }
    case Op::kGet:
    case Op::kGetGeometry:
    case Op::kGetDescriptors:
    case Op::kGetDistinction:
    case Op::kMeshStorage: {
      MeshId id = 0;
      if (Status s = Unpack(args, &id); !s.ok()) return unpacked(s);
      if (op == Op::kGet) return PackResult(db.Get(id));
      if (op == Op::kGetGeometry) return PackResult(db.GetGeometry(id));
      if (op == Op::kGetDescriptors) return PackResult(db.GetDescriptors(id));
      if (op == Op::kGetDistinction) return PackResult(db.GetDistinction(id));
      return PackResult(db.MeshStorage(id));
    }
    case Op::kFindByName: {
      std::string name;
      if (Status s = Unpack(args, &name); !s.ok()) return unpacked(s);
      return PackResult(db.FindByName(name));
    }
    case Op::kList: {
      ListOptions o;
      if (Status s = Unpack(args, &o); !s.ok()) return unpacked(s);
      return PackResult(db.List(o));
    }
    case Op::kClasses: return PackResult(db.Classes());
    case Op::kQuery: {
      Mesh mesh;
      QueryOptions o;
      if (Status s = Unpack(args, &mesh, &o); !s.ok()) return unpacked(s);
      return PackResult(db.Query(mesh, o));
    }
    case Op::kQueryById: {
      MeshId id = 0;
      QueryOptions o;
      if (Status s = Unpack(args, &id, &o); !s.ok()) return unpacked(s);
      return PackResult(db.QueryById(id, o));
    }
    case Op::kCheck:
    case Op::kCheckDeep: {
      CheckReport report;
      const Status s = op == Op::kCheck ? db.Check(&report) : db.CheckDeep(&report);
      return Pack(s, report);
    }
    case Op::kBackup: {
      std::string to;
      if (Status s = Unpack(args, &to); !s.ok()) return unpacked(s);
      // Each shard into its own folder of the copy, then the manifest: the copy is a sharded
      // database of the same shards at the same commit.
      std::error_code ec;
      fs::create_directories(to, ec);
      Status s = comm.Agree(ec ? Status::IOError(to + ": " + ec.message()) : Status::OK());
      if (s.ok()) s = comm.Agree(db.Backup(ShardPath(to, static_cast<std::uint32_t>(comm.rank()))));
      if (s.ok()) {
        Result<ShardManifest> m = ReadManifest(dir);
        s = comm.Agree(comm.rank() != 0 ? Status::OK() : m.ok() ? WriteManifest(to, *m) : m.status());
      }
      return PackStatus(s);
    }
    case Op::kCompact: return PackStatus(comm.Agree(db.Compact()));
    case Op::kRefresh: {
      Status s = comm.Agree(db.Refresh());
      if (s.ok()) s = SameCommitEverywhere(comm, db);
      return PackStatus(s);
    }
    case Op::kOpen:
    case Op::kClose:
    case Op::kExit: break;
  }
  return PackStatus(Status::Internal("a call of no known kind"));
}

class ShardedDatabase final : public Database {
 public:
  ShardedDatabase(const Comm& comm, std::uint64_t handle, std::string dir, std::unique_ptr<Database> shard)
      : comm_(comm), handle_(handle), dir_(std::move(dir)), shard_(std::move(shard)) {}
  ~ShardedDatabase() override { (void)Run(Op::kClose, std::string()); }

  Result<MeshId> Insert(const Mesh& mesh, const InsertOptions& options) override {
    return First<MeshId>(Op::kInsert, Pack(mesh, options));
  }
  Result<MeshId> InsertFile(const std::string& path, const InsertOptions& options) override {
    return First<MeshId>(Op::kInsertFile, Pack(path, options));
  }
  Status Remove(MeshId id, const WriteOptions& options) override {
    return UnpackStatus(Run(Op::kRemove, Pack(id, options)).front());
  }
  Status SetClass(MeshId id, std::string_view class_name, const SetClassOptions& options) override {
    return UnpackStatus(Run(Op::kSetClass, Pack(id, std::string(class_name), options)).front());
  }
  Result<ClassificationReport> ImportClassification(const Classification& cla,
                                                    const ImportClassificationOptions& options) override {
    return First<ClassificationReport>(Op::kImportClassification, Pack(cla, options));
  }
  Result<ImportReport> ImportCollection(const std::string& cla_path, const std::string& model_dir,
                                        const ImportOptions& options) override {
    return WithProgress<ImportReport>(Op::kImportCollection, Pack(cla_path, model_dir, options), options.progress);
  }
  Result<ImportReport> ImportFolder(const std::string& folder, const ImportFolderOptions& options) override {
    return WithProgress<ImportReport>(Op::kImportFolder, Pack(folder, options), options.import.progress);
  }
  Result<BuildReport> Build(const BuildOptions& options) override {
    return WithProgress<BuildReport>(Op::kBuild, Pack(options), options.progress);
  }

  // One mesh's records: from the shard that holds it.
  Result<MeshInfo> Get(MeshId id) const override { return OfOwner<MeshInfo>(Op::kGet, id); }
  Result<Mesh> GetGeometry(MeshId id) const override { return OfOwner<Mesh>(Op::kGetGeometry, id); }
  Result<StoredDescriptors> GetDescriptors(MeshId id) const override {
    return OfOwner<StoredDescriptors>(Op::kGetDescriptors, id);
  }
  Result<MeshDistinction> GetDistinction(MeshId id) const override {
    return OfOwner<MeshDistinction>(Op::kGetDistinction, id);
  }
  Result<std::vector<StorageItem>> MeshStorage(MeshId id) const override {
    return OfOwner<std::vector<StorageItem>>(Op::kMeshStorage, id);
  }
  // A name is on the shard of its mesh.
  Result<MeshId> FindByName(std::string_view name) const override {
    const std::vector<std::string> parts = Run(Op::kFindByName, Pack(std::string(name)));
    for (const std::string& part : parts) {
      Result<MeshId> id = UnpackResult<MeshId>(part);
      if (id.ok() || !id.status().IsNotFound()) return id;
    }
    return UnpackResult<MeshId>(parts.front());
  }
  // Every shard's first `limit` meshes after `after`: the first `limit` of all are among them.
  Result<std::vector<MeshInfo>> List(const ListOptions& options) const override {
    std::vector<MeshInfo> all;
    for (const std::string& part : Run(Op::kList, Pack(options))) {
      SHAPEDB_ASSIGN_OR_RETURN(std::vector<MeshInfo> some, UnpackResult<std::vector<MeshInfo>>(part));
      all.insert(all.end(), std::make_move_iterator(some.begin()), std::make_move_iterator(some.end()));
    }
    std::sort(all.begin(), all.end(), [](const MeshInfo& a, const MeshInfo& b) { return a.id < b.id; });
    if (options.limit && all.size() > *options.limit) all.resize(*options.limit);
    return all;
  }
  // Every shard holds every class and counts its own members.
  Result<std::vector<ClassInfo>> Classes() const override {
    std::vector<ClassInfo> sum;
    for (const std::string& part : Run(Op::kClasses, std::string())) {
      SHAPEDB_ASSIGN_OR_RETURN(std::vector<ClassInfo> some, UnpackResult<std::vector<ClassInfo>>(part));
      if (sum.empty()) {
        sum = std::move(some);
        continue;
      }
      if (some.size() != sum.size()) return Status::Corruption("the shards hold different classes");
      for (std::size_t i = 0; i < sum.size(); ++i) sum[i].member_count += some[i].member_count;
    }
    return sum;
  }
  // The hierarchy (every shard's alike) with each class's models in id order over all shards.
  Result<Classification> GetClassification() const override {
    Result<Classification> cla = Local([&] { return shard_->GetClassification(); });
    SHAPEDB_RETURN_IF_ERROR(cla.status());
    SHAPEDB_ASSIGN_OR_RETURN(const std::vector<MeshInfo> meshes, List(ListOptions{}));
    std::map<std::string, std::size_t> at;
    for (std::size_t i = 0; i < cla->classes.size(); ++i) {
      cla->classes[i].models.clear();
      at.emplace(cla->classes[i].name, i);
    }
    for (const MeshInfo& m : meshes) {
      const auto it = at.find(m.class_name);
      if (it != at.end()) cla->classes[it->second].models.push_back(ModelOfMeshName(m.name));
    }
    return cla;
  }
  // What every shard holds alike: rank 0's.
  const DescriptorOptions& descriptor_config() const override { return shard_->descriptor_config(); }
  const ReadMeshOptions& read_options() const override { return shard_->read_options(); }
  Result<PcaInfo> GetPcaInfo() const override {
    return Local([&] { return shard_->GetPcaInfo(); });
  }
  Result<DistinctionInfo> GetDistinctionInfo() const override {
    return Local([&] { return shard_->GetDistinctionInfo(); });
  }
  Result<SurfaceDistinction> PredictSurfaceDistinction(const Mesh& mesh, double scale) const override {
    return Local([&] { return shard_->PredictSurfaceDistinction(mesh, scale); });
  }

  Result<QueryResult> Query(const Mesh& mesh, const QueryOptions& options) const override {
    return First<QueryResult>(Op::kQuery, Pack(mesh, options));
  }
  Result<QueryResult> QueryById(MeshId id, const QueryOptions& options) const override {
    return First<QueryResult>(Op::kQueryById, Pack(id, options));
  }
  Status Check(CheckReport* report) const override { return Checked(Op::kCheck, report); }
  Status CheckDeep(CheckReport* report) const override { return Checked(Op::kCheckDeep, report); }
  const std::string& path() const override { return dir_; }
  bool read_only() const override { return shard_->read_only(); }
  Status Refresh() override { return UnpackStatus(Run(Op::kRefresh, std::string()).front()); }
  Status Backup(const std::string& dir) const override { return UnpackStatus(Run(Op::kBackup, Pack(dir)).front()); }
  Status Compact() override { return UnpackStatus(Run(Op::kCompact, std::string()).front()); }

 private:
  // Broadcasts the call, runs it here, and returns every rank's result (by rank).
  std::vector<std::string> Run(Op op, const std::string& args, const ProgressCallback& progress = nullptr) const {
    std::lock_guard<std::mutex> lock(CallMutex());
    (void)comm_.Broadcast(Pack(static_cast<std::uint8_t>(op), handle_, args), 0);
    const std::string mine = op == Op::kClose ? std::string() : Execute(comm_, *shard_, dir_, op, args, progress);
    return comm_.Gather(mine, 0);
  }
  template <class T>
  Result<T> First(Op op, const std::string& args, const ProgressCallback& progress = nullptr) const {
    return UnpackResult<T>(Run(op, args, progress).front());
  }
  template <class T>
  Result<T> OfOwner(Op op, MeshId id) const {
    const std::vector<std::string> parts = Run(op, Pack(id));
    return UnpackResult<T>(parts[static_cast<std::size_t>(id % parts.size())]);
  }
  // The caller's progress callback runs on rank 0 (it sees rank 0's shard's part; a
  // cancellation there stops every rank).
  template <class T>
  Result<T> WithProgress(Op op, const std::string& args, const ProgressCallback& progress) const {
    return First<T>(op, args, progress);
  }
  template <class Fn>
  std::invoke_result_t<Fn> Local(Fn&& fn) const {
    std::lock_guard<std::mutex> lock(CallMutex());
    return fn();
  }
  Status Checked(Op op, CheckReport* report) const {
    Status s;
    CheckReport r;
    const Status unpacked = Unpack(Run(op, std::string()).front(), &s, &r);
    if (!unpacked.ok()) return unpacked;
    if (report != nullptr) *report = std::move(r);
    return s;
  }

  const Comm& comm_;
  const std::uint64_t handle_;
  const std::string dir_;
  std::unique_ptr<Database> shard_;
};

std::uint64_t NextHandle() {
  static std::uint64_t next = 1;
  return next++;
}

}  // namespace

ShardedOpener ShardedOpenerOn(const Comm& comm) {
  return [&comm](const std::string& path, const Options& options) -> Result<std::unique_ptr<Database>> {
    std::unique_lock<std::mutex> lock(CallMutex());
    const std::uint64_t handle = NextHandle();
    (void)comm.Broadcast(Pack(static_cast<std::uint8_t>(Op::kOpen), handle, Pack(path, options)), 0);
    Result<std::unique_ptr<Database>> shard = OpenOnRank(comm, path, options);
    (void)comm.Gather(std::string(), 0);
    lock.unlock();
    // Opening agrees over the ranks: on failure, no rank holds a shard.
    SHAPEDB_RETURN_IF_ERROR(shard.status());
    return std::unique_ptr<Database>(new ShardedDatabase(comm, handle, path, std::move(*shard)));
  };
}

int RunFollower(const Comm& comm) {
  std::map<std::uint64_t, std::pair<std::string, std::unique_ptr<Database>>> open;
  for (;;) {
    const std::string call = comm.Broadcast(std::string(), 0);
    std::uint8_t op_byte = 0;
    std::uint64_t handle = 0;
    std::string args;
    if (!Unpack(call, &op_byte, &handle, &args).ok()) return 1;  // rank 0 sent garbage: give up
    const auto op = static_cast<Op>(op_byte);
    if (op == Op::kExit) return 0;
    std::string result;
    if (op == Op::kOpen) {
      std::string path;
      Options options;
      Status s = Unpack(args, &path, &options);
      Result<std::unique_ptr<Database>> shard =
          s.ok() ? OpenOnRank(comm, path, options) : Result<std::unique_ptr<Database>>(s);
      if (shard.ok()) open[handle] = {path, std::move(*shard)};
    } else if (op == Op::kClose) {
      open.erase(handle);
    } else {
      const auto it = open.find(handle);
      if (it == open.end()) return 1;  // a call on a database this rank never opened
      result = Execute(comm, *it->second.second, it->second.first, op, args);
    }
    (void)comm.Gather(result, 0);
  }
}

void StopFollowers(const Comm& comm) {
  std::lock_guard<std::mutex> lock(CallMutex());
  (void)comm.Broadcast(Pack(static_cast<std::uint8_t>(Op::kExit), std::uint64_t{0}, std::string()), 0);
}

}  // namespace shapedb::mpi
