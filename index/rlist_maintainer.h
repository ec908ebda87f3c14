// Exact maintenance of R-truncated distinction at one scale (dissertation §6.2, SPEC 3):
// every descriptor of a classified mesh keeps its R-list, the R nearest other classified
// meshes with the distance of their nearest descriptor, sorted by (distance, mesh), and its
// truncated distinction score (the metric over the first R, normalized by the full ideal).
// Internally a list holds the exact first L meshes for some R <= L <= R + spare (or all of
// them when fewer exist); a removal that leaves fewer than R searches the cover tree again.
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
#include <vector>

#include "engine/distinction/metrics.h"
#include "index/nearest_index.h"

namespace shapedb::index {

struct RListOptions {
  int r = 128;     // meshes per list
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

class RListMaintainer {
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
  // A stored list entry: the mesh and which of its descriptors is the nearest.
  using StoredEntry = std::pair<std::uint64_t, std::uint32_t>;

  // Replaces the whole state by the given meshes, every list computed from scratch (exact,
  // by ExactMeshLists). Requires an empty maintainer.
  [[nodiscard]] Status BuildAll(std::vector<BulkMesh> meshes);
  // Replaces the whole state by the given meshes and their stored lists (one per descriptor,
  // mesh by mesh and point by point, each its exact first L entries, min(R, meshes - 1) <= L
  // <= R + spare, as List returns them); distances are measured again, so the state equals
  // the one that was stored. Requires an empty maintainer; fails with Corruption naming the
  // descriptor when a list is malformed.
  [[nodiscard]] Status LoadAll(std::vector<BulkMesh> meshes, const std::vector<std::vector<StoredEntry>>& lists);

  // The list of a descriptor (its exact first L meshes, R <= L <= R + spare, or all other
  // meshes when fewer) and its score; null / NaN when it is not indexed.
  [[nodiscard]] const std::vector<MeshNeighbor>* List(Label label) const;
  [[nodiscard]] double Score(Label label) const;
  [[nodiscard]] std::size_t descriptor_count() const { return descriptor_count_; }
  [[nodiscard]] std::size_t mesh_count() const { return meshes_.size(); }
  [[nodiscard]] const RListOptions& options() const { return options_; }

  // Every list and score computed from nothing, by brute force, for the given meshes: the
  // oracle the maintained state must equal.
  struct Snapshot {
    std::map<Label, std::vector<MeshNeighbor>> lists;
    std::map<Label, double> scores;
  };
  [[nodiscard]] Snapshot Export() const;
  [[nodiscard]] Snapshot FromScratch() const;

 private:
  // A mesh with its descriptors' lists and scores, by point: an insert or remove visits
  // every list and rescores tens of thousands, so they live beside their mesh instead of in
  // one map over all descriptors (whose node walks and lookups cost a third of a write).
  struct MeshEntry {
    int class_id = -1;
    std::vector<float> descriptors;                // #P by d
    std::vector<std::vector<MeshNeighbor>> lists;  // #P
    std::vector<double> scores;                    // #P
    std::vector<double> limits;                    // #P: Threshold(list).distance, what an insert
                                                   // reads for every descriptor before its list
  };
  [[nodiscard]] std::size_t Rows(const MeshEntry& m) const {
    return m.descriptors.size() / static_cast<std::size_t>(d_);
  }
  // The list's threshold: (distance, mesh) of its last entry, or +inf while it is short.
  [[nodiscard]] std::pair<double, std::uint64_t> Threshold(const std::vector<MeshNeighbor>& list) const;
  void SetList(Label label, MeshEntry* entry, std::vector<MeshNeighbor> list);
  // After the list of label (of entry) changed: its limit, and its weight in the tree when
  // inserts search the tree (scan_candidates false).
  void ListChanged(Label label, MeshEntry* entry);
  [[nodiscard]] double ComputeScore(Label label, const std::vector<MeshNeighbor>& list) const;
  // Distance from a descriptor to a mesh's nearest descriptor, and which one (lower point on ties).
  [[nodiscard]] MeshNeighbor MeshDistance(const float* x, std::uint64_t mesh) const;
  // Rescores every descriptor of class_id (none for -1) and every one in changes->prefixes
  // (lists whose first R entries changed); a change beyond R leaves a score as it was.
  void Rescore(int class_id, RListChanges* changes);
  // Every indexed descriptor's label and list, in (mesh, point) order.
  [[nodiscard]] std::vector<std::pair<Label, MeshEntry*>> AllLists();
  // Indexes bulk meshes (the first step of BuildAll and LoadAll).
  Status IndexAll(std::vector<BulkMesh> meshes);

  int d_;
  RListOptions options_;
  std::unique_ptr<NearestIndex> tree_;
  std::map<std::uint64_t, MeshEntry> meshes_;
  // Each mesh's class: scoring a list looks up every entry's class (R lookups per score, tens
  // of thousands of scores per insert), so ids below kDenseIds (every id a database assigns
  // in practice) are mirrored in a flat array; larger ones are looked up in meshes_.
  static constexpr std::uint64_t kDenseIds = std::uint64_t{1} << 22;
  [[nodiscard]] int ClassOf(std::uint64_t mesh) const {
    return mesh < kDenseIds ? dense_class_[mesh] : meshes_.at(mesh).class_id;
  }
  void SetClassOf(std::uint64_t mesh, int class_id);  // class_id -1: forget it
  std::vector<int> dense_class_;                      // by id, -1 where none
  std::map<int, int> class_size_;
  std::size_t descriptor_count_ = 0;
};

}  // namespace shapedb::index
