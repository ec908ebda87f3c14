#include "index/rlist_maintainer.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "index/exact_lists.h"

namespace shapedb::index {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

}  // namespace

void RListChanges::Append(RListChanges&& other) {
  lists.merge(other.lists);
  prefixes.merge(other.prefixes);
  scores.merge(other.scores);
  meshes.merge(other.meshes);
  replaced.merge(other.replaced);
  splices.insert(splices.end(), std::make_move_iterator(other.splices.begin()),
                 std::make_move_iterator(other.splices.end()));
  other = RListChanges();
}

RListMaintainer::RListMaintainer(int dimension, RListOptions options)
    : d_(dimension), options_(options), tree_(NewCoverTree(dimension)) {
  if (options_.spare < 0) options_.spare = options_.r / 2;
}

std::pair<double, std::uint64_t> RListMaintainer::Threshold(const std::vector<MeshNeighbor>& list) const {
  // A list shorter than R holds every other classified mesh, so any new one enters it.
  if (static_cast<int>(list.size()) < options_.r) return {kInf, std::numeric_limits<std::uint64_t>::max()};
  return {list.back().distance, list.back().mesh};
}

void RListMaintainer::SetClassOf(std::uint64_t mesh, int class_id) {
  if (mesh >= kDenseIds) return;  // looked up in meshes_
  if (mesh >= dense_class_.size()) dense_class_.resize(mesh + 1, -1);
  dense_class_[mesh] = class_id;
}

MeshNeighbor RListMaintainer::MeshDistance(const float* x, std::uint64_t mesh) const {
  const MeshEntry& m = meshes_.at(mesh);
  MeshNeighbor best{kInf, mesh, 0};
  for (std::size_t p = 0; p < Rows(m); ++p) {
    const double dist = Distance(x, &m.descriptors[p * static_cast<std::size_t>(d_)], d_);
    if (dist < best.distance) best = {dist, mesh, static_cast<std::uint32_t>(p)};
  }
  return best;
}

double RListMaintainer::ComputeScore(Label label, const std::vector<MeshNeighbor>& list) const {
  const int own = ClassOf(label.mesh);
  // Reused per thread: tens of thousands of scores per write, each would grow its own.
  thread_local std::vector<int> ranks;
  ranks.clear();
  const std::size_t n = std::min(list.size(), static_cast<std::size_t>(options_.r));
  for (std::size_t i = 0; i < n; ++i) {
    if (ClassOf(list[i].mesh) == own) ranks.push_back(static_cast<int>(i) + 1);
  }
  return engine::ScoreRanks(options_.metric, ranks, class_size_.at(own), options_.r);
}

void RListMaintainer::SetList(Label label, MeshEntry* entry, std::vector<MeshNeighbor> list) {
  entry->lists[label.point] = std::move(list);
  ListChanged(label, entry);
}

void RListMaintainer::ListChanged(Label label, MeshEntry* entry) {
  const double limit = Threshold(entry->lists[label.point]).first;
  entry->limits[label.point] = limit;
  // Only the reverse-range search reads the tree's weights; a scan reads the limits.
  if (!options_.scan_candidates)
    (void)tree_->SetWeight(label, limit);  // indexed: lists exist only for indexed descriptors
}

std::vector<std::pair<Label, RListMaintainer::MeshEntry*>> RListMaintainer::AllLists() {
  std::vector<std::pair<Label, MeshEntry*>> all;
  all.reserve(descriptor_count_);
  for (auto& [id, m] : meshes_) {
    for (std::size_t p = 0; p < m.lists.size(); ++p) all.emplace_back(Label{id, static_cast<std::uint32_t>(p)}, &m);
  }
  return all;
}

