// Exact maintenance of R-truncated distinction at one scale (dissertation §6.2, SPEC 3):
// every descriptor of a mesh it holds keeps its R-list, the R nearest other meshes with the
// distance of their nearest descriptor, sorted by (distance, mesh), and its truncated
// distinction score (the metric over the first R, normalized by the full ideal). A mesh of
// class -1 (unclassified, in a state that lists every mesh) has lists but no scores, and in
// other lists is neither a hit nor a miss (engine::RelevantRanks).
// Internally a list holds the exact first L meshes for some R <= L <= R + spare (or all of
// them when fewer exist); a removal that leaves fewer than R searches again (one blocked
// product over every held descriptor for all the lists it shortened).
// Memory: 8 bytes per list entry (R + spare slots per descriptor), plus the descriptors (and a
// cover tree, only where inserts search one: scan_candidates false); linear in the number of
// meshes.
// Inserting or removing a mesh updates exactly the lists it enters or leaves, and
// rescores those whose first R entries changed (and, unless scores are kept as gains
// (RListOptions::score_gains), every descriptor whose class changed size);
// the result always equals a computation from scratch on the same descriptors
// (RListMaintainer::FromScratch, the oracle).
//
// One shard of several (RListOptions::distributed): the maintainer holds the lists and the
// descriptors of its own shard's meshes, and knows every other classified mesh by its class
// only (AddRemote: the class sizes that scores divide by are every shard's). A list may then
// name a mesh whose descriptors are elsewhere, so every entry keeps its exact distance (8 more
// bytes), and what needs every shard's descriptors comes in steps around an exchange the
// caller makes (api/maintained_distinction.cc): an insert is planned here (the lists it enters
// here, its nearest meshes here), its own lists merged over every shard and applied; a
// remove leaves lists short here, which every shard searches again (NearestHere); a build and
// a load take the other shards' descriptors block by block (MergeBlock, MeasureBlock). With one
// shard the same steps run in place, and the lists are those of one database, to the bit.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <utility>
#include <vector>

#include "engine/distinction/metrics.h"
#include "index/approximate_lists.h"
#include "index/exact_lists.h"
#include "index/nearest_index.h"
#include "shapedb/options.h"

namespace shapedb::index {

struct RListOptions {
  int r = kDefaultMaintainedR;  // meshes per list
  int spare = -1;               // extra entries kept beyond R, so that most removals only shorten
                                // a list instead of searching again; < 0: R / 2
  engine::DistinctionMetric metric = engine::DistinctionMetric::kDcg;
  // How an insert finds the lists the new mesh enters: true, every existing descriptor's
  // distance to the new mesh by one blocked matrix product (exact, and on the PSB's 51-d
  // descriptors much faster); false, the cover tree's reverse-range search with each list's
  // threshold as its weight (our exact form of §6.2.4's N neighbours and index of Rdist).
  // Only false keeps a cover tree (about a quarter of the state's memory, and most of a load's
  // time); with true, a remove's searches again are blocked products as well.
  bool scan_candidates = true;
  // Lists may name meshes held by other shards (see the top of this file). Default false: one
  // database, whose lists' distances are measured again from its own descriptors.
  bool distributed = false;
  // How BuildAll computes the lists: search_breadth 0 (the default), exactly over every mesh;
  // > 0, their meshes proposed by an HNSW graph (index/approximate_lists.h: membership
  // approximate, distances exact). Not with `distributed` (a sharded build's lists are exact).
  // Inserts, removes and loads are the same either way.
  ApproximateListOptions approximate = {.search_breadth = 0};
  // Scores are kept as the metric's gain over the first R (engine::RankGain), which does not
  // depend on the class's size, instead of the gain over the class's ideal: a mesh entering or
  // leaving a class then rescores only the lists whose first R entries changed, not every
  // descriptor of the class, and a reader normalizes (NormalizedScore; the database divides by
  // the ideal of the class's size when it reads). Only for metrics whose score is such a gain
  // (engine::ScoreIsGainOverIdeal; ignored for the others); default false, the normalized
  // score kept and the class rescored (a state stored before it).
  bool score_gains = false;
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

// A list entry as a store keeps it: the mesh and which of its descriptors is the nearest.
using StoredEntry = std::pair<std::uint64_t, std::uint32_t>;

class RListMaintainer final {
 public:
  using StoredEntry = index::StoredEntry;

