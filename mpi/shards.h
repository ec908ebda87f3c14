// shapedb-mpi's own interface (SPEC 7, issue 22): the sharded database and the transport its
// ranks talk over.
//
// A sharded database is P ordinary shapedb databases, one per MPI rank, in one folder:
//   DIR/manifest.json           the manifest (ShardManifest), written by rank 0 only
//   DIR/shard-000 .. shard-P-1  the shards; rank r opens shard r
// Mesh id i lives on shard i % P (kIdModShards, the only rule so far). Every shard holds the
// whole class hierarchy, the PCA bases, the likelihood models and the distinction state; each
// holds its own meshes with their descriptors and their lists, scores, RTDs and selections,
// computed against the meshes of all shards, so that shard s holds, record for record, what one
// database of the same meshes holds for the meshes of shard s (timestamps and the id counter
// apart).
//
// Every command runs on every rank at once (mpirun -np P shapedb-mpi --shards DIR ...), each
// rank on its own shard; a rank's failure is every rank's (Comm::Agree), so that no rank waits
// for another that gave up. The manifest changes last, after every shard did its part.
#pragma once

#include <cstdint>
#include <cstring>
#include <string>
#include <type_traits>
#include <vector>

#include <Eigen/Core>

#include "shapedb/status.h"
#include "shapedb/types.h"

namespace shapedb::mpi {

inline constexpr const char* kManifestFormat = "shapedb-shards";
inline constexpr int kManifestVersion = 1;
inline constexpr const char* kIdModShards = "id-mod-shards";

struct ShardManifest {
  int version = kManifestVersion;
  std::uint32_t shards = 1;          // P: the ranks that open it, one shard each
  std::string rule = kIdModShards;   // which shard owns a mesh id
  MeshId next_id = 1;                // the id the next insert or imported model gets
  std::uint64_t generation = 1;      // counts the commands that changed the sharded database
  bool built = false;                // a sharded build completed since the last import
};

// The manifest's path and shard r's folder inside DIR.
[[nodiscard]] std::string ManifestPath(const std::string& dir);
[[nodiscard]] std::string ShardPath(const std::string& dir, std::uint32_t shard);
// The shard that owns mesh id under the manifest's rule.
[[nodiscard]] inline std::uint32_t OwnerOf(MeshId id, std::uint32_t shards) {
  return static_cast<std::uint32_t>(id % shards);
}

// Reads DIR's manifest: NotFound when there is none, Corruption when it does not parse or
// names a format, version or rule this build does not know.
[[nodiscard]] Result<ShardManifest> ReadManifest(const std::string& dir);
// Writes it atomically (a temporary file, synced, renamed over the old one).
[[nodiscard]] Status WriteManifest(const std::string& dir, const ShardManifest& manifest);

// The transport: MPI_COMM_WORLD, byte strings in and out. Requires an MpiSession alive.
class Comm {
 public:
  Comm();
  [[nodiscard]] int rank() const { return rank_; }
  [[nodiscard]] int size() const { return size_; }

  // Combines every rank's status: OK on every rank when all are OK, otherwise the status of the
  // lowest failing rank on every rank (its message prefixed by "rank r: ").
  [[nodiscard]] Status Agree(const Status& local) const;
  // Root's bytes on every rank.
  [[nodiscard]] std::string Broadcast(const std::string& bytes, int root) const;
  // Every rank's bytes, by rank, on root (empty elsewhere).
  [[nodiscard]] std::vector<std::string> Gather(const std::string& bytes, int root) const;
  // Every rank's bytes, by rank, on every rank.
  [[nodiscard]] std::vector<std::string> AllGather(const std::string& bytes) const;
  // One step round the ring: sends bytes to rank + 1 and returns what rank - 1 sent.
  [[nodiscard]] std::string RingShift(const std::string& bytes) const;
  // Sum of a count over the ranks, on every rank.
  [[nodiscard]] std::uint64_t Sum(std::uint64_t value) const;
  void Barrier() const;
  // Bytes this rank has sent so far (payloads only), for the scaling bench.
  [[nodiscard]] std::uint64_t bytes_sent() const { return bytes_sent_; }

