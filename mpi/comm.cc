#include "mpi/comm.h"

#include <mpi.h>
#include <signal.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>

#include <unistd.h>

#include <nlohmann/json.hpp>

#include "api/wire.h"

namespace shapedb::mpi {
namespace fs = std::filesystem;

std::string ManifestPath(const std::string& dir) { return (fs::path(dir) / kShardManifestName).string(); }

std::string ShardPath(const std::string& dir, std::uint32_t shard) {
  char name[32];
  std::snprintf(name, sizeof(name), "shard-%03u", shard);
  return (fs::path(dir) / name).string();
}

Result<ShardManifest> ReadManifest(const std::string& dir) {
  const std::string path = ManifestPath(dir);
  std::ifstream in(path);
  if (!in) return Status::NotFound(path + ": no sharded database here (run init first)");
  const nlohmann::json j = nlohmann::json::parse(in, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded() || !j.is_object()) return Status::Corruption(path + ": not JSON");
  const auto field = [&](const char* name) -> const nlohmann::json* {
    const auto it = j.find(name);
    return it == j.end() ? nullptr : &*it;
  };
  const nlohmann::json* format = field("format");
  if (format == nullptr || !format->is_string() || format->get<std::string>() != kManifestFormat) {
    return Status::Corruption(path + ": not a shapedb-shards manifest");
  }
  ShardManifest m;
  const nlohmann::json* version = field("version");
  const nlohmann::json* shards = field("shards");
  const nlohmann::json* rule = field("rule");
  const nlohmann::json* next_id = field("next_id");
  const nlohmann::json* generation = field("generation");
  const nlohmann::json* built = field("built");
  if (version == nullptr || !version->is_number_integer() || shards == nullptr || !shards->is_number_unsigned() ||
      rule == nullptr || !rule->is_string() || next_id == nullptr || !next_id->is_number_unsigned() ||
      generation == nullptr || !generation->is_number_unsigned() || built == nullptr || !built->is_boolean()) {
    return Status::Corruption(path + ": a field is missing or has the wrong type");
  }
  m.version = version->get<int>();
  if (m.version != kManifestVersion) {
    return Status::Corruption(path + ": manifest version " + std::to_string(m.version) + " (this build reads " +
                              std::to_string(kManifestVersion) + ")");
  }
  const std::uint64_t p = shards->get<std::uint64_t>();
  if (p < 1 || p > 65536) return Status::Corruption(path + ": shards out of range");
  m.shards = static_cast<std::uint32_t>(p);
  m.rule = rule->get<std::string>();
  if (m.rule != kIdModShards) return Status::Corruption(path + ": unknown rule '" + m.rule + "'");
  m.next_id = next_id->get<std::uint64_t>();
  m.generation = generation->get<std::uint64_t>();
  m.built = built->get<bool>();
  return m;
}

Status WriteManifest(const std::string& dir, const ShardManifest& m) {
  const nlohmann::json j = {
      {"format", kManifestFormat}, {"version", m.version},       {"shards", m.shards}, {"rule", m.rule},
      {"next_id", m.next_id},      {"generation", m.generation}, {"built", m.built}};
  const std::string path = ManifestPath(dir), tmp = path + ".tmp";
  const std::string text = j.dump(2) + "\n";
  std::FILE* f = std::fopen(tmp.c_str(), "wb");
  if (f == nullptr) return Status::IOError(tmp + ": cannot write");
  const bool written =
      std::fwrite(text.data(), 1, text.size(), f) == text.size() && std::fflush(f) == 0 && fsync(fileno(f)) == 0;
  if (std::fclose(f) != 0 || !written) return Status::IOError(tmp + ": write failed");
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) return Status::IOError(path + ": " + ec.message());
  return Status::OK();
}