void RListMaintainer::Rescore(int class_id, RListChanges* changes) {
  for (const auto& [id, m] : meshes_) {
    if (m.class_id != class_id) continue;
    for (std::size_t p = 0; p < Rows(m); ++p) changes->scores.insert({id, static_cast<std::uint32_t>(p)});
  }
  // A score reads a list's first R entries only: a list that changed beyond them (in its
  // spare entries) keeps its score, unless its class changed size (rescored above).
  for (const Label& l : changes->prefixes) changes->scores.insert(l);
  // Its owner still has a list to write.
  std::optional<std::uint64_t> last;
  for (const Label& l : changes->lists) {
    if (l.mesh != last && meshes_.contains(l.mesh)) changes->meshes.insert(l.mesh);
    last = l.mesh;
  }
  struct Todo {
    Label label;
    const std::vector<MeshNeighbor>* list;
    double* score;
  };
  std::vector<Todo> todo;
  todo.reserve(changes->scores.size());
  // The labels come in (mesh, point) order: one mesh lookup per run of its points.
  MeshEntry* entry = nullptr;
  std::uint64_t entry_id = 0;
  for (auto it = changes->scores.begin(); it != changes->scores.end();) {
    if (entry == nullptr || entry_id != it->mesh) {
      const auto found = meshes_.find(it->mesh);
      entry = found == meshes_.end() ? nullptr : &found->second;
      entry_id = it->mesh;
    }
    if (entry == nullptr || it->point >= entry->lists.size()) {  // a removed mesh's own descriptor
      it = changes->scores.erase(it);
      continue;
    }
    if (todo.empty() || todo.back().label.mesh != it->mesh) changes->meshes.insert(it->mesh);
    todo.push_back({*it, &entry->lists[it->point], &entry->scores[it->point]});
    ++it;
  }
  // Scores read only the lists and classes, and each task writes its own: in parallel.
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, todo.size(), 256),
                    [&](const tbb::blocked_range<std::size_t>& range) {
                      for (std::size_t i = range.begin(); i != range.end(); ++i)
                        *todo[i].score = ComputeScore(todo[i].label, *todo[i].list);
                    });
}

Status RListMaintainer::Insert(std::uint64_t mesh, int class_id, const std::vector<float>& descriptors,
                               RListChanges* changes) {
  if (meshes_.contains(mesh)) return Status::AlreadyExists("mesh " + std::to_string(mesh) + " is already indexed");
  if (class_id < 0) return Status::InvalidArgument("only classified meshes take part in distinction");
  if (descriptors.empty() || descriptors.size() % static_cast<std::size_t>(d_) != 0) {
    return Status::InvalidArgument("descriptors must be a non-empty #P by " + std::to_string(d_) + " matrix");
  }
  if (!std::all_of(descriptors.begin(), descriptors.end(), [](float v) { return std::isfinite(v); })) {
    return Status::InvalidArgument("descriptors have a non-finite component");
  }
  RListChanges local;
  RListChanges& out = changes ? *changes : local;
  const std::size_t rows = descriptors.size() / static_cast<std::size_t>(d_);
  const auto limit = static_cast<std::size_t>(options_.r + options_.spare);

  // Existing descriptors whose lists the new mesh may enter (options_.scan_candidates says how
  // they are found), each with its distance to the new mesh; it enters if that beats the
  // list's threshold. With the scan, one product also gives the new mesh's own lists: a tree
  // search per descriptor costs nearly as much as a scan here (high intrinsic dimension).
  struct Candidate {
    Label label;
    MeshEntry* entry;
    MeshNeighbor nearest;  // the new mesh's nearest descriptor to it
  };
  std::vector<Candidate> candidates;
  std::vector<std::vector<MeshNeighbor>> own;
  std::vector<MeshRows> existing;
  existing.reserve(meshes_.size());
  std::vector<double> cutoffs;  // every existing descriptor's limit, in (mesh, point) order
  cutoffs.reserve(descriptor_count_);
  for (const auto& [id, m] : meshes_) {
    existing.push_back({id, &m.descriptors});
    cutoffs.insert(cutoffs.end(), m.limits.begin(), m.limits.end());
  }
  if (options_.scan_candidates) {
    CrossLists cross = ExactCrossLists(descriptors, mesh, existing, d_, limit, &cutoffs);
    if (cross.to_new.size() != descriptor_count_)
      return Status::Internal("R-lists and indexed descriptors differ in number");
    // to_new runs over the existing descriptors in (mesh, point) order; only those within
    // their limit can take the new mesh.
    std::size_t i = 0;
    for (auto& [id, m] : meshes_) {
      for (std::size_t p = 0; p < m.lists.size(); ++p, ++i) {
        if (cross.to_new[i].distance <= m.limits[p])
          candidates.push_back({{id, static_cast<std::uint32_t>(p)}, &m, cross.to_new[i]});
      }
    }
    own = std::move(cross.own);
  } else {
    std::set<Label> reached;
    for (std::size_t j = 0; j < rows; ++j) {
      for (const Neighbor& x : tree_->ReverseRange(&descriptors[j * static_cast<std::size_t>(d_)]))
        reached.insert(x.label);
    }
    for (const Label& x : reached) {
      const float* v = &meshes_.at(x.mesh).descriptors[x.point * static_cast<std::size_t>(d_)];
      MeshNeighbor best{kInf, mesh, 0};
      for (std::size_t p = 0; p < rows; ++p) {
        const double dist = Distance(v, &descriptors[p * static_cast<std::size_t>(d_)], d_);
        if (dist < best.distance) best = {dist, mesh, static_cast<std::uint32_t>(p)};
      }
      candidates.push_back({x, &meshes_.at(x.mesh), best});
    }
    own = ExactMeshListsOf(descriptors, mesh, existing, d_, limit);
  }

  for (const Candidate& c : candidates) {
    const Label& x = c.label;
    const MeshNeighbor& e = c.nearest;
    std::vector<MeshNeighbor>& list = c.entry->lists[x.point];
    if (!(std::pair{e.distance, e.mesh} < Threshold(list))) continue;
    // In place: copying whole lists dominated inserts at R = 128.
    const auto at = std::upper_bound(list.begin(), list.end(), e);
    const auto position = static_cast<std::uint32_t>(at - list.begin());
    if (position < static_cast<std::uint32_t>(options_.r)) out.prefixes.insert(x);
    list.insert(at, e);
    if (list.size() > limit) list.pop_back();
    ListChanged(x, c.entry);
    out.lists.insert(x);
    out.splices.push_back({x, position, 0, e, static_cast<std::uint32_t>(list.size())});
  }
  MeshEntry& added = meshes_[mesh];
  added = MeshEntry{class_id, descriptors, std::vector<std::vector<MeshNeighbor>>(rows),
                    std::vector<double>(rows, std::nan("")), std::vector<double>(rows, kInf)};
  descriptor_count_ += rows;
  SetClassOf(mesh, class_id);
  ++class_size_[class_id];
  // The new descriptors become searchable, then get their own lists (which exclude them).
  for (std::size_t j = 0; j < rows; ++j) {
    SHAPEDB_RETURN_IF_ERROR(
        tree_->Insert({mesh, static_cast<std::uint32_t>(j)}, &descriptors[j * static_cast<std::size_t>(d_)]));
  }
  for (std::size_t j = 0; j < rows; ++j) {
    const Label l{mesh, static_cast<std::uint32_t>(j)};
    SetList(l, &added, std::move(own[j]));
    out.lists.insert(l);
    out.prefixes.insert(l);
    out.replaced.insert(l);
  }
  Rescore(class_id, &out);
  return Status::OK();
}

