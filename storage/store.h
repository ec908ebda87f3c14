// The RocksDB store: one directory, all column families opened together, typed records,
// atomic batches across families and snapshot reads. RocksDB's options are fixed here, and so
// is every key: callers read and write records by what they are (a mesh, the distinction of a
// mesh at a scale, a descriptor's R-list, ...), never by family and key.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <shared_mutex>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "shapedb/mesh.h"
#include "shapedb/types.h"
#include "storage/codec.h"
#include "storage/descriptor_codec.h"
#include "storage/distinction_codec.h"
#include "storage/keys.h"

namespace rocksdb {
class DB;
struct ReadOptions;
class Env;
class ColumnFamilyHandle;
class Snapshot;
class WriteBatch;
}  // namespace rocksdb

namespace shapedb::storage {

// The records kept per (scale index, mesh) by a distinction build.
enum class ScaleRecord : std::uint8_t {
  kDistinction = 0,  // DistinctionRecord: scores, likelihood, predicted distinction
  kRtd = 1,          // RtdRecord: each descriptor's rank-to-difference mapping
  kFeatures = 2,     // FeatureRecord: the selected features
};

struct StoreOptions {
  bool create_if_missing = true;  // create the directory and its families if absent
  bool error_if_exists = false;   // fail with AlreadyExists if a database is there
  // Open as a reader beside the writer (a RocksDB secondary instance): no lock is taken,
  // nothing is written, and reads see the state at open until Refresh catches up with the
  // writer's commits.
  bool read_only = false;
  // How long a writer waits for another process to release the database's lock before
  // Open fails (0: fail at once).
  double lock_wait_seconds = 0;
  // The environment (file system) under the database; null is the operating system's. The
  // fault-injection tests put a failing file system here; it must outlive the store.
  std::shared_ptr<rocksdb::Env> env;
};

class Store {
 public:
  // A consistent, read-only view of the store at one moment; released on destruction. On a
  // read-only store (RocksDB's secondary instances have no snapshots) it holds the store's
  // state as of the last Refresh instead: Refresh waits until no such snapshot is held.
  class Snapshot {
   public:
    ~Snapshot();
    Snapshot(const Snapshot&) = delete;
    // RocksDB's sequence number of the snapshot: equal numbers mean identical data.
    [[nodiscard]] std::uint64_t sequence() const { return sequence_; }
    Snapshot& operator=(const Snapshot&) = delete;

   private:
    friend class Store;
    Snapshot(rocksdb::DB* db, const rocksdb::Snapshot* snap, std::uint64_t sequence,
             std::shared_lock<std::shared_mutex> frozen)
        : db_(db), snap_(snap), sequence_(sequence), frozen_(std::move(frozen)) {}
    rocksdb::DB* db_;
    const rocksdb::Snapshot* snap_;  // null on a read-only store
    std::uint64_t sequence_;
    std::shared_lock<std::shared_mutex> frozen_;  // held on a read-only store
  };

  // A set of changes across column families, applied all together or not at all.
  class Batch {
   public:
    Batch();
    ~Batch();
    Batch(Batch&&) noexcept;
    Batch& operator=(Batch&&) noexcept;

    void PutMeta(const DatabaseMeta& meta);
    void PutMesh(const MeshInfo& info);
    void DeleteMesh(MeshId id);
    void PutGeometry(MeshId id, const Mesh& mesh);
    void DeleteGeometry(MeshId id);
    void PutName(std::string_view name, MeshId id);
    void DeleteName(std::string_view name);
    void PutClass(const ClassRecord& record);
    void DeleteClass(std::string_view name);
    void PutMember(std::string_view class_name, MeshId id);
    void DeleteMember(std::string_view class_name, MeshId id);
    void PutSamples(MeshId id, const SampleRecord& samples);
    void DeleteSamples(MeshId id);
    void PutDescriptor(DescriptorKind kind, std::uint8_t scale, MeshId id, const DescriptorBlock& block);
    void DeleteDescriptor(DescriptorKind kind, std::uint8_t scale, MeshId id);
    void PutDescriptorConfig(const DescriptorConfig& config);
    void PutPca(const PcaRecord& basis);  // under its type and scale index
    void PutPcaState(const PcaState& state);