namespace {

// Counts cross MPI as int; larger messages are refused rather than truncated.
Result<int> Count(std::size_t n) {
  if (n > static_cast<std::size_t>(std::numeric_limits<int>::max())) {
    return Status::NotSupported("a message between ranks is over 2 GiB");
  }
  return static_cast<int>(n);
}

int CountOrAbort(std::size_t n) {
  Result<int> c = Count(n);
  if (!c.ok()) {
    std::fprintf(stderr, "shapedb-mpi: %s\n", c.status().ToString().c_str());
    MPI_Abort(MPI_COMM_WORLD, 2);
  }
  return *c;
}

}  // namespace

Comm::Comm() {
  MPI_Comm_rank(MPI_COMM_WORLD, &rank_);
  MPI_Comm_size(MPI_COMM_WORLD, &size_);
}

Status Comm::Agree(const Status& local) const {
  // The lowest failing rank, then its status broadcast from it.
  const int mine = local.ok() ? size_ : rank_;
  int first = size_;
  MPI_Allreduce(&mine, &first, 1, MPI_INT, MPI_MIN, MPI_COMM_WORLD);
  if (first == size_) return Status::OK();
  ByteWriter w;
  if (rank_ == first) PutStatus(&w, local);
  const std::string bytes = Broadcast(w.Take(), first);
  ByteReader r(bytes);
  Status theirs;
  if (!GetStatus(&r, &theirs).ok() || theirs.ok()) return Status::Internal("rank " + std::to_string(first) + " failed");
  // A status that already names its rank (agreed before) keeps its message.
  const std::string prefix = "rank " + std::to_string(first) + ": ";
  if (theirs.message().rfind("rank ", 0) == 0) return theirs;
  return Status::FromCode(theirs.code(), prefix + theirs.message());
}

std::string Comm::Broadcast(const std::string& bytes, int root) const {
  std::uint64_t n = rank_ == root ? bytes.size() : 0;
  MPI_Bcast(&n, 1, MPI_UINT64_T, root, MPI_COMM_WORLD);
  std::string out = rank_ == root ? bytes : std::string(n, '\0');
  if (rank_ == root) bytes_sent_ += n * static_cast<std::uint64_t>(size_ - 1);
  if (n > 0) MPI_Bcast(out.data(), CountOrAbort(n), MPI_BYTE, root, MPI_COMM_WORLD);
  return out;
}

std::vector<std::string> Comm::Gather(const std::string& bytes, int root) const {
  const int n = CountOrAbort(bytes.size());
  std::vector<int> counts(static_cast<std::size_t>(size_)), offsets(static_cast<std::size_t>(size_));
  MPI_Gather(&n, 1, MPI_INT, counts.data(), 1, MPI_INT, root, MPI_COMM_WORLD);
  std::string all;
  if (rank_ == root) {
    std::size_t total = 0;
    for (int r = 0; r < size_; ++r) {
      offsets[static_cast<std::size_t>(r)] = CountOrAbort(total);
      total += static_cast<std::size_t>(counts[static_cast<std::size_t>(r)]);
    }
    CountOrAbort(total);
    all.resize(total);
  } else {
    bytes_sent_ += bytes.size();
  }
  MPI_Gatherv(bytes.data(), n, MPI_BYTE, all.data(), counts.data(), offsets.data(), MPI_BYTE, root, MPI_COMM_WORLD);
  std::vector<std::string> out;
  if (rank_ != root) return out;
  for (int r = 0; r < size_; ++r) {
    out.push_back(all.substr(static_cast<std::size_t>(offsets[static_cast<std::size_t>(r)]),
                             static_cast<std::size_t>(counts[static_cast<std::size_t>(r)])));
  }
  return out;
}