Status RListMaintainer::Remove(std::uint64_t mesh, RListChanges* changes) {
  const auto found = meshes_.find(mesh);
  if (found == meshes_.end()) return Status::NotFound("mesh " + std::to_string(mesh) + " is not indexed");
  RListChanges local;
  RListChanges& out = changes ? *changes : local;
  const int class_id = found->second.class_id;
  const std::size_t rows = Rows(found->second);
  for (std::size_t j = 0; j < rows; ++j) SHAPEDB_RETURN_IF_ERROR(tree_->Remove({mesh, static_cast<std::uint32_t>(j)}));
  descriptor_count_ -= rows;
  meshes_.erase(found);
  SetClassOf(mesh, -1);
  if (--class_size_[class_id] == 0) class_size_.erase(class_id);
  // The lists that hold the mesh, by one pass over all lists: an inverted index mesh ->
  // dependents cost more memory than the lists themselves (22 million set nodes per scale at
  // R = 128 on the PSB training set) to save a pass of a few tens of milliseconds.
  const auto all = AllLists();
  std::vector<char> holds(all.size(), 0);
  tbb::parallel_for(
      tbb::blocked_range<std::size_t>(0, all.size(), 1024), [&](const tbb::blocked_range<std::size_t>& range) {
        for (std::size_t i = range.begin(); i != range.end(); ++i) {
          const std::vector<MeshNeighbor>& list = all[i].second->lists[all[i].first.point];
          holds[i] =
              std::any_of(list.begin(), list.end(), [&](const MeshNeighbor& e) { return e.mesh == mesh; }) ? 1 : 0;
        }
      });
  std::vector<std::pair<Label, MeshEntry*>> dependents;
  for (std::size_t i = 0; i < all.size(); ++i) {
    if (holds[i]) dependents.push_back(all[i]);
  }
  const auto limit = static_cast<std::size_t>(options_.r + options_.spare);
  const std::size_t others = meshes_.size() - 1;  // for a dependent: every mesh but its own
  for (const auto& dependent : dependents) {
    const Label& x = dependent.first;
    MeshEntry& owner = *dependent.second;
    std::vector<MeshNeighbor>& list = owner.lists[x.point];
    const auto at = std::find_if(list.begin(), list.end(), [&](const MeshNeighbor& e) { return e.mesh == mesh; });
    const auto position = static_cast<std::uint32_t>(at - list.begin());
    if (position < static_cast<std::uint32_t>(options_.r)) out.prefixes.insert(x);
    list.erase(at);
    out.splices.push_back({x, position, 1, std::nullopt, static_cast<std::uint32_t>(list.size())});
    if (static_cast<int>(list.size()) < options_.r && list.size() < others) {
      // The spare entries are used up: search again.
      SetList(x, &owner,
              tree_->NearestMeshes(&owner.descriptors[x.point * static_cast<std::size_t>(d_)], limit, x.mesh, nullptr));
      out.replaced.insert(x);
    } else {
      ListChanged(x, &owner);
    }
    out.lists.insert(x);
  }
  // The class that shrank is rescored whole; every changed list in any case.
  Rescore(class_size_.contains(class_id) ? class_id : -1, &out);
  return Status::OK();
}