    void PutDistinctionState(const DistinctionState& state);
    void PutLikelihood(std::uint8_t scale, const LikelihoodModel& model);
    void PutDistinction(std::uint8_t scale, MeshId id, const DistinctionRecord& record);
    void PutRtd(std::uint8_t scale, MeshId id, const RtdRecord& record);
    void PutFeatures(std::uint8_t scale, MeshId id, const FeatureRecord& record);
    // A record already encoded (EncodeDistinction, EncodeRtd, EncodeFeatures by kind).
    void PutScaleRecordBytes(ScaleRecord kind, std::uint8_t scale, MeshId id, std::string_view encoded);
    // Deletes the distinction, RTD and feature records of a mesh at a scale, and the R-lists of
    // its points 0 .. points - 1 there.
    void DeleteScaleRecords(std::uint8_t scale, MeshId id, int points);

    // R-lists of maintained distinction, per (scale index, mesh, point).
    void PutRList(std::uint8_t scale, MeshId id, std::uint32_t point, const RListRecord& list);
    void PutRListBytes(std::uint8_t scale, MeshId id, std::uint32_t point, std::string_view encoded);
    // An edit (EncodeRListEdit) folded into the stored list by the merge operator.
    void MergeRListEdit(std::uint8_t scale, MeshId id, std::uint32_t point, std::string_view encoded_edit);
    void DeleteRList(std::uint8_t scale, MeshId id, std::uint32_t point);

    // A shard's part of a sharded write (api/shards.h), kept durable but not applied, under the
    // commit generation it will have; and the generation of the last one a shard applied.
    void PutPending(std::uint64_t generation, const Batch& pending);
    void DeletePending();
    void PutAppliedGeneration(std::uint64_t generation);

    // Raw access, for the store itself and for tests that damage records.
    void Put(Family family, std::string_view key, std::string_view value);
    void Delete(Family family, std::string_view key);
    // A merge operand for the family's merge operator (only "reverse" has one: RListEdit).
    void Merge(Family family, std::string_view key, std::string_view operand);

    // Moves every change of other to the end of this batch.
    void Append(Batch&& other);

    // The batch as bytes and back (a sharded write keeps its prepared batch in the store as
    // such until it commits); Decode fails with Corruption on bytes Encode did not make.
    [[nodiscard]] std::string Encode() const;
    [[nodiscard]] static Result<Batch> Decode(std::string_view bytes);

    [[nodiscard]] std::size_t size_bytes() const;
    [[nodiscard]] bool empty() const;

   private:
    friend class Store;
    struct Op {
      Family family;
      std::string key;
      std::optional<std::string> value;  // nullopt: delete
      bool merge = false;                // value is a merge operand
    };
    std::vector<Op> ops_;
    std::size_t bytes_ = 0;
  };

  // Opens the store in `path`, creating it (and its meta record) when allowed.
  [[nodiscard]] static Result<std::unique_ptr<Store>> Open(const std::string& path, const StoreOptions& options);
  ~Store();
  Store(const Store&) = delete;
  Store& operator=(const Store&) = delete;

  [[nodiscard]] std::unique_ptr<Snapshot> GetSnapshot() const;

  // A read-only store catches up with the commits of the database's writer (whole batches
  // only); OK and nothing to do on the writer's own store, which sees its writes at once.
  [[nodiscard]] Status Refresh();
  [[nodiscard]] bool read_only() const { return read_only_; }

  // Reads at `snap`, or at the latest state when snap is null.
  [[nodiscard]] Result<DatabaseMeta> ReadMeta(const Snapshot* snap) const;
  // A shard's pending write (PutPending): its generation and batch, or nullopt.
  struct Pending {
    std::uint64_t generation = 0;
    Batch batch;
  };
  [[nodiscard]] Result<std::optional<Pending>> ReadPending(const Snapshot* snap) const;
  // The generation of the last sharded write the store applied (0: none).
  [[nodiscard]] Result<std::uint64_t> ReadAppliedGeneration(const Snapshot* snap) const;
  [[nodiscard]] Result<MeshInfo> ReadMesh(const Snapshot* snap, MeshId id) const;
  [[nodiscard]] Result<Mesh> ReadGeometry(const Snapshot* snap, MeshId id) const;
  // The id stored under a name, or nullopt.
  [[nodiscard]] Result<std::optional<MeshId>> LookupName(const Snapshot* snap, std::string_view name) const;
  [[nodiscard]] Result<std::optional<ClassRecord>> ReadClass(const Snapshot* snap, std::string_view name) const;
  [[nodiscard]] Result<SampleRecord> ReadSamples(const Snapshot* snap, MeshId id) const;
  // NotFound if the mesh has no descriptor of this kind at this scale.
  [[nodiscard]] Result<DescriptorBlock> ReadDescriptor(const Snapshot* snap, DescriptorKind kind, std::uint8_t scale,
                                                       MeshId id) const;
  // Calls fn(mesh id, block) for every descriptor of a kind at a scale, in mesh id order.
  [[nodiscard]] Status ForEachDescriptor(const Snapshot* snap, DescriptorKind kind, std::uint8_t scale,
                                         const std::function<Status(MeshId, const DescriptorBlock&)>& fn) const;
  // Whether any mesh is stored.
  [[nodiscard]] Result<bool> HasMeshes(const Snapshot* snap) const;

