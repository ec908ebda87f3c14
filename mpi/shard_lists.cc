#include "mpi/shard_lists.h"

#include <cmath>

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

}  // namespace shapedb::mpi
