// One shard's lists at one scale (its classified descriptors' lists of other classified meshes,
// over every shard), with exact distances: what the sharded build computes and sharded
// maintenance keeps in memory, and what both make the shard's records of (index::RListView).
#pragma once

#include <map>
#include <memory>
#include <string>
#include <vector>

#include "engine/distinction/metrics.h"
#include "index/nearest_index.h"
#include "index/rlist_maintainer.h"
#include "shapedb/types.h"

namespace shapedb::mpi {

// Every classified mesh of every shard with its class id and each class's size: what a score
// needs of the meshes a list names.
struct GlobalClasses {
  std::map<MeshId, int> class_of;   // classified meshes only
  std::map<std::string, int> ids;   // class name -> id, in order of first use in id order
  std::map<int, int> size;          // class id -> classified meshes in it
  [[nodiscard]] std::size_t classified() const { return class_of.size(); }
  // Adds or removes a classified mesh (a new class name gets the next id).
  void Add(MeshId id, const std::string& class_name);
  void Remove(MeshId id);
};

class ShardLists final : public index::RListView {
 public:
  // classes must outlive this object; r and metric as the distinction state's.
  ShardLists(const GlobalClasses* classes, int r, engine::DistinctionMetric metric)
      : classes_(classes), r_(r), metric_(metric) {}

  void Set(index::Label label, std::vector<index::MeshNeighbor> list) { lists_[label] = std::move(list); }
  // The list of a descriptor (null when it has none), to edit in place.
  [[nodiscard]] std::vector<index::MeshNeighbor>* Find(index::Label label) {
    const auto it = lists_.find(label);
    return it == lists_.end() ? nullptr : &it->second;
  }
  // Forgets every list of a mesh.
  void EraseMesh(MeshId mesh);
  [[nodiscard]] std::map<index::Label, std::vector<index::MeshNeighbor>>& lists() { return lists_; }

  [[nodiscard]] std::size_t mesh_count() const override { return classes_->classified(); }
  [[nodiscard]] std::size_t ListLength(index::Label label) const override;
  [[nodiscard]] double ListDistance(index::Label label, std::size_t i) const override;
  [[nodiscard]] std::vector<StoredEntry> StoredList(index::Label label) const override;
  // The score as the maintainer computes it (engine::ScoreRanks over the first R entries with
  // the class sizes of now), so it is never out of date.
  [[nodiscard]] double Score(index::Label label) const override;

 private:
  const GlobalClasses* classes_;
  int r_;
  engine::DistinctionMetric metric_;
  std::map<index::Label, std::vector<index::MeshNeighbor>> lists_;
};

// A block of meshes as it travels round the ring of ranks: ids and their #P by d rows, mesh
// by mesh.
[[nodiscard]] std::string PackBlock(const std::vector<MeshId>& ids, const std::vector<float>& rows);
[[nodiscard]] Status UnpackBlock(const std::string& bytes, std::vector<MeshId>* ids,
                                 std::vector<std::vector<float>>* rows);

class Comm;
// Each query row's `capacity` nearest classified meshes (other than its excluded mesh) over
// every shard, with the lists of one database (exact distances and ties): every rank's block
// (`ids` and their #P by dim rows, mesh by mesh) passes round the ring of ranks once and its
// nearest meshes are merged in. Collective: every rank calls it, with its own block.
[[nodiscard]] Result<std::vector<std::vector<index::MeshNeighbor>>> ListsOverAllShards(
    const Comm& comm, const std::vector<MeshId>& ids, const std::vector<float>& rows, const std::vector<float>& queries,
    const std::vector<MeshId>& exclude, int dim, std::size_t capacity);

}  // namespace shapedb::mpi