  RListMaintainer(int dimension, RListOptions options);

  // Adds a mesh: its #P by dimension descriptors (row-major floats) and class (-1: none).
  [[nodiscard]] Status Insert(std::uint64_t mesh, int class_id, const std::vector<float>& descriptors,
                              RListChanges* changes);
  // Removes a mesh added before.
  [[nodiscard]] Status Remove(std::uint64_t mesh, RListChanges* changes);

  // ---- the steps of Insert and Remove, for lists over several shards (distributed) ----

  // What inserting a mesh (its #P by dimension rows) means here: the lists of this shard it
  // enters (at which distance), and its own nearest meshes among this shard's (min(R + spare,
  // held meshes) per row), which the caller merges with every other shard's into its lists.
  struct InsertPlan {
    struct Entry {
      std::uint64_t mesh = 0;
      std::uint32_t point = 0;
      MeshNeighbor nearest;  // the new mesh's nearest descriptor to it
    };
    std::vector<Entry> enters;
    std::vector<std::vector<MeshNeighbor>> nearest_here;  // per new row
  };
  [[nodiscard]] Result<InsertPlan> PlanInsert(std::uint64_t mesh, const std::vector<float>& descriptors) const;
  // Carries a plan out: the mesh is counted in its class and enters the lists the plan found;
  // held here (rows non-null: its descriptors, and `lists`, one per row, its lists over every
  // shard) or elsewhere (rows null: its class only). Rescores as Insert does.
  [[nodiscard]] Status ApplyInsert(const InsertPlan& plan, std::uint64_t mesh, int class_id,
                                   const std::vector<float>* rows, const std::vector<std::vector<MeshNeighbor>>& lists,
                                   RListChanges* changes);
  // Takes a mesh (held here or elsewhere) out of its class and of every list here; the lists it
  // leaves shorter than R (while other meshes remain) are returned, to be searched again over
  // every shard and given to FinishRemove.
  [[nodiscard]] Result<std::vector<Label>> BeginRemove(std::uint64_t mesh, RListChanges* changes);
  // For each of the #Q by dimension rows `queries`, the `limit` nearest meshes held here other
  // than its `exclude` (one per row): a search again of shortened lists (all of a remove's at
  // once), or a shard's part of one over every shard.
  [[nodiscard]] std::vector<std::vector<MeshNeighbor>> NearestHere(const std::vector<float>& queries,
                                                                   const std::vector<std::uint64_t>& exclude,
                                                                   std::size_t limit) const;
  // What NearestHere asks to search the lists `labels` again: their descriptors and meshes.
  struct SearchAgain {
    std::vector<float> rows;
    std::vector<std::uint64_t> exclude;
  };
  [[nodiscard]] SearchAgain SearchAgainOf(const std::vector<Label>& labels) const;
  // The descriptor of a list held here (what a search again looks for).
  [[nodiscard]] const float* Descriptor(Label label) const;
  // The lists BeginRemove returned, each with its new contents (per label, nearest first), and
  // the rescoring of the class the mesh left (its class id) and of every list that changed.
  [[nodiscard]] Status FinishRemove(const std::vector<Label>& searched,
                                    const std::vector<std::vector<MeshNeighbor>>& lists, int class_id,
                                    RListChanges* changes);
  // The class of a mesh known here (held or not); -1 when unknown.
  [[nodiscard]] int ClassOf(std::uint64_t mesh) const;

  // One mesh of a bulk load: id, class (-1: unclassified) and #P by dimension descriptors, row-major.
  struct BulkMesh {
    std::uint64_t mesh = 0;
    int class_id = 0;
    std::vector<float> descriptors;
  };

