#include "mpi/shard_lists.h"

#include <cmath>

#include "index/exact_lists.h"
#include "mpi/shards.h"

namespace shapedb::mpi {

void GlobalClasses::Add(MeshId id, const std::string& class_name) {
  const int c = ids.emplace(class_name, static_cast<int>(ids.size())).first->second;
  class_of[id] = c;
  ++size[c];
}

void GlobalClasses::Remove(MeshId id) {
  const auto it = class_of.find(id);
  if (it == class_of.end()) return;
  if (--size[it->second] == 0) size.erase(it->second);
  class_of.erase(it);
}

void ShardLists::EraseMesh(MeshId mesh) {
  lists_.erase(lists_.lower_bound(index::Label{mesh, 0}), lists_.lower_bound(index::Label{mesh + 1, 0}));
}

std::size_t ShardLists::ListLength(index::Label label) const {
  const auto it = lists_.find(label);
  return it == lists_.end() ? 0 : it->second.size();
}

double ShardLists::ListDistance(index::Label label, std::size_t i) const { return lists_.at(label).at(i).distance; }

std::vector<ShardLists::StoredEntry> ShardLists::StoredList(index::Label label) const {
  std::vector<StoredEntry> out;
  const auto it = lists_.find(label);
  if (it == lists_.end()) return out;
  for (const index::MeshNeighbor& n : it->second) out.emplace_back(n.mesh, n.point);
  return out;
}

double ShardLists::Score(index::Label label) const {
  const auto it = lists_.find(label);
  const auto own = classes_->class_of.find(label.mesh);
  if (it == lists_.end() || own == classes_->class_of.end()) return std::nan("");
  std::vector<int> ranks;
  const std::size_t n = std::min(it->second.size(), static_cast<std::size_t>(r_));
  for (std::size_t i = 0; i < n; ++i) {
    const auto c = classes_->class_of.find(it->second[i].mesh);
    if (c != classes_->class_of.end() && c->second == own->second) ranks.push_back(static_cast<int>(i) + 1);
  }
  return engine::ScoreRanks(metric_, ranks, classes_->size.at(own->second), r_);
}

std::string PackBlock(const std::vector<MeshId>& ids, const std::vector<float>& rows) {
  ByteWriter w;
  w.PutVector(ids);
  w.PutVector(rows);
  return w.Take();
}

Status UnpackBlock(const std::string& bytes, std::vector<MeshId>* ids, std::vector<std::vector<float>>* rows) {
  ByteReader r(bytes);
  std::vector<float> flat;
  SHAPEDB_RETURN_IF_ERROR(r.GetVector(ids));
  SHAPEDB_RETURN_IF_ERROR(r.GetVector(&flat));
  rows->clear();
  if (ids->empty()) return Status::OK();
  if (flat.size() % ids->size() != 0) return Status::Corruption("a descriptor block from another rank is malformed");
  const std::size_t per = flat.size() / ids->size();
  for (std::size_t i = 0; i < ids->size(); ++i) {
    rows->emplace_back(flat.begin() + static_cast<std::ptrdiff_t>(i * per),
                       flat.begin() + static_cast<std::ptrdiff_t>((i + 1) * per));
  }
  return Status::OK();
}

Result<std::vector<std::vector<index::MeshNeighbor>>> ListsOverAllShards(
    const Comm& comm, const std::vector<MeshId>& ids, const std::vector<float>& rows, const std::vector<float>& queries,
    const std::vector<MeshId>& exclude, int dim, std::size_t capacity) {
  std::string block = PackBlock(ids, rows);
  std::vector<std::vector<index::MeshNeighbor>> lists(exclude.size());
  for (int step = 0; step < comm.size(); ++step) {
    std::vector<MeshId> block_ids;
    std::vector<std::vector<float>> block_rows;
    SHAPEDB_RETURN_IF_ERROR(comm.Agree(UnpackBlock(block, &block_ids, &block_rows)));
    std::vector<index::MeshRows> meshes;
    for (std::size_t i = 0; i < block_ids.size(); ++i) meshes.push_back({block_ids[i], &block_rows[i]});
    const std::vector<std::vector<index::MeshNeighbor>> found =
        index::ExactMeshListsOfRows(queries, exclude, meshes, dim, capacity);
    // Lists of distinct meshes, each sorted: the merge of two is the list over both.
    for (std::size_t row = 0; row < lists.size(); ++row) {
      std::vector<index::MeshNeighbor>& l = lists[row];
      const auto middle = static_cast<std::ptrdiff_t>(l.size());
      l.insert(l.end(), found[row].begin(), found[row].end());
      std::inplace_merge(l.begin(), l.begin() + middle, l.end());
      if (l.size() > capacity) l.resize(capacity);
    }
    if (step + 1 < comm.size()) block = comm.RingShift(block);
  }
  return lists;
}

}  // namespace shapedb::mpi