  // The descriptor configuration and PCA state; nullopt before they are first written.
  [[nodiscard]] Result<std::optional<DescriptorConfig>> ReadDescriptorConfig(const Snapshot* snap) const;
  [[nodiscard]] Result<std::optional<PcaState>> ReadPcaState(const Snapshot* snap) const;
  // The basis of a type at a scale index, or nullopt.
  [[nodiscard]] Result<std::optional<PcaRecord>> ReadPca(const Snapshot* snap, DescriptorType type,
                                                         std::uint8_t scale) const;

  // The state of the last distinction build, or nullopt when there was none.
  [[nodiscard]] Result<std::optional<DistinctionState>> ReadDistinctionState(const Snapshot* snap) const;
  // The likelihood model of a scale index, or nullopt.
  [[nodiscard]] Result<std::optional<LikelihoodModel>> ReadLikelihood(const Snapshot* snap, std::uint8_t scale) const;
  // The models of scale indices 0 .. scales - 1; nullopt when any of them is missing.
  [[nodiscard]] Result<std::optional<std::vector<LikelihoodModel>>> ReadLikelihoodModels(const Snapshot* snap,
                                                                                         std::size_t scales) const;
  // A mesh's records at a scale index; nullopt when absent (no distinction built since it
  // was inserted).
  [[nodiscard]] Result<std::optional<DistinctionRecord>> ReadDistinction(const Snapshot* snap, std::uint8_t scale,
                                                                         MeshId id) const;
  [[nodiscard]] Result<std::optional<RtdRecord>> ReadRtd(const Snapshot* snap, std::uint8_t scale, MeshId id) const;
  [[nodiscard]] Result<std::optional<FeatureRecord>> ReadFeatures(const Snapshot* snap, std::uint8_t scale,
                                                                  MeshId id) const;
  // The stored encoding of one of those records, to compare with a fresh encoding.
  [[nodiscard]] Result<std::optional<std::string>> ReadScaleRecordBytes(const Snapshot* snap, ScaleRecord kind,
                                                                        std::uint8_t scale, MeshId id) const;

  // A descriptor's R-list (its pending edits folded in), or nullopt.
  [[nodiscard]] Result<std::optional<RListRecord>> ReadRList(const Snapshot* snap, std::uint8_t scale, MeshId id,
                                                             std::uint32_t point) const;
  // Calls fn(mesh, point, list) for every R-list stored at a scale index, in (mesh, point)
  // order, by one scan; a list that does not decode is Corruption naming it.
  [[nodiscard]] Status ForEachRList(const Snapshot* snap, std::uint8_t scale,
                                    const std::function<Status(MeshId, std::uint32_t, RListRecord&&)>& fn) const;
  // The number of R-lists stored, over every scale.
  [[nodiscard]] Result<std::uint64_t> CountRLists(const Snapshot* snap) const;
  // Adds to batch a delete of every stored R-list.
  [[nodiscard]] Status DeleteEveryRList(Batch* batch) const;
  // Adds to batch a delete of every class record and every membership.
  [[nodiscard]] Status DeleteClassification(Batch* batch) const;

  // The bytes (keys and values) stored for a mesh, by kind of record ("record", "geometry",
  // "samples", "raw-hsd", "pca-sd", "pca-hsd", "pca-fsd", "global"); `scales` is the number of
  // scale indices the database describes at.
  [[nodiscard]] Result<std::vector<StorageItem>> MeshStorage(const Snapshot* snap, const MeshInfo& info,
                                                             std::size_t scales) const;