  // Replaces the whole state by the given meshes, every list computed from scratch (exact,
  // by ExactMeshLists). Requires an empty maintainer. Distributed: the meshes held here, and
  // `remote` (mesh, class id) every listed mesh of the other shards, whose descriptors
  // MergeBlock then brings block by block; FinishLists ends the build.
  [[nodiscard]] Status BuildAll(std::vector<BulkMesh> meshes);
  [[nodiscard]] Status BuildHeld(std::vector<BulkMesh> meshes,
                                 const std::vector<std::pair<std::uint64_t, int>>& remote);
  // Another shard's listed meshes (ids and their #P by dimension rows, mesh by mesh): every
  // list here takes the nearest of them in (a build), or every entry naming one of them gets its
  // distance (a load).
  [[nodiscard]] Status MergeBlock(const std::vector<std::uint64_t>& ids, const std::vector<std::vector<float>>& rows);
  [[nodiscard]] Status MeasureBlock(const std::vector<std::uint64_t>& ids, const std::vector<std::vector<float>>& rows);
  // After the last block of a build: every limit and score.
  void FinishBuild() { FinishLists(); }
  // A load from stored lists, in three steps so that the lists need not all be in memory at
  // once: BeginLoad indexes the meshes (requires an empty maintainer); LoadList takes each
  // descriptor's stored list (its exact first L entries, min(R, meshes - 1) <= L <= R + spare,
  // as StoredList gives them), in any order; FinishLoad checks that every descriptor got one.
  // Distances are measured again, so the state equals the one that was stored; a malformed
  // list is Corruption naming the descriptor.
  [[nodiscard]] Status BeginLoad(std::vector<BulkMesh> meshes);
  // Distributed: the meshes held here, and the other shards' listed meshes by class, whose
  // distances MeasureBlock brings before FinishLoad.
  [[nodiscard]] Status BeginLoadHeld(std::vector<BulkMesh> meshes,
                                     const std::vector<std::pair<std::uint64_t, int>>& remote);
  [[nodiscard]] Status LoadList(Label label, const std::vector<StoredEntry>& list);
  [[nodiscard]] Status FinishLoad();
  // The three steps with the lists of every descriptor, mesh by mesh and point by point.
  [[nodiscard]] Status LoadAll(std::vector<BulkMesh> meshes, const std::vector<std::vector<StoredEntry>>& lists);

