// Exact maintenance of R-truncated distinction at one scale (dissertation §6.2, SPEC 3):
// every descriptor of a classified mesh keeps its R-list, the R nearest other classified
// meshes with the distance of their nearest descriptor, sorted by (distance, mesh), and its
// truncated distinction score (the metric over the first R, normalized by the full ideal).
// Internally a list holds the exact first L meshes for some R <= L <= R + spare (or all of
// them when fewer exist); a removal that leaves fewer than R searches the cover tree again.
// Memory: 8 bytes per list entry (R + spare slots per descriptor), plus the descriptors and
// the cover tree; linear in the number of meshes.
// Inserting or removing a classified mesh updates exactly the lists it enters or leaves, and
// rescores those whose first R entries changed and every descriptor whose class changed size;
// the result always equals a computation from scratch on the same descriptors
// (RListMaintainer::FromScratch, the oracle).
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <utility>
#include <vector>

#include "engine/distinction/metrics.h"
#include "index/nearest_index.h"
#include "shapedb/options.h"

namespace shapedb::index {

struct RListOptions {
  int r = kDefaultMaintainedR;  // meshes per list
  int spare = -1;  // extra entries kept beyond R, so that most removals only shorten
                   // a list instead of searching again; < 0: R / 2
  engine::DistinctionMetric metric = engine::DistinctionMetric::kDcg;
  // How an insert finds the lists the new mesh enters: true, every existing descriptor's
  // distance to the new mesh by one blocked matrix product (exact, and on the PSB's 51-d
  // descriptors much faster); false, the cover tree's reverse-range search with each list's
  // threshold as its weight (our exact form of §6.2.4's N neighbours and index of Rdist).
  bool scan_candidates = true;
};

// What an insert or remove changed, for the caller to write and to measure.
struct RListChanges {
  std::set<Label> lists;           // descriptors whose list changed, spare entries included (and the new mesh's own)
  std::set<Label> prefixes;        // of those, the ones whose first R entries (the R-list proper) changed
  std::set<Label> scores;          // descriptors whose score may have changed and was recomputed: the
                                   // prefixes, and every descriptor of a class that changed size
  std::set<std::uint64_t> meshes;  // meshes owning any of these (selections and lists to write)
  // How the lists changed, so that a store can write small edits instead of whole lists: a
  // list in `replaced` got new contents wholesale (a new mesh's own list, or a search again);
  // every other list in `lists` became what applying its splices, in order, to its previous
  // contents gives: (list[0, position) ++ inserted ++ list[position + erase, end))[0, length).
  struct Splice {
    Label label;
    std::uint32_t position = 0;
    std::uint32_t erase = 0;
    std::optional<MeshNeighbor> inserted;
    std::uint32_t length = 0;
  };
  std::vector<Splice> splices;
  std::set<Label> replaced;

  // Adds a later call's changes (splices after these ones), emptying other.
  void Append(RListChanges&& other);
};

// The entries a list holds: R plus the spare ones (R / 2 when options.spare < 0).
[[nodiscard]] inline std::size_t RListCapacity(const RListOptions& options) {
  return static_cast<std::size_t>(options.r + (options.spare < 0 ? options.r / 2 : options.spare));
}

// What a descriptor's distinction records are made from (api/maintained_distinction.h): its
// list of other classified meshes, the list's distances and the descriptor's score. The
// maintainer is one; a sharded build's lists of one shard (mpi/), computed against every shard,
// are the other, so that both make their records with one function.
class RListView {
 public:
  // A list entry as a store keeps it: the mesh and which of its descriptors is the nearest.
  using StoredEntry = std::pair<std::uint64_t, std::uint32_t>;
  virtual ~RListView() = default;
  // The classified meshes the lists run over (all of them, on every shard).
  [[nodiscard]] virtual std::size_t mesh_count() const = 0;
  // A descriptor's list length (0 when it has none), the distance of entry i (< length), its
  // entries and its score (NaN when it has no list).
  [[nodiscard]] virtual std::size_t ListLength(Label label) const = 0;
  [[nodiscard]] virtual double ListDistance(Label label, std::size_t i) const = 0;
  [[nodiscard]] virtual std::vector<StoredEntry> StoredList(Label label) const = 0;
  [[nodiscard]] virtual double Score(Label label) const = 0;
};

class RListMaintainer final : public RListView {
 public:
  RListMaintainer(int dimension, RListOptions options);

