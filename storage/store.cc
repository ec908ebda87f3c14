#include "storage/store.h"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <thread>

#include <rocksdb/db.h>
#include <rocksdb/options.h>
#include <rocksdb/perf_level.h>
#include <rocksdb/slice.h>
#include <rocksdb/table.h>
#include <rocksdb/utilities/checkpoint.h>
#include <rocksdb/write_batch.h>

#include "engine/common/stopwatch.h"
#include "shapedb/version.h"
#include "storage/rlist_merge.h"
#include "storage/rocks_status.h"

namespace shapedb::storage {
namespace {

rocksdb::Slice ToSlice(std::string_view s) { return rocksdb::Slice(s.data(), s.size()); }

rocksdb::ColumnFamilyOptions FamilyOptions(std::string_view name) {
  rocksdb::ColumnFamilyOptions cf;
  // Maintained R-lists are written as edits (RListEdit) folded in by this operator.
  if (name == FamilyName(Family::kReverse)) cf.merge_operator = NewRListMergeOperator();
  // Geometry and descriptors are large and compress; zstd on the bottom level where most
  // data ends up, lz4 above it for cheap writes.
  cf.compression = rocksdb::kLZ4Compression;
  cf.bottommost_compression = rocksdb::kZSTD;
  rocksdb::BlockBasedTableOptions table;
  table.block_size = 16 * 1024;
  cf.table_factory.reset(rocksdb::NewBlockBasedTableFactory(table));
  return cf;
}

rocksdb::DBOptions DatabaseOptions(const StoreOptions& options) {
  rocksdb::DBOptions db;
  db.create_if_missing = options.create_if_missing;
  db.error_if_exists = options.error_if_exists;
  db.create_missing_column_families = true;
  db.paranoid_checks = true;
  // A record cut short at the end of the log is what a crash leaves and is dropped (it was
  // never acknowledged, or never synced); a damaged record anywhere else is reported as
  // Corruption instead of silently ending recovery there (point-in-time recovery would lose
  // every acknowledged write after it without a word; the fault-injection tests check this).
  db.wal_recovery_mode = rocksdb::WALRecoveryMode::kTolerateCorruptedTailRecords;
  db.info_log_level = rocksdb::InfoLogLevel::WARN_LEVEL;
  db.keep_log_file_num = 3;
  db.max_background_jobs = 2;
  if (options.env) db.env = options.env.get();
  return db;
}

// The process holding the writer's lock on a database (RocksDB locks LOCK with fcntl), or 0
// when none or unknown: a lock held by this very process is not reported by F_GETLK.
long LockHolder(const std::string& path) {
  const int fd = ::open((std::filesystem::path(path) / "LOCK").c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return 0;
  struct flock lock {};
  lock.l_type = F_WRLCK;
  lock.l_whence = SEEK_SET;
  const int rc = ::fcntl(fd, F_GETLK, &lock);
  ::close(fd);
  return rc == 0 && lock.l_type != F_UNLCK ? static_cast<long>(lock.l_pid) : 0;
}

// "pid 123 (shapedb insert a.off)" from /proc, or "pid 123" where the command is unreadable.
std::string DescribeProcess(long pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/cmdline", std::ios::binary);
  std::string cmdline((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  while (!cmdline.empty() && cmdline.back() == '\0') cmdline.pop_back();
  std::replace(cmdline.begin(), cmdline.end(), '\0', ' ');
  // The program by its file name, not its full path.
  const std::size_t space = std::min(cmdline.find(' '), cmdline.size());
  cmdline = std::filesystem::path(cmdline.substr(0, space)).filename().string() + cmdline.substr(space);
  if (cmdline.size() > 200) cmdline = cmdline.substr(0, 200) + "...";
  const std::string base = "pid " + std::to_string(pid);
  return cmdline.empty() ? base : base + " (" + cmdline + ")";
}

bool IsLockConflict(const rocksdb::Status& s) {
  return s.IsIOError() && s.ToString().find("LOCK") != std::string::npos;
}

}  // namespace

Store::Snapshot::~Snapshot() {
  if (snap_) db_->ReleaseSnapshot(snap_);
}

Store::Batch::Batch() = default;
Store::Batch::~Batch() = default;
Store::Batch::Batch(Batch&&) noexcept = default;
Store::Batch& Store::Batch::operator=(Batch&&) noexcept = default;

void Store::Batch::Put(Family family, std::string_view key, std::string_view value) {
  bytes_ += key.size() + value.size();
  ops_.push_back(Op{family, std::string(key), std::string(value)});
}
void Store::Batch::Delete(Family family, std::string_view key) {
  bytes_ += key.size();
  ops_.push_back(Op{family, std::string(key), std::nullopt});
}
void Store::Batch::Merge(Family family, std::string_view key, std::string_view operand) {
  bytes_ += key.size() + operand.size();
  ops_.push_back(Op{family, std::string(key), std::string(operand), /*merge=*/true});
}
std::size_t Store::Batch::size_bytes() const { return bytes_; }
void Store::Batch::Append(Batch&& other) {
  bytes_ += other.bytes_;
  for (Op& op : other.ops_) ops_.push_back(std::move(op));
  other.ops_.clear();
  other.bytes_ = 0;
}
bool Store::Batch::empty() const { return ops_.empty(); }

namespace {
void AppendU64(std::string* out, std::uint64_t v) { AppendBigEndian64(out, v); }
bool ReadU64(std::string_view* in, std::uint64_t* v) {
  if (in->size() < 8) return false;
  *v = ReadBigEndian64(*in);
  in->remove_prefix(8);
  return true;
}
bool ReadBytes(std::string_view* in, std::string* out) {
  std::uint64_t n = 0;
  if (!ReadU64(in, &n) || in->size() < n) return false;
  *out = std::string(in->substr(0, n));
  in->remove_prefix(n);
  return true;
}
}  // namespace

std::string Store::Batch::Encode() const {
  std::string out = "shapedb-batch-1";
  AppendU64(&out, ops_.size());
  for (const Op& op : ops_) {
    AppendU64(&out, static_cast<std::uint64_t>(op.family));
    out.push_back(!op.value ? 'd' : op.merge ? 'm' : 'p');
    AppendU64(&out, op.key.size());
    out += op.key;
    if (op.value) {
      AppendU64(&out, op.value->size());
      out += *op.value;
    }
  }
  return out;
}

Result<Store::Batch> Store::Batch::Decode(std::string_view in) {
  constexpr std::string_view kMagic = "shapedb-batch-1";
  const Status bad = Status::Corruption("not an encoded batch");
  if (in.substr(0, kMagic.size()) != kMagic) return bad;
  in.remove_prefix(kMagic.size());
  std::uint64_t n = 0;
  if (!ReadU64(&in, &n)) return bad;
  Batch b;
  for (std::uint64_t i = 0; i < n; ++i) {
    std::uint64_t family = 0;
    std::string key, value;
    if (!ReadU64(&in, &family) || family >= static_cast<std::uint64_t>(Family::kCount) || in.empty()) return bad;
    const char kind = in.front();
    in.remove_prefix(1);
    if (!ReadBytes(&in, &key)) return bad;
    const auto f = static_cast<Family>(family);
    if (kind == 'd') {
      b.Delete(f, key);
      continue;
    }
    if ((kind != 'p' && kind != 'm') || !ReadBytes(&in, &value)) return bad;
    if (kind == 'p') {
      b.Put(f, key, value);
    } else {
      b.Merge(f, key, value);
    }
  }
  if (!in.empty()) return bad;
  return b;
}

void Store::Batch::PutMeta(const DatabaseMeta& meta) { Put(Family::kMeta, kMetaKey, EncodeMeta(meta)); }

void Store::Batch::PutPending(std::uint64_t generation, const Batch& pending) {
  std::string value;
  AppendBigEndian64(&value, generation);
  value += pending.Encode();
  Put(Family::kMeta, kPendingKey, value);
}

void Store::Batch::DeletePending() { Delete(Family::kMeta, kPendingKey); }

void Store::Batch::PutAppliedGeneration(std::uint64_t generation) {
  std::string value;
  AppendBigEndian64(&value, generation);
  Put(Family::kMeta, kAppliedKey, value);
}
void Store::Batch::PutMesh(const MeshInfo& info) { Put(Family::kMeshes, MeshKey(info.id), EncodeMesh(info)); }
void Store::Batch::DeleteMesh(MeshId id) { Delete(Family::kMeshes, MeshKey(id)); }
void Store::Batch::PutGeometry(MeshId id, const Mesh& mesh) {
  Put(Family::kGeometry, MeshKey(id), EncodeGeometry(mesh));
}
void Store::Batch::DeleteGeometry(MeshId id) { Delete(Family::kGeometry, MeshKey(id)); }
void Store::Batch::PutName(std::string_view name, MeshId id) { Put(Family::kNames, name, MeshKey(id)); }
void Store::Batch::DeleteName(std::string_view name) { Delete(Family::kNames, name); }
void Store::Batch::PutClass(const ClassRecord& record) { Put(Family::kClasses, record.name, EncodeClass(record)); }
void Store::Batch::DeleteClass(std::string_view name) { Delete(Family::kClasses, name); }
void Store::Batch::PutMember(std::string_view class_name, MeshId id) {
  Put(Family::kMembers, MemberKey(class_name, id), {});
}
void Store::Batch::DeleteMember(std::string_view class_name, MeshId id) {
  Delete(Family::kMembers, MemberKey(class_name, id));
}

void Store::Batch::PutSamples(MeshId id, const SampleRecord& samples) {
  Put(Family::kSamples, MeshKey(id), EncodeSamples(samples));
}
void Store::Batch::PutDescriptor(DescriptorKind kind, std::uint8_t scale, MeshId id, const DescriptorBlock& block) {
  Put(Family::kDescriptors, DescriptorKey(kind, scale, id), EncodeDescriptorBlock(block));
}
void Store::Batch::DeleteDescriptor(DescriptorKind kind, std::uint8_t scale, MeshId id) {
  Delete(Family::kDescriptors, DescriptorKey(kind, scale, id));
}

namespace {

// The names RocksDB gives the files of a database directory.
bool IsRocksDbFileName(const std::string& name) {
  const auto ends = [&](std::string_view suffix) { return std::string_view(name).ends_with(suffix); };
  const auto starts = [&](std::string_view prefix) { return std::string_view(name).starts_with(prefix); };
  return name == "LOCK" || name == "IDENTITY" || name == "CURRENT" || starts("LOG") || starts("MANIFEST-") ||
         starts("OPTIONS-") || ends(".log") || ends(".sst") || ends(".dbtmp") || ends(".blob");
}

}  // namespace

Result<std::unique_ptr<Store>> Store::Open(const std::string& path, const StoreOptions& options) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const bool existed = fs::exists(fs::path(path) / "CURRENT", ec);
  if (!existed && (!options.create_if_missing || options.read_only)) {
    return Status::NotFound(path + ": no shapedb database here (run 'shapedb init' first)");
  }
  if (existed && options.error_if_exists) {
    return Status::AlreadyExists(path + ": a database already exists here");
  }
  if (!existed) {
    // Never mix a new database into a folder of the user's own files; what an interrupted
    // creation leaves (RocksDB's files only) is no reason to refuse.
    if (fs::is_directory(path, ec)) {
      for (const fs::directory_entry& e : fs::directory_iterator(path, ec)) {
        const std::string name = e.path().filename().string();
        if (!IsRocksDbFileName(name)) {
          return Status::InvalidArgument(path + ": the directory is not empty and holds no shapedb database (found '" +
                                         name + "'); give a new or empty directory");
        }
      }
    }
    fs::create_directories(path, ec);
    if (ec) return Status::IOError(path + ": cannot create directory: " + ec.message());
  }

  const rocksdb::DBOptions db_options = DatabaseOptions(options);
  std::vector<std::string> names;
  for (int f = 0; f < static_cast<int>(Family::kCount); ++f) names.emplace_back(kFamilyNames[f]);
  if (existed) {
    std::vector<std::string> on_disk;
    SHAPEDB_RETURN_IF_ERROR(FromRocks(rocksdb::DB::ListColumnFamilies(db_options, path, &on_disk), path));
    for (const std::string& n : on_disk) {
      if (n != rocksdb::kDefaultColumnFamilyName && std::find(names.begin(), names.end(), n) == names.end()) {
        names.push_back(n);
      }
    }
    // A reader creates nothing, so a database from before one of today's families existed
    // must be opened once by a writer, which adds it.
    for (const std::string& n : names) {
      if (options.read_only && std::find(on_disk.begin(), on_disk.end(), n) == on_disk.end()) {
        return Status::FailedPrecondition(path + ": written by an older shapedb (no '" + n +
                                          "' records yet): open it once read-write to upgrade it");
      }
    }
  }
  std::vector<rocksdb::ColumnFamilyDescriptor> descriptors;
  descriptors.emplace_back(rocksdb::kDefaultColumnFamilyName, FamilyOptions(rocksdb::kDefaultColumnFamilyName));
  for (const std::string& n : names) descriptors.emplace_back(n, FamilyOptions(n));

  std::vector<rocksdb::ColumnFamilyHandle*> handles;
  rocksdb::DB* raw = nullptr;
  std::unique_ptr<Store> store(new Store());
  if (options.read_only) {
    // A secondary instance tails the writer's MANIFEST and log; it needs a folder of its own
    // for RocksDB's info log, which need not be on the database's (perhaps read-only) disk.
    std::string dir = (fs::temp_directory_path(ec) / "shapedb-reader-XXXXXX").string();
    if (ec || ::mkdtemp(dir.data()) == nullptr) {
      return Status::IOError(path + ": cannot create a temporary folder for a reader");
    }
    store->secondary_dir_ = dir;
    store->read_only_ = true;
    rocksdb::DBOptions reader = db_options;
    reader.create_if_missing = false;
    reader.create_missing_column_families = false;
    // Every table stays open, so the writer's compactions may delete files this reader's
    // current state still reads.
    reader.max_open_files = -1;
    const rocksdb::Status s = rocksdb::DB::OpenAsSecondary(reader, path, dir, descriptors, &handles, &raw);
    if (!s.ok()) {
      fs::remove_all(dir, ec);
      return FromRocks(s, path);
    }
  } else {
    const auto deadline =
        std::chrono::steady_clock::now() + std::chrono::duration<double>(std::max(0.0, options.lock_wait_seconds));
    for (auto pause = std::chrono::milliseconds(20);; pause = std::min(pause * 2, std::chrono::milliseconds(500))) {
      const rocksdb::Status s = rocksdb::DB::Open(db_options, path, descriptors, &handles, &raw);
      if (!IsLockConflict(s)) {
        SHAPEDB_RETURN_IF_ERROR(FromRocks(s, path));
        break;
      }
      if (std::chrono::steady_clock::now() + pause > deadline) {
        const long holder = LockHolder(path);
        std::string who = holder > 0                                                  ? DescribeProcess(holder)
                          : s.ToString().find("current process") != std::string::npos ? "this process"
                                                                                      : "another process";
        std::string waited =
            options.lock_wait_seconds > 0
                ? "; waited " + std::to_string(static_cast<long long>(options.lock_wait_seconds)) + " s"
                : "";
        return Status::FailedPrecondition(path + ": the database is in use by " + who + waited +
                                          " (one writer at a time; readers open it read-only)");
      }
      std::this_thread::sleep_for(pause);
    }
  }
  bool empty = true;  // no record in any family: see the meta check below
  for (rocksdb::ColumnFamilyHandle* h : handles) {
    std::unique_ptr<rocksdb::Iterator> it(raw->NewIterator(rocksdb::ReadOptions(), h));
    it->SeekToFirst();
    if (it->Valid() || !it->status().ok()) empty = false;
  }
  store->path_ = path;
  store->env_ = options.env;
  store->db_.reset(raw);
  // handles[0] is the default family, which shapedb does not use.
  store->db_->DestroyColumnFamilyHandle(handles[0]);
  store->handles_.assign(handles.begin() + 1, handles.end());

  Result<std::optional<std::string>> meta = store->GetRaw(nullptr, Family::kMeta, kMetaKey);
  if (!meta.ok()) return meta.status();
  if (store->read_only_) {
    if (!meta->has_value()) {
      return empty ? Status::NotFound(path + ": no shapedb database here (its creation was not finished)")
                   : Status::Corruption(path + ": not a shapedb database (the meta record is missing)");
    }
    Result<DatabaseMeta> m = DecodeMeta(**meta);
    if (!m.ok()) return m.status().WithContext(path);
    if (m->format != "shapedb")
      return Status::Corruption(path + ": not a shapedb database (format '" + m->format + "')");
    return store;
  }
  if (!meta->has_value()) {
    if (existed) {
      // RocksDB's files without our meta record and without any record at all (default family
      // included) are a creation killed before its first write (found by the kill tests):
      // finish it when creating is allowed, else say there is no database yet. Anything
      // else is damage, or another program's database.
      if (!empty) return Status::Corruption(path + ": not a shapedb database (the meta record is missing)");
      if (!options.create_if_missing) {
        return Status::NotFound(path + ": no shapedb database here (its creation was interrupted; run 'shapedb init')");
      }
    }
    DatabaseMeta m;
    m.schema_version = CurrentSchemaVersion();
    m.format = "shapedb";
    m.next_mesh_id = 1;
    m.created_unix_ms = engine::NowUnixMs();
    m.library_version = Version();
    Batch b;
    b.PutMeta(m);
    SHAPEDB_RETURN_IF_ERROR(store->Write(b, /*sync=*/true));
  } else {
    Result<DatabaseMeta> m = DecodeMeta(**meta);
    if (!m.ok()) return m.status().WithContext(path);
    if (m->format != "shapedb") {
      return Status::Corruption(path + ": not a shapedb database (format '" + m->format + "')");
    }
    if (m->schema_version < CurrentSchemaVersion()) {
      // Records of older versions stay readable, but this library may write what older ones
      // cannot read (version 2: R-list edits as merge operands). Marking the database with
      // the current version on open makes an older library refuse it with a clear error
      // instead of failing on the first list it reads.
      m->schema_version = CurrentSchemaVersion();
      Batch b;
      b.PutMeta(*m);
      SHAPEDB_RETURN_IF_ERROR(store->Write(b, /*sync=*/true));
    }
  }
  return store;
}

Store::~Store() {
  if (!db_) return;
  if (read_only_) {
    for (rocksdb::ColumnFamilyHandle* h : handles_) db_->DestroyColumnFamilyHandle(h);
    handles_.clear();
    (void)db_->Close();
    db_.reset();
    std::error_code ec;
    std::filesystem::remove_all(secondary_dir_, ec);
    return;
  }
  // Flushing on close turns the write-ahead log into compressed tables, so a closed
  // database holds its data once, not twice; failure is harmless (the WAL replays). After a
  // failed write, RocksDB's log writer is in an error state it must not be asked to use
  // again, so the log is left to replay at the next open instead.
  if (write_error_.ok()) {
    rocksdb::FlushOptions flush;
    (void)db_->Flush(flush, handles_);
  }
  for (rocksdb::ColumnFamilyHandle* h : handles_) db_->DestroyColumnFamilyHandle(h);
  handles_.clear();
  (void)db_->Close();
}

std::unique_ptr<Store::Snapshot> Store::GetSnapshot() const {
  if (read_only_) {
    std::shared_lock<std::shared_mutex> frozen(refresh_mu_);
    const std::uint64_t sequence = db_->GetLatestSequenceNumber();
    return std::unique_ptr<Snapshot>(new Snapshot(db_.get(), nullptr, sequence, std::move(frozen)));
  }
  const rocksdb::Snapshot* snap = db_->GetSnapshot();
  return std::unique_ptr<Snapshot>(new Snapshot(db_.get(), snap, snap->GetSequenceNumber(), {}));
}

Status Store::Refresh() {
  if (!read_only_) return Status::OK();
  std::unique_lock<std::shared_mutex> lock(refresh_mu_);
  return FromRocks(db_->TryCatchUpWithPrimary(), path_ + ": catching up with the writer");
}

rocksdb::ReadOptions Store::ReadAt(const Snapshot* snap) const {
  rocksdb::ReadOptions ro;
  ro.verify_checksums = true;
  if (snap) ro.snapshot = snap->snap_;
  return ro;
}

std::shared_lock<std::shared_mutex> Store::FreezeFor(const Snapshot* snap) const {
  if (!read_only_ || snap != nullptr) return {};
  return std::shared_lock<std::shared_mutex>(refresh_mu_);
}

Result<std::optional<std::string>> Store::GetRaw(const Snapshot* snap, Family family, std::string_view key) const {
  const std::shared_lock<std::shared_mutex> frozen = FreezeFor(snap);
  const rocksdb::ReadOptions ro = ReadAt(snap);
  rocksdb::PinnableSlice value;
  const rocksdb::Status s = db_->Get(ro, handles_[static_cast<std::size_t>(family)], ToSlice(key), &value);
  if (s.IsNotFound()) return std::optional<std::string>();
  SHAPEDB_RETURN_IF_ERROR(FromRocks(s, path_));
  return std::optional<std::string>(value.ToString());
}

Result<DatabaseMeta> Store::ReadMeta(const Snapshot* snap) const {
  SHAPEDB_ASSIGN_OR_RETURN(std::optional<std::string> raw, GetRaw(snap, Family::kMeta, kMetaKey));
  if (!raw) return Status::Corruption(path_ + ": the meta record is missing");
  return DecodeMeta(*raw);
}

Result<std::optional<Store::Pending>> Store::ReadPending(const Snapshot* snap) const {
  SHAPEDB_ASSIGN_OR_RETURN(std::optional<std::string> raw, GetRaw(snap, Family::kMeta, kPendingKey));
  if (!raw) return std::optional<Pending>();
  if (raw->size() < 8) return Status::Corruption(path_ + ": the shard's pending write is malformed");
  Pending p;
  p.generation = ReadBigEndian64(*raw);
  SHAPEDB_ASSIGN_OR_RETURN(p.batch, Batch::Decode(std::string_view(*raw).substr(8)));
  return std::optional<Pending>(std::move(p));
}

Result<std::uint64_t> Store::ReadAppliedGeneration(const Snapshot* snap) const {
  SHAPEDB_ASSIGN_OR_RETURN(std::optional<std::string> raw, GetRaw(snap, Family::kMeta, kAppliedKey));
  if (!raw) return std::uint64_t{0};
  if (raw->size() != 8) return Status::Corruption(path_ + ": the shard's applied generation is malformed");
  return ReadBigEndian64(*raw);
}

Result<MeshInfo> Store::ReadMesh(const Snapshot* snap, MeshId id) const {
  SHAPEDB_ASSIGN_OR_RETURN(std::optional<std::string> raw, GetRaw(snap, Family::kMeshes, MeshKey(id)));
  if (!raw) return Status::NotFound("no mesh with id " + std::to_string(id));
  Result<MeshInfo> info = DecodeMesh(*raw);
  if (!info.ok()) return info.status().WithContext("mesh " + std::to_string(id));
  return info;
}

Result<Mesh> Store::ReadGeometry(const Snapshot* snap, MeshId id) const {
  SHAPEDB_ASSIGN_OR_RETURN(std::optional<std::string> raw, GetRaw(snap, Family::kGeometry, MeshKey(id)));
  if (!raw) return Status::NotFound("no geometry for mesh " + std::to_string(id));
  Result<Mesh> mesh = DecodeGeometry(*raw);
  if (!mesh.ok()) return mesh.status().WithContext("mesh " + std::to_string(id));
  return mesh;
}

Result<std::optional<MeshId>> Store::LookupName(const Snapshot* snap, std::string_view name) const {
  SHAPEDB_ASSIGN_OR_RETURN(std::optional<std::string> raw, GetRaw(snap, Family::kNames, name));
  if (!raw) return std::optional<MeshId>();
  MeshId id = 0;
  if (!ParseMeshKey(*raw, &id)) {
    return Status::Corruption("name entry '" + std::string(name) + "' is not an 8-byte mesh id");
  }
  return std::optional<MeshId>(id);
}

Result<std::optional<ClassRecord>> Store::ReadClass(const Snapshot* snap, std::string_view name) const {
  SHAPEDB_ASSIGN_OR_RETURN(std::optional<std::string> raw, GetRaw(snap, Family::kClasses, name));
  if (!raw) return std::optional<ClassRecord>();
  Result<ClassRecord> rec = DecodeClass(*raw);
  if (!rec.ok()) return rec.status().WithContext("class '" + std::string(name) + "'");
  return std::optional<ClassRecord>(std::move(rec).value());
}

Result<SampleRecord> Store::ReadSamples(const Snapshot* snap, MeshId id) const {
  SHAPEDB_ASSIGN_OR_RETURN(std::optional<std::string> raw, GetRaw(snap, Family::kSamples, MeshKey(id)));
  if (!raw) return Status::NotFound("no samples for mesh " + std::to_string(id));
  Result<SampleRecord> rec = DecodeSamples(*raw);
  if (!rec.ok()) return rec.status().WithContext("samples of mesh " + std::to_string(id));
  return rec;
}

Result<DescriptorBlock> Store::ReadDescriptor(const Snapshot* snap, DescriptorKind kind, std::uint8_t scale,
                                              MeshId id) const {
  SHAPEDB_ASSIGN_OR_RETURN(std::optional<std::string> raw,
                           GetRaw(snap, Family::kDescriptors, DescriptorKey(kind, scale, id)));
  if (!raw) {
    return Status::NotFound(std::string("no ") + KindName(kind) + " descriptors at scale index " +
                            std::to_string(scale) + " for mesh " + std::to_string(id));
  }
  Result<DescriptorBlock> block = DecodeDescriptorBlock(*raw);
  if (!block.ok()) return block.status().WithContext(std::string(KindName(kind)) + " of mesh " + std::to_string(id));
  return block;
}

Status Store::ForEachDescriptor(const Snapshot* snap, DescriptorKind kind, std::uint8_t scale,
                                const std::function<Status(MeshId, const DescriptorBlock&)>& fn) const {
  const std::shared_lock<std::shared_mutex> frozen = FreezeFor(snap);
  const rocksdb::ReadOptions ro = ReadAt(snap);
  const std::string prefix = DescriptorPrefix(kind, scale);
  std::unique_ptr<rocksdb::Iterator> it(db_->NewIterator(ro, handles_[static_cast<std::size_t>(Family::kDescriptors)]));
  for (it->Seek(ToSlice(prefix)); it->Valid() && it->key().starts_with(ToSlice(prefix)); it->Next()) {
    std::uint8_t k = 0, s = 0;
    MeshId id = 0;
    if (!ParseDescriptorKey(std::string_view(it->key().data(), it->key().size()), &k, &s, &id)) {
      return Status::Corruption("malformed descriptor key");
    }
    Result<DescriptorBlock> block = DecodeDescriptorBlock(std::string_view(it->value().data(), it->value().size()));
    if (!block.ok()) return block.status().WithContext(std::string(KindName(kind)) + " of mesh " + std::to_string(id));
    SHAPEDB_RETURN_IF_ERROR(fn(id, *block));
  }
  return FromRocks(it->status(), path_);
}

Status Store::ForEachRaw(const Snapshot* snap, Family family,
                         const std::function<Status(std::string_view, std::string_view)>& fn) const {
  const std::shared_lock<std::shared_mutex> frozen = FreezeFor(snap);
  const rocksdb::ReadOptions ro = ReadAt(snap);
  std::unique_ptr<rocksdb::Iterator> it(db_->NewIterator(ro, handles_[static_cast<std::size_t>(family)]));
  for (it->SeekToFirst(); it->Valid(); it->Next()) {
    SHAPEDB_RETURN_IF_ERROR(fn(std::string_view(it->key().data(), it->key().size()),
                               std::string_view(it->value().data(), it->value().size())));
  }
  return FromRocks(it->status(), path_);
}

Status Store::ForEachRawWithPrefix(const Snapshot* snap, Family family, std::string_view prefix,
                                   const std::function<Status(std::string_view, std::string_view)>& fn) const {
  const std::shared_lock<std::shared_mutex> frozen = FreezeFor(snap);
  const rocksdb::ReadOptions ro = ReadAt(snap);
  std::unique_ptr<rocksdb::Iterator> it(db_->NewIterator(ro, handles_[static_cast<std::size_t>(family)]));
  for (it->Seek(ToSlice(prefix)); it->Valid() && it->key().starts_with(ToSlice(prefix)); it->Next()) {
    SHAPEDB_RETURN_IF_ERROR(fn(std::string_view(it->key().data(), it->key().size()),
                               std::string_view(it->value().data(), it->value().size())));
  }
  return FromRocks(it->status(), path_);
}

Status Store::ForEachMesh(const Snapshot* snap, const std::function<Status(const MeshInfo&)>& fn) const {
  return ForEachRaw(snap, Family::kMeshes, [&](std::string_view key, std::string_view value) {
    Result<MeshInfo> info = DecodeMesh(value);
    if (!info.ok()) {
      MeshId id = 0;
      return info.status().WithContext(ParseMeshKey(key, &id) ? "mesh " + std::to_string(id) : "mesh key");
    }
    return fn(*info);
  });
}

Status Store::ForEachClass(const Snapshot* snap, const std::function<Status(const ClassRecord&)>& fn) const {
  return ForEachRaw(snap, Family::kClasses, [&](std::string_view key, std::string_view value) {
    Result<ClassRecord> rec = DecodeClass(value);
    if (!rec.ok()) return rec.status().WithContext("class '" + std::string(key) + "'");
    return fn(*rec);
  });
}

Status Store::ForEachMember(const Snapshot* snap, std::string_view class_name,
                            const std::function<Status(MeshId)>& fn) const {
  const std::shared_lock<std::shared_mutex> frozen = FreezeFor(snap);
  const rocksdb::ReadOptions ro = ReadAt(snap);
  const std::string prefix = MemberPrefix(class_name);
  std::unique_ptr<rocksdb::Iterator> it(db_->NewIterator(ro, handles_[static_cast<std::size_t>(Family::kMembers)]));
  for (it->Seek(ToSlice(prefix)); it->Valid() && it->key().starts_with(ToSlice(prefix)); it->Next()) {
    std::string cls;
    MeshId id = 0;
    if (!ParseMemberKey(std::string_view(it->key().data(), it->key().size()), &cls, &id)) {
      return Status::Corruption("malformed member key in class '" + std::string(class_name) + "'");
    }
    SHAPEDB_RETURN_IF_ERROR(fn(id));
  }
  return FromRocks(it->status(), path_);
}

Status Store::Write(const Batch& batch, bool sync) {
  if (read_only_) return Status::NotSupported(path_ + ": opened read-only (a reader beside the writer)");
  rocksdb::WriteBatch wb;
  for (const Batch::Op& op : batch.ops_) {
    rocksdb::ColumnFamilyHandle* h = handles_[static_cast<std::size_t>(op.family)];
    const rocksdb::Status s = !op.value  ? wb.Delete(h, ToSlice(op.key))
                              : op.merge ? wb.Merge(h, ToSlice(op.key), ToSlice(*op.value))
                                         : wb.Put(h, ToSlice(op.key), ToSlice(*op.value));
    SHAPEDB_RETURN_IF_ERROR(FromRocks(s, path_));
  }
  rocksdb::WriteOptions wo;
  wo.sync = sync;
  // RocksDB counts every key comparison of a write in thread-local perf counters unless told
  // not to; nothing here reads them, and a maintained write inserts 10^5 keys.
  rocksdb::SetPerfLevel(rocksdb::PerfLevel::kDisable);
  std::lock_guard<std::mutex> lock(write_mu_);
  SHAPEDB_RETURN_IF_ERROR(write_error_);
  Status s = FromRocks(db_->Write(wo, &wb), path_);
  if (!s.ok()) write_error_ = FailedWrite(s);
  return s;
}

Status Store::SyncWal() {
  if (read_only_) return Status::OK();
  std::lock_guard<std::mutex> lock(write_mu_);
  SHAPEDB_RETURN_IF_ERROR(write_error_);
  Status s = FromRocks(db_->SyncWAL(), path_);
  if (!s.ok()) write_error_ = FailedWrite(s);
  return s;
}

Status Store::Checkpoint(const std::string& dir) const {
  if (read_only_) return Status::NotSupported(path_ + ": a read-only database cannot be backed up; its writer can");
  std::error_code ec;
  if (std::filesystem::exists(dir, ec)) return Status::AlreadyExists(dir + ": already exists");
  rocksdb::Checkpoint* raw = nullptr;
  SHAPEDB_RETURN_IF_ERROR(FromRocks(rocksdb::Checkpoint::Create(db_.get(), &raw), path_ + ": checkpoint"));
  const std::unique_ptr<rocksdb::Checkpoint> checkpoint(raw);
  // No flush: the live write-ahead log is copied instead, which keeps the families consistent
  // with each other (recovery replays it) without forcing a flush of every memtable.
  return FromRocks(checkpoint->CreateCheckpoint(dir, std::numeric_limits<std::uint64_t>::max()),
                   dir + ": writing the checkpoint");
}

Status Store::CompactAll() {
  if (read_only_) return Status::NotSupported(path_ + ": a read-only database cannot be compacted");
  rocksdb::CompactRangeOptions options;
  options.bottommost_level_compaction = rocksdb::BottommostLevelCompaction::kForceOptimized;
  for (rocksdb::ColumnFamilyHandle* handle : handles_) {
    SHAPEDB_RETURN_IF_ERROR(
        FromRocks(db_->CompactRange(options, handle, nullptr, nullptr), path_ + ": compacting " + handle->GetName()));
  }
  return Status::OK();
}

Status Store::FailedWrite(const Status& cause) const {
  return Status::FailedPrecondition(
      path_ + ": an earlier write failed, so the database takes no more writes until it is reopened (" +
      cause.message() + ")");
}

}  // namespace shapedb::storage