Status RListMaintainer::IndexAll(std::vector<BulkMesh> meshes) {
  if (!meshes_.empty()) return Status::FailedPrecondition("a bulk load needs an empty maintainer");
  for (BulkMesh& m : meshes) {
    if (m.class_id < 0) return Status::InvalidArgument("only classified meshes take part in distinction");
    if (m.descriptors.empty() || m.descriptors.size() % static_cast<std::size_t>(d_) != 0) {
      return Status::InvalidArgument("descriptors of mesh " + std::to_string(m.mesh) + " must be a non-empty #P by " +
                                     std::to_string(d_) + " matrix");
    }
    if (!std::all_of(m.descriptors.begin(), m.descriptors.end(), [](float v) { return std::isfinite(v); })) {
      return Status::InvalidArgument("descriptors of mesh " + std::to_string(m.mesh) + " have a non-finite component");
    }
    SetClassOf(m.mesh, m.class_id);
    const std::size_t rows = m.descriptors.size() / static_cast<std::size_t>(d_);
    MeshEntry entry{m.class_id, std::move(m.descriptors), std::vector<std::vector<MeshNeighbor>>(rows),
                    std::vector<double>(rows, std::nan("")), std::vector<double>(rows, kInf)};
    if (!meshes_.emplace(m.mesh, std::move(entry)).second) {
      return Status::InvalidArgument("mesh " + std::to_string(m.mesh) + " is given twice");
    }
    descriptor_count_ += rows;
    ++class_size_[m.class_id];
  }
  for (const auto& [id, m] : meshes_) {
    for (std::size_t p = 0; p < Rows(m); ++p) {
      SHAPEDB_RETURN_IF_ERROR(
          tree_->Insert({id, static_cast<std::uint32_t>(p)}, &m.descriptors[p * static_cast<std::size_t>(d_)]));
    }
  }
  tree_->Optimize();
  return Status::OK();
}

Status RListMaintainer::BuildAll(std::vector<BulkMesh> meshes) {
  SHAPEDB_RETURN_IF_ERROR(IndexAll(std::move(meshes)));
  std::vector<MeshRows> rows;
  for (const auto& [id, m] : meshes_) rows.push_back({id, &m.descriptors});
  std::vector<std::vector<MeshNeighbor>> lists =
      ExactMeshLists(rows, d_, static_cast<std::size_t>(options_.r + options_.spare));
  std::size_t i = 0;
  for (auto& [id, m] : meshes_) {
    for (std::size_t p = 0; p < Rows(m); ++p, ++i) {
      const Label l{id, static_cast<std::uint32_t>(p)};
      m.scores[p] = ComputeScore(l, lists[i]);
      SetList(l, &m, std::move(lists[i]));
    }
  }
  return Status::OK();
}