  // Adds a classified mesh: its #P by dimension descriptors (row-major floats) and class.
  [[nodiscard]] Status Insert(std::uint64_t mesh, int class_id, const std::vector<float>& descriptors,
                              RListChanges* changes);
  // Removes a mesh added before.
  [[nodiscard]] Status Remove(std::uint64_t mesh, RListChanges* changes);

  // One mesh of a bulk load: id, class (>= 0) and #P by dimension descriptors, row-major.
  struct BulkMesh {
    std::uint64_t mesh = 0;
    int class_id = 0;
    std::vector<float> descriptors;
  };

  // Replaces the whole state by the given meshes, every list computed from scratch (exact,
  // by ExactMeshLists). Requires an empty maintainer.
  [[nodiscard]] Status BuildAll(std::vector<BulkMesh> meshes);
  // A load from stored lists, in three steps so that the lists need not all be in memory at
  // once: BeginLoad indexes the meshes (requires an empty maintainer); LoadList takes each
  // descriptor's stored list (its exact first L entries, min(R, meshes - 1) <= L <= R + spare,
  // as StoredList gives them), in any order; FinishLoad checks that every descriptor got one.
  // Distances are measured again, so the state equals the one that was stored; a malformed
  // list is Corruption naming the descriptor.
  [[nodiscard]] Status BeginLoad(std::vector<BulkMesh> meshes);
  [[nodiscard]] Status LoadList(Label label, const std::vector<StoredEntry>& list);
  [[nodiscard]] Status FinishLoad();
  // The three steps with the lists of every descriptor, mesh by mesh and point by point.
  [[nodiscard]] Status LoadAll(std::vector<BulkMesh> meshes, const std::vector<std::vector<StoredEntry>>& lists);

  // The list of a descriptor: its exact first L meshes (R <= L <= R + spare, or all other
  // meshes when fewer), each with the distance of its nearest descriptor; empty when the label
  // is not indexed. Distances are not kept but measured again (index::Distance, as the list
  // was ordered by), so materializing a whole list costs L distances.
  [[nodiscard]] std::vector<MeshNeighbor> List(Label label) const;
  // The same entries without distances, as a store keeps them.
  [[nodiscard]] std::vector<StoredEntry> StoredList(Label label) const override;
  // Its length (0 when not indexed), and the distance of entry i (< length).
  [[nodiscard]] std::size_t ListLength(Label label) const override;
  [[nodiscard]] double ListDistance(Label label, std::size_t i) const override;
  [[nodiscard]] double Score(Label label) const override;
  [[nodiscard]] std::size_t descriptor_count() const { return descriptor_count_; }
  [[nodiscard]] std::size_t mesh_count() const override { return meshes_.size(); }
  [[nodiscard]] const RListOptions& options() const { return options_; }
  // Bytes the state holds, by part (for the memory table of maintained distinction).
  struct Memory {
    std::size_t lists = 0;        // list entries (8 bytes each, R + spare slots per descriptor)
    std::size_t descriptors = 0;  // the maintainer's copy of the descriptors
    std::size_t per_list = 0;     // lengths, scores and limits
    std::size_t tree = 0;         // the cover tree (its nodes and its copy of the descriptors)
  };
  [[nodiscard]] Memory MemoryUse() const;

  // Every list and score computed from nothing, by brute force, for the given meshes: the
  // oracle the maintained state must equal.
  struct Snapshot {
    std::map<Label, std::vector<MeshNeighbor>> lists;
    std::map<Label, double> scores;
  };
  [[nodiscard]] Snapshot Export() const;
  [[nodiscard]] Snapshot FromScratch() const;

