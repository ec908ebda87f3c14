// Maintained distinction (SPEC 3, dissertation chapter 6): a database built with
// BuildOptions::maintained keeps the R-list of every descriptor in the lists (InLists) in the store and, in
// memory, in one RListMaintainer per scale; every insert, remove and reclassification updates
// the lists, scores, RTD prefixes and feature selections it changes, and adds every changed
// record to the same atomic batch as the change itself.
//
// The in-memory state is derived: rebuilt from the store at the first write after opening,
// and dropped whenever a write that touched it fails (it then describes a state that was never
// committed) or when a build replaces what it was built on.
//
// On one shard of several (api/shards.h) the state holds the lists of that shard's meshes
// only, over every shard's listed meshes: each write's steps exchange what the lists need
// (the new mesh's rows, the nearest meshes of each shard, the lists searched again), and a
// load takes the other shards' descriptors round the ring. Every method is then a collective.
//
// Locking: MaintainedDistinction is the writer's. Every method but load_seconds() requires the
// database's writer lock; load_seconds() may be called from any thread.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "api/prepared_mesh.h"
#include "api/shards.h"
#include "index/rlist_maintainer.h"
#include "shapedb/types.h"
#include "storage/store.h"

namespace shapedb {

// What a write cost under the writer lock (describing excluded), for benches.
struct WriteStats {
  double seconds = 0;                 // the whole write
  std::uint64_t lists_changed = 0;    // maintained R-lists it changed (0 when not maintained)
  std::uint64_t records_written = 0;  // distinction, RTD and feature records it rewrote
  double maintain_seconds = 0;        // of `seconds`, updating the in-memory lists and scores
  double records_seconds = 0;         // computing, encoding and comparing the changed records
  double commit_seconds = 0;          // the atomic store write
  std::uint64_t batch_bytes = 0;
};

// The in-memory state: per scale the R-list maintainer over the listed meshes' compressed
// descriptors (of the distinction state's type), and per mesh what reselecting its features
// and rewriting its records need.
struct MaintainedState {
  storage::DistinctionState state;
  std::vector<storage::LikelihoodModel> models;  // per scale
  std::vector<std::unique_ptr<index::RListMaintainer>> scales;
  std::map<std::string, int> class_ids;
  struct MeshCache {
    PointMatrix positions;
    double mean_distance = 0;
    std::vector<std::vector<float>> likelihood, predicted;  // per scale
    bool classified = false;  // has a distinction class: its descriptors are scored
    bool listed = false;      // in the lists, with lists and an RTD of its own (InLists)
    // Per scale, the stored encodings of the distinction, RTD and feature records once a
    // write has read or written them: later writes compare against these instead of reading
    // thousands of records back (nullopt: not known, read the store).
    std::vector<std::array<std::optional<std::string>, 3>> stored;
    // Per scale, the RTD distances (#P by ranks) of the cached RTD encoding and the last rank
    // they were made with (-1: none). A row changes only with the first R entries of its
    // list, so a write recomputes only those rows: reading every list's ranks of every
    // touched mesh was most of the time of computing its records.
    std::vector<std::vector<float>> rtd_rows;
    std::vector<int> rtd_length;
  };
  std::map<MeshId, MeshCache> meshes;  // the meshes this shard holds

  // The id of a class, numbered in order of first use.
  int ClassId(const std::string& name) {
    return class_ids.emplace(name, static_cast<int>(class_ids.size())).first->second;
  }
  [[nodiscard]] DescriptorType descriptor() const { return static_cast<DescriptorType>(state.descriptor_type); }
  [[nodiscard]] storage::DescriptorKind kind() const { return storage::PcaKind(descriptor()); }
};

// The records of one mesh at one scale in maintained mode: scores and RTD prefix from the
// maintainer's lists (NaN scores when unclassified, no RTD rows when not listed), features selected by the
// scores (or least likely first where unscored, SelectionPriority). Without with_rtd the RTD record is left empty and
// rtd_length says what it would be made with. A batch build in maintained mode makes its
// records with this function too, so both agree to the bit.
struct MeshScaleRecords {
  storage::DistinctionRecord dist;
  storage::RtdRecord rtd;
  storage::FeatureRecord features;
  int list_length = 0;  // of every list of the state: min(R, listed meshes - 1)
  int rtd_length = 0;   // the last rank of the RTD record
};
[[nodiscard]] MeshScaleRecords MaintainedMeshRecords(const index::RListMaintainer& m, MeshId id,
                                                     const MaintainedState::MeshCache& c, std::size_t scale,
                                                     const storage::DistinctionState& state, int points,
                                                     bool with_rtd = true);
// A descriptor's stored list: its whole maintained list (R to R + R/2 entries).
[[nodiscard]] storage::RListRecord MaintainedList(const index::RListMaintainer& m, index::Label label,
                                                  std::uint64_t generation);

class MaintainedDistinction {
 public:
  // store and config must outlive this object.
  MaintainedDistinction(const storage::Store* store, const storage::DescriptorConfig* config,
                        std::shared_ptr<Shards> shards);
  MaintainedDistinction(const MaintainedDistinction&) = delete;
  MaintainedDistinction& operator=(const MaintainedDistinction&) = delete;