  // The list of a descriptor: its exact first L meshes (R <= L <= R + spare, or all other
  // meshes when fewer), each with the distance of its nearest descriptor; empty when the label
  // is not indexed. Distances are not kept but measured again (index::Distance, as the list
  // was ordered by), so materializing a whole list costs L distances.
  [[nodiscard]] std::vector<MeshNeighbor> List(Label label) const;
  // How a descriptor's list compares with its exact list over every mesh held here (one
  // process; what the deep check samples approximate lists by): the recall of its first
  // min(R, length) meshes (ListRecall), and whether every entry names its mesh's descriptor
  // nearest to this one, at the distance an exact list gives that mesh. Costs a scan of every
  // held descriptor.
  struct ListAudit {
    double recall = 1;
    bool nearest_points = true;
  };
  [[nodiscard]] ListAudit AuditList(Label label) const;
  // The same entries without distances, as a store keeps them.
  [[nodiscard]] std::vector<StoredEntry> StoredList(Label label) const;
  // Its length (0 when not indexed), and the distance of entry i (< length).
  [[nodiscard]] std::size_t ListLength(Label label) const;
  [[nodiscard]] double ListDistance(Label label, std::size_t i) const;
  // Its score as kept (NaN when it has no list or its mesh is unclassified): the gain where
  // options().score_gains, else the normalized score.
  [[nodiscard]] double Score(Label label) const;
  // Its score normalized by its class's ideal, whichever way it is kept (ScoreRanks' value).
  [[nodiscard]] double NormalizedScore(Label label) const;
  // Meshes of a class (every shard's; 0 when none).
  [[nodiscard]] int ClassSize(int class_id) const;
  // Descriptors held here (those with lists).
  [[nodiscard]] std::size_t descriptor_count() const { return descriptor_count_; }
  // The meshes the lists run over (every shard's).
  [[nodiscard]] std::size_t mesh_count() const { return meshes_.size(); }
  [[nodiscard]] const RListOptions& options() const { return options_; }
  [[nodiscard]] int dimension() const { return d_; }
  // R + spare: the entries a list holds at most.
  [[nodiscard]] std::size_t capacity() const { return static_cast<std::size_t>(options_.r + options_.spare); }
  // Bytes the state holds, by part (for the memory table of maintained distinction).
  struct Memory {
    std::size_t lists = 0;        // list entries (8 bytes each, R + spare slots per descriptor)
    std::size_t descriptors = 0;  // the maintainer's copy of the descriptors
    std::size_t per_list = 0;     // lengths, scores and limits
    std::size_t tree = 0;         // the cover tree (its nodes and its copy of the descriptors;
                                  // none unless inserts search it: scan_candidates false)
    std::size_t distances = 0;    // distributed: every entry's distance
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
    bool held = true;                   // its descriptors and lists are here (distributed: false
                                        // for another shard's mesh, known by its class)
    std::vector<double> distances;      // distributed: #P by capacity, each entry's distance
  };
  [[nodiscard]] std::size_t Rows(const MeshEntry& m) const {
    return m.descriptors.size() / static_cast<std::size_t>(d_);
  }
  [[nodiscard]] const float* Row(const MeshEntry& m, std::size_t p) const {
    return &m.descriptors[p * static_cast<std::size_t>(d_)];
  }
  [[nodiscard]] Slot* ListOf(MeshEntry& m, std::size_t p) const { return &m.slots[p * capacity()]; }
  [[nodiscard]] const Slot* ListOf(const MeshEntry& m, std::size_t p) const { return &m.slots[p * capacity()]; }
  // Whether e sorts before entry i of list p of m, by (distance, mesh, point): on the hint when
  // it decides, else by the entry's distance.
  [[nodiscard]] bool SortsBefore(const MeshNeighbor& e, const MeshEntry& m, std::size_t p, std::size_t i) const;
  // Entry i of list p of m, as a MeshNeighbor: its distance measured again (one shard) or kept
  // (distributed).
  [[nodiscard]] MeshNeighbor EntryOf(const MeshEntry& m, std::size_t p, std::size_t i) const;
  [[nodiscard]] double EntryDistance(const MeshEntry& m, std::size_t p, std::size_t i) const;
  // Entry i of list p of m set to e (slot and, distributed, distance).
  void PutEntry(MeshEntry* m, std::size_t p, std::size_t i, const MeshNeighbor& e, std::uint32_t ordinal);
  // Moves entries [from, from + count) of list p of m to start at `to` (within its run).
  void MoveEntries(MeshEntry* m, std::size_t p, std::size_t from, std::size_t to, std::size_t count);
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
  // The score of a list with these relevant ranks, for a mesh of class_id, as it is kept.
  [[nodiscard]] double KeptScore(const std::vector<int>& ranks, int class_id) const;
  // Distance from a descriptor to a mesh's nearest descriptor, and which one (lower point on ties).
  [[nodiscard]] MeshNeighbor MeshDistance(const float* x, const MeshEntry& mesh) const;
  // Rescores every descriptor of class_id (none for -1, nor where scores are kept as gains,
  // which the class's size does not change) and every one in changes->prefixes (lists whose
  // first R entries changed); a change beyond R leaves a score as it was.
  void Rescore(int class_id, RListChanges* changes);
  // Indexes bulk meshes (the first step of BuildAll and of a load).
  Status IndexAll(std::vector<BulkMesh> meshes);
  // Adds a mesh's entry (an ordinal, its class) without lists; it must not be indexed.
  MeshEntry& AddEntry(std::uint64_t mesh, int class_id, std::vector<float> descriptors, bool held = true);
  // The entries of the meshes held here, in id order, as an exact list computation takes them.
  [[nodiscard]] std::vector<MeshRows> HeldRows() const;
  // Adds the other shards' meshes by class (a distributed build or load).
  Status AddRemotes(const std::vector<std::pair<std::uint64_t, int>>& remote);
  [[nodiscard]] const MeshEntry* Find(std::uint64_t mesh) const;

  int d_;
  RListOptions options_;
  std::unique_ptr<NearestIndex> tree_;  // null unless !options_.scan_candidates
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