 private:
  // A list entry: the mesh (by its ordinal in this maintainer), its nearest point, and its
  // distance rounded to float16 as a hint. The exact distance is measured again where it is
  // needed (limits, RTD rows); an insert's bisection decides on the hint wherever rounding
  // cannot change the answer. 8 bytes: the lists were 24-byte entries in vectors of growing
  // capacity, most of the memory of maintained distinction.
  struct Slot {
    std::uint32_t mesh = 0;
    std::uint16_t point = 0;
    std::uint16_t hint = 0;  // float16 bits of the distance (+inf beyond its range)
  };
  [[nodiscard]] static Slot MakeSlot(std::uint32_t mesh, std::uint32_t point, double distance);
  // Whether e sorts before the entry of slot s in descriptor x's list, by (distance, mesh,
  // point): on the hint when it decides, else by the distance measured again.
  [[nodiscard]] bool SortsBefore(const MeshNeighbor& e, const float* x, Slot s) const;
  // A mesh with its descriptors' lists and scores, by point: lists live beside their mesh,
  // each in a fixed run of R + spare slots of one array.
  struct MeshEntry {
    std::uint64_t id = 0;
    std::uint32_t ordinal = 0;
    int class_id = -1;
    std::vector<float> descriptors;     // #P by d
    std::vector<Slot> slots;            // #P by capacity
    std::vector<std::uint32_t> length;  // #P
    std::vector<double> scores;         // #P
    std::vector<double> limits;         // #P: Threshold(list).distance, what an insert reads
                                        // for every descriptor before its list
    std::vector<char> loaded;           // #P during a load: whether LoadList gave the list
  };
  [[nodiscard]] std::size_t Rows(const MeshEntry& m) const {
    return m.descriptors.size() / static_cast<std::size_t>(d_);
  }
  [[nodiscard]] std::size_t capacity() const { return static_cast<std::size_t>(options_.r + options_.spare); }
  [[nodiscard]] const float* Row(const MeshEntry& m, std::size_t p) const {
    return &m.descriptors[p * static_cast<std::size_t>(d_)];
  }
  [[nodiscard]] Slot* ListOf(MeshEntry& m, std::size_t p) const { return &m.slots[p * capacity()]; }
  [[nodiscard]] const Slot* ListOf(const MeshEntry& m, std::size_t p) const { return &m.slots[p * capacity()]; }
  // The entry a slot names, as a MeshNeighbor of descriptor x (its distance measured).
  [[nodiscard]] MeshNeighbor EntryOf(const float* x, Slot s) const;
  // The list's threshold: (distance, mesh) of its last entry, or +inf while it is short.
  [[nodiscard]] std::pair<double, std::uint64_t> Threshold(const MeshEntry& m, std::size_t p) const;
  // Replaces a list by `list` (sorted, at most capacity entries).
  void SetList(MeshEntry* m, std::size_t p, const std::vector<MeshNeighbor>& list);
  // After the list of point p of m changed: its limit, and its weight in the tree when inserts
  // search the tree (scan_candidates false).
  void ListChanged(MeshEntry* m, std::size_t p);
  // The distance of the last entry of a list of at least R entries, else +inf.
  [[nodiscard]] double LimitOf(const MeshEntry& m, std::size_t p) const;
  // After every list was written by a bulk step: every limit, score and tree weight.
  void FinishLists();
  [[nodiscard]] double ComputeScore(const MeshEntry& m, std::size_t p) const;
  // Distance from a descriptor to a mesh's nearest descriptor, and which one (lower point on ties).
  [[nodiscard]] MeshNeighbor MeshDistance(const float* x, const MeshEntry& mesh) const;
  // Rescores every descriptor of class_id (none for -1) and every one in changes->prefixes
  // (lists whose first R entries changed); a change beyond R leaves a score as it was.
  void Rescore(int class_id, RListChanges* changes);
  // Indexes bulk meshes (the first step of BuildAll and of a load).
  Status IndexAll(std::vector<BulkMesh> meshes);
  // Adds a mesh's entry (an ordinal, its class) without lists; it must not be indexed.
  MeshEntry& AddEntry(std::uint64_t mesh, int class_id, std::vector<float> descriptors);
  [[nodiscard]] const MeshEntry* Find(std::uint64_t mesh) const;

  int d_;
  RListOptions options_;
  std::unique_ptr<NearestIndex> tree_;
  std::map<std::uint64_t, MeshEntry> meshes_;  // by id: (mesh, point) order everywhere
  // By ordinal: the entry (map nodes are stable) or null when the ordinal is free. Ordinals
  // are reused: a removed mesh leaves no list that names it.
  std::vector<const MeshEntry*> by_ordinal_;
  std::vector<std::uint32_t> free_ordinals_;
  std::map<int, int> class_size_;
  std::size_t descriptor_count_ = 0;
  bool loading_ = false;
};

}  // namespace shapedb::index