  // Whether writes maintain distinction: the stored state is maintained and complete, and was
  // built on `bases` (the current PCA generation, complete). Loads the in-memory state from the
  // store the first time it is true.
  [[nodiscard]] Result<bool> Ready(const PcaSet& bases);

  // Each updates the in-memory state for one change and adds every record the change alters to
  // batch (after the change's own records: an insert's meshes have their ids). Require Ready.
  // On shards: `meshes` are every shard's (described where held), `info` the mesh's record.
  // On failure the caller must Drop (DatabaseImpl's write helper does, in one place).
  [[nodiscard]] Status Insert(const std::vector<PreparedMesh>& meshes, const PcaSet& bases,
                              storage::Store::Batch* batch, WriteStats* stats);
  [[nodiscard]] Status Remove(const MeshInfo& info, storage::Store::Batch* batch, WriteStats* stats);
  [[nodiscard]] Status SetClass(const MeshInfo& info, const std::string& class_name, storage::Store::Batch* batch,
                                WriteStats* stats);

  // Forgets the in-memory state; the next Ready loads it again from the store.
  void Drop();
  // Takes the state a batch build made along with the records it wrote (null: none).
  void Adopt(std::unique_ptr<MaintainedState> state);

  // Seconds this process took to load the state from the store (0: not loaded, or adopted).
  [[nodiscard]] double load_seconds() const { return load_seconds_.load(); }
  // The in-memory state, null when none is held.
  [[nodiscard]] const MaintainedState* state() const { return state_.get(); }

  // Bytes the in-memory state holds, by structure (all scales together).
  struct Memory {
    std::size_t lists = 0;        // R-list entries
    std::size_t per_list = 0;     // each list's length, score and limit
    std::size_t descriptors = 0;  // the maintainers' copies of the compressed descriptors
    std::size_t trees = 0;        // the cover trees
    std::size_t meshes = 0;       // per mesh: sample points, likelihood and predicted distinction
    std::size_t caches = 0;       // per mesh: stored record encodings and RTD rows kept for writes
    std::size_t models = 0;       // the likelihood models
    [[nodiscard]] std::size_t total() const {
      return lists + per_list + descriptors + trees + meshes + caches + models;
    }
  };
  [[nodiscard]] Memory MemoryUse() const;

 private:
  [[nodiscard]] Status Load(const PcaSet& bases);
  // A listed mesh (class_id -1: unclassified) into the lists of every scale (`rows` per scale: its compressed
  // descriptors, given where it is held), and out of them.
  [[nodiscard]] Status AddToLists(MeshId id, int class_id, std::vector<std::vector<float>> rows,
                                  std::vector<index::RListChanges>* changes, WriteStats* stats);
  [[nodiscard]] Status RemoveFromLists(MeshId id, std::vector<index::RListChanges>* changes, WriteStats* stats);
  // Adds to batch the records at one scale of changes.meshes (those still present) that differ
  // from the stored ones, and the changed R-lists: whole when replaced, else as edits.
  [[nodiscard]] Status PutRecords(std::size_t scale, const index::RListChanges& changes, storage::Store::Batch* batch,
                                  WriteStats* stats);

  const storage::Store* store_;
  const storage::DescriptorConfig* config_;
  const std::shared_ptr<Shards> shards_;
  std::unique_ptr<MaintainedState> state_;
  std::atomic<double> load_seconds_{0};
};

}  // namespace shapedb