 private:
  int rank_ = 0, size_ = 1;
  mutable std::uint64_t bytes_sent_ = 0;
};

// MPI_Init_thread / MPI_Finalize for main (RAII).
class MpiSession {
 public:
  MpiSession(int* argc, char*** argv);
  ~MpiSession();
  MpiSession(const MpiSession&) = delete;
  MpiSession& operator=(const MpiSession&) = delete;
};

// Plain values packed into bytes and back, for what the ranks exchange: fixed-width integers,
// floats and doubles in the machine's byte order (every rank runs the same build).
class ByteWriter {
 public:
  template <typename T>
  void Put(const T& v) {
    static_assert(std::is_trivially_copyable_v<T>);
    out_.append(reinterpret_cast<const char*>(&v), sizeof(T));
  }
  template <typename T>
  void PutVector(const std::vector<T>& v) {
    static_assert(std::is_trivially_copyable_v<T>);
    Put<std::uint64_t>(v.size());
    out_.append(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(T));
  }
  void PutString(const std::string& s) {
    Put<std::uint64_t>(s.size());
    out_.append(s);
  }
  [[nodiscard]] std::string Take() { return std::move(out_); }

 private:
  std::string out_;
};

class ByteReader {
 public:
  explicit ByteReader(const std::string& bytes) : bytes_(bytes) {}
  template <typename T>
  [[nodiscard]] Status Get(T* v) {
    static_assert(std::is_trivially_copyable_v<T>);
    if (bytes_.size() - at_ < sizeof(T)) return Status::Corruption("a message from another rank is truncated");
    std::memcpy(v, bytes_.data() + at_, sizeof(T));
    at_ += sizeof(T);
    return Status::OK();
  }
  template <typename T>
  [[nodiscard]] Status GetVector(std::vector<T>* v) {
    std::uint64_t n = 0;
    SHAPEDB_RETURN_IF_ERROR(Get(&n));
    if (n > (bytes_.size() - at_) / sizeof(T)) return Status::Corruption("a message from another rank is truncated");
    v->resize(n);
    std::memcpy(v->data(), bytes_.data() + at_, n * sizeof(T));
    at_ += n * sizeof(T);
    return Status::OK();
  }
  [[nodiscard]] Status GetString(std::string* s) {
    std::uint64_t n = 0;
    SHAPEDB_RETURN_IF_ERROR(Get(&n));
    if (n > bytes_.size() - at_) return Status::Corruption("a message from another rank is truncated");
    *s = bytes_.substr(at_, n);
    at_ += n;
    return Status::OK();
  }
  [[nodiscard]] bool done() const { return at_ == bytes_.size(); }

 private:
  const std::string& bytes_;
  std::size_t at_ = 0;
};

// A file's whole content; IOError when it cannot be read. (A file one rank reads travels to
// the others as bytes: the ranks need not share a file system.)
[[nodiscard]] Result<std::string> ReadWholeFile(const std::string& path);

// Bytes in a temporary file of this process's, named with `extension` (".off", ...) so that the
// mesh readers know its format; removed with the object.
class ScopedTempFile {
 public:
  ScopedTempFile(const std::string& bytes, const std::string& extension);
  ~ScopedTempFile();
  ScopedTempFile(const ScopedTempFile&) = delete;
  ScopedTempFile& operator=(const ScopedTempFile&) = delete;
  [[nodiscard]] const Status& status() const { return status_; }  // IOError when it could not be written
  [[nodiscard]] const std::string& path() const { return path_; }

 private:
  std::string path_;
  Status status_;
};

// A dense matrix (its shape, then its values row by row) into bytes and back.
template <typename Matrix>
void PutMatrix(ByteWriter* w, const Matrix& m) {
  w->Put<std::uint64_t>(static_cast<std::uint64_t>(m.rows()));
  w->Put<std::uint64_t>(static_cast<std::uint64_t>(m.cols()));
  using T = typename Matrix::Scalar;
  std::vector<T> v(static_cast<std::size_t>(m.size()));
  Eigen::Map<Eigen::Matrix<T, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(v.data(), m.rows(), m.cols()) = m;
  w->PutVector(v);
}

template <typename Matrix>
Status GetMatrix(ByteReader* r, Matrix* m) {
  std::uint64_t rows = 0, cols = 0;
  using T = typename Matrix::Scalar;
  std::vector<T> v;
  SHAPEDB_RETURN_IF_ERROR(r->Get(&rows));
  SHAPEDB_RETURN_IF_ERROR(r->Get(&cols));
  SHAPEDB_RETURN_IF_ERROR(r->GetVector(&v));
  if (v.size() != rows * cols) return Status::Corruption("a matrix from another rank is malformed");
  *m = Eigen::Map<const Eigen::Matrix<T, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
      v.data(), static_cast<Eigen::Index>(rows), static_cast<Eigen::Index>(cols));
  return Status::OK();
}

}  // namespace shapedb::mpi