Status RListMaintainer::LoadAll(std::vector<BulkMesh> meshes, const std::vector<std::vector<StoredEntry>>& lists) {
  SHAPEDB_RETURN_IF_ERROR(IndexAll(std::move(meshes)));
  // A stored list is the exact first L meshes, min(R, others) <= L <= R + spare.
  const std::size_t want = std::min(static_cast<std::size_t>(options_.r), meshes_.size() - 1);
  const auto limit = static_cast<std::size_t>(options_.r + options_.spare);
  std::size_t i = 0;
  std::vector<std::uint64_t> named;  // the list's meshes, sorted to find repeats
  for (auto& [id, m] : meshes_) {
    for (std::size_t p = 0; p < Rows(m); ++p, ++i) {
      const Label l{id, static_cast<std::uint32_t>(p)};
      const std::uint64_t mesh_id = id;  // clang 14 cannot capture a structured binding
      const auto where = [&] { return "R-list of mesh " + std::to_string(mesh_id) + " point " + std::to_string(p); };
      if (i >= lists.size()) return Status::Corruption(where() + " is missing");
      if (lists[i].size() < want || lists[i].size() > limit) {
        return Status::Corruption(where() + " has " + std::to_string(lists[i].size()) + " entries, not " +
                                  std::to_string(want) + " to " + std::to_string(limit));
      }
      named.clear();
      for (const auto& entry : lists[i]) named.push_back(entry.first);
      std::sort(named.begin(), named.end());
      if (const auto twice = std::adjacent_find(named.begin(), named.end()); twice != named.end()) {
        return Status::Corruption(where() + " names mesh " + std::to_string(*twice) + " twice");
      }
      std::vector<MeshNeighbor> list;
      list.reserve(lists[i].size());
      const float* x = &m.descriptors[p * static_cast<std::size_t>(d_)];
      for (const auto& [mesh, point] : lists[i]) {
        const auto it = meshes_.find(mesh);
        if (it == meshes_.end() || mesh == id || point >= Rows(it->second)) {
          return Status::Corruption(where() + " names mesh " + std::to_string(mesh) + " point " +
                                    std::to_string(point) + ", which it cannot hold");
        }
        list.push_back({Distance(x, &it->second.descriptors[point * static_cast<std::size_t>(d_)], d_), mesh, point});
        if (list.size() > 1 && !(list[list.size() - 2] < list.back()))
          return Status::Corruption(where() + " is out of order");
      }
      m.scores[p] = ComputeScore(l, list);
      SetList(l, &m, std::move(list));
    }
  }
  if (i != lists.size()) return Status::Corruption("more R-lists than descriptors");
  return Status::OK();
}

const std::vector<MeshNeighbor>* RListMaintainer::List(Label label) const {
  const auto it = meshes_.find(label.mesh);
  return it == meshes_.end() || label.point >= it->second.lists.size() ? nullptr : &it->second.lists[label.point];
}

double RListMaintainer::Score(Label label) const {
  const auto it = meshes_.find(label.mesh);
  return it == meshes_.end() || label.point >= it->second.scores.size() ? std::nan("") : it->second.scores[label.point];
}

RListMaintainer::Snapshot RListMaintainer::Export() const {
  Snapshot s;
  for (const auto& [id, m] : meshes_) {
    for (std::size_t p = 0; p < m.lists.size(); ++p) {
      const Label l{id, static_cast<std::uint32_t>(p)};
      const std::vector<MeshNeighbor>& list = m.lists[p];
      s.lists[l].assign(list.begin(), list.begin() + static_cast<std::ptrdiff_t>(
                                                         std::min(list.size(), static_cast<std::size_t>(options_.r))));
      s.scores[l] = m.scores[p];
    }
  }
  return s;
}

RListMaintainer::Snapshot RListMaintainer::FromScratch() const {
  Snapshot s;
  for (const auto& [id, m] : meshes_) {
    for (std::size_t p = 0; p < Rows(m); ++p) {
      const Label l{id, static_cast<std::uint32_t>(p)};
      const float* x = &m.descriptors[p * static_cast<std::size_t>(d_)];
      std::vector<MeshNeighbor> all;
      for (const auto& [other, unused] : meshes_) {
        if (other != id) all.push_back(MeshDistance(x, other));
      }
      std::sort(all.begin(), all.end());
      if (all.size() > static_cast<std::size_t>(options_.r)) all.resize(static_cast<std::size_t>(options_.r));
      s.scores[l] = ComputeScore(l, all);
      s.lists[l] = std::move(all);
    }
  }
  return s;
}

}  // namespace shapedb::index