std::vector<std::string> Comm::AllGather(const std::string& bytes) const {
  const int n = CountOrAbort(bytes.size());
  std::vector<int> counts(static_cast<std::size_t>(size_)), offsets(static_cast<std::size_t>(size_));
  MPI_Allgather(&n, 1, MPI_INT, counts.data(), 1, MPI_INT, MPI_COMM_WORLD);
  std::size_t total = 0;
  for (int r = 0; r < size_; ++r) {
    offsets[static_cast<std::size_t>(r)] = CountOrAbort(total);
    total += static_cast<std::size_t>(counts[static_cast<std::size_t>(r)]);
  }
  CountOrAbort(total);
  std::string all(total, '\0');
  bytes_sent_ += bytes.size() * static_cast<std::uint64_t>(size_ - 1);
  MPI_Allgatherv(bytes.data(), n, MPI_BYTE, all.data(), counts.data(), offsets.data(), MPI_BYTE, MPI_COMM_WORLD);
  std::vector<std::string> out;
  for (int r = 0; r < size_; ++r) {
    out.push_back(all.substr(static_cast<std::size_t>(offsets[static_cast<std::size_t>(r)]),
                             static_cast<std::size_t>(counts[static_cast<std::size_t>(r)])));
  }
  return out;
}

std::string Comm::RingShift(const std::string& bytes) const {
  const int next = (rank_ + 1) % size_, prev = (rank_ + size_ - 1) % size_;
  std::uint64_t n = bytes.size(), incoming = 0;
  MPI_Sendrecv(&n, 1, MPI_UINT64_T, next, 0, &incoming, 1, MPI_UINT64_T, prev, 0, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
  std::string out(incoming, '\0');
  bytes_sent_ += n;
  MPI_Sendrecv(bytes.data(), CountOrAbort(n), MPI_BYTE, next, 1, out.data(), CountOrAbort(incoming), MPI_BYTE, prev, 1,
               MPI_COMM_WORLD, MPI_STATUS_IGNORE);
  return out;
}

MpiSession::MpiSession(int* argc, char*** argv) {
  int provided = 0;
  // Serialized: one thread at a time calls MPI (a sharded server's request threads take turns;
  // TBB's workers compute between the calls and never call it).
  MPI_Init_thread(argc, argv, MPI_THREAD_SERIALIZED, &provided);
}

MpiSession::~MpiSession() { MPI_Finalize(); }

namespace {

// The test hook of MpiShards::Commit.
void MaybeDie(const Comm& comm, const char* step) {
  const char* at = std::getenv("SHAPEDB_MPI_KILL_AT");
  if (at == nullptr || std::strcmp(at, step) != 0) return;
  const char* rank = std::getenv("SHAPEDB_MPI_KILL_RANK");
  if (comm.rank() == (rank != nullptr ? std::atoi(rank) : 0)) ::kill(::getpid(), SIGKILL);
}

}  // namespace

MpiShards::MpiShards(const Comm& comm, std::string dir, ShardManifest manifest)
    : comm_(comm), dir_(std::move(dir)), manifest_(std::move(manifest)) {}

std::string MpiShards::Broadcast(const std::string& bytes, std::uint32_t root) {
  return comm_.Broadcast(bytes, static_cast<int>(root));
}

std::vector<std::string> MpiShards::Gather(const std::string& bytes, std::uint32_t root) {
  return comm_.Gather(bytes, static_cast<int>(root));
}

Status MpiShards::Commit(ShardWrite& write, bool sync) {
  if (count() == 1) return write.Direct(sync);
  ShardManifest next = manifest_;
  ++next.generation;
  const Status prepared = write.Prepare(next.generation);
  MaybeDie(comm_, "prepared");  // this rank prepared, the others may not know yet
  SHAPEDB_RETURN_IF_ERROR(comm_.Agree(prepared));
  SHAPEDB_RETURN_IF_ERROR(comm_.Agree(comm_.rank() == 0 ? WriteManifest(dir_, next) : Status::OK()));
  manifest_ = next;
  MaybeDie(comm_, "committed");
  // Committed: from here a failure is repaired by recovery, never rolled back.
  return comm_.Agree(write.Apply(next.generation));
}

Result<Shards::Committed> MpiShards::LastCommit() const { return Committed{manifest_.generation, manifest_.next_id}; }

}  // namespace shapedb::mpi