  // A raw value, or nullopt when the key is absent (for the store's checks and for tests).
  [[nodiscard]] Result<std::optional<std::string>> Get(const Snapshot* snap, Family family,
                                                       std::string_view key) const {
    return GetRaw(snap, family, key);
  }
  // Calls fn for every mesh record in id order; stops at the first non-OK status.
  [[nodiscard]] Status ForEachMesh(const Snapshot* snap, const std::function<Status(const MeshInfo&)>& fn) const;
  // Calls fn for every class record (in name order).
  [[nodiscard]] Status ForEachClass(const Snapshot* snap, const std::function<Status(const ClassRecord&)>& fn) const;
  // Calls fn for every mesh listed as a member of class_name, in id order.
  [[nodiscard]] Status ForEachMember(const Snapshot* snap, std::string_view class_name,
                                     const std::function<Status(MeshId)>& fn) const;
  // Calls fn(key, value) for every raw entry of a family, in key order.
  [[nodiscard]] Status ForEachRaw(const Snapshot* snap, Family family,
                                  const std::function<Status(std::string_view, std::string_view)>& fn) const;

  // The same for the entries whose key starts with prefix (one seek, then in key order).
  [[nodiscard]] Status ForEachRawWithPrefix(const Snapshot* snap, Family family, std::string_view prefix,
                                            const std::function<Status(std::string_view, std::string_view)>& fn) const;

  // Applies batch atomically; with sync, waits for the WAL to reach stable storage.
  [[nodiscard]] Status Write(const Batch& batch, bool sync);

  // Waits until everything written so far is on stable storage.
  [[nodiscard]] Status SyncWal();

  // Writes a RocksDB checkpoint of every family into the new directory dir: the live files,
  // hard-linked where possible, and the write-ahead log they need, so that opening the copy
  // recovers exactly the state of the last write before the call. The writer only.
  [[nodiscard]] Status Checkpoint(const std::string& dir) const;
  // Compacts every family fully (bottommost level included). The writer only.
  [[nodiscard]] Status CompactAll();

  // Decodes every record and cross-checks the families (store_check.cc). With `elsewhere`, a
  // shard's check (api/shards.h): R-list entries may name the meshes it says are stored on
  // other shards, which the check verifies there.
  [[nodiscard]] Status Check(CheckReport* report) const { return Check(report, nullptr); }
  [[nodiscard]] Status Check(CheckReport* report, const std::function<bool(MeshId)>& elsewhere) const;
  // What every shard of a database holds alike, as bytes that are equal exactly when it is: the
  // classes and the models family (PCA bases and state, likelihood models, distinction state,
  // descriptor configuration), in key order, with their times and timings left out.
  [[nodiscard]] Result<std::string> ReplicatedDigest(const Snapshot* snap) const;

  [[nodiscard]] const std::string& path() const { return path_; }

 private:
  Store() = default;
  [[nodiscard]] Result<std::optional<std::string>> GetRaw(const Snapshot* snap, Family family,
                                                          std::string_view key) const;
  // The distinction, rtd and features families (store_check_distinction.cc).
  [[nodiscard]] Status CheckDistinctionFamilies(const Snapshot* snap, const std::vector<MeshId>& meshes,
                                                const std::function<bool(MeshId)>& elsewhere,
                                                const std::function<void(std::string)>& problem,
                                                CheckReport* report) const;
  // The samples, descriptors and models families (store_check_descriptors.cc).
  [[nodiscard]] Status CheckDescriptorFamilies(const Snapshot* snap, const std::vector<MeshId>& meshes,
                                               const std::function<void(std::string)>& problem,
                                               CheckReport* report) const;

  // The status every write returns once one failed (RocksDB's log writer cannot be reused).
  [[nodiscard]] Status FailedWrite(const Status& cause) const;
  // What a read at snap (null: the latest state) reads with, and, on a read-only store read
  // without a snapshot, the lock that keeps Refresh from moving the state during the read.
  [[nodiscard]] rocksdb::ReadOptions ReadAt(const Snapshot* snap) const;
  [[nodiscard]] std::shared_lock<std::shared_mutex> FreezeFor(const Snapshot* snap) const;

  std::string path_;
  bool read_only_ = false;
  std::string secondary_dir_;  // a read-only store's own folder for RocksDB's logs, removed on close
  // Held shared by every read of a read-only store and exclusively by Refresh, so that a
  // read never sees a catch-up half applied.
  mutable std::shared_mutex refresh_mu_;
  std::mutex write_mu_;
  Status write_error_;                 // guarded by write_mu_; not OK once a write failed
  std::shared_ptr<rocksdb::Env> env_;  // declared before db_: it must outlive the database
  std::unique_ptr<rocksdb::DB> db_;
  // Indexed by Family; extra families found on disk (written by a newer version) are kept
  // open after them, since RocksDB requires every existing family to be opened.
  std::vector<rocksdb::ColumnFamilyHandle*> handles_;
};

}  // namespace shapedb::storage
