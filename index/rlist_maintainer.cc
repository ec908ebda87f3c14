#include "index/rlist_maintainer.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <Eigen/Core>

#include "index/exact_lists.h"

namespace shapedb::index {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
// A slot keeps a point in 16 bits.
constexpr std::size_t kMaxRows = 65536;

// The first `limit` of two sorted lists, merged (each mesh appears in one of them only).
std::vector<MeshNeighbor> MergeSorted(const std::vector<MeshNeighbor>& a, const std::vector<MeshNeighbor>& b,
                                      std::size_t limit) {
  std::vector<MeshNeighbor> out;
  out.reserve(std::min(limit, a.size() + b.size()));
  std::size_t i = 0, j = 0;
  while (out.size() < limit && (i < a.size() || j < b.size())) {
    if (j == b.size() || (i < a.size() && a[i] < b[j])) {
      out.push_back(a[i++]);
    } else {
      out.push_back(b[j++]);
    }
  }
  return out;
}

// A class id is >= 0, or -1 for an unclassified mesh in the lists.
Status CheckClass(int class_id) {
  return class_id >= -1 ? Status::OK()
                        : Status::InvalidArgument("a class id is >= 0, or -1 for an unclassified mesh");
}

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
    : d_(dimension),
      options_(options),
      // Only the reverse-range search needs a tree; a scan and its searches again are products.
      tree_(options.scan_candidates ? nullptr : NewCoverTree(dimension)) {
  options_.spare = static_cast<int>(RListCapacity(options_)) - options_.r;
  // A metric whose score is no gain over an ideal has nothing else to keep.
  options_.score_gains = options_.score_gains && engine::ScoreIsGainOverIdeal(options_.metric);
}

const RListMaintainer::MeshEntry* RListMaintainer::Find(std::uint64_t mesh) const {
  const auto it = meshes_.find(mesh);
  return it == meshes_.end() ? nullptr : &it->second;
}

int RListMaintainer::ClassOf(std::uint64_t mesh) const {
  const MeshEntry* m = Find(mesh);
  return m == nullptr ? -1 : m->class_id;
}

RListMaintainer::Slot RListMaintainer::MakeSlot(std::uint32_t mesh, std::uint32_t point, double distance) {
  const Eigen::half h(static_cast<float>(distance));
  return {mesh, static_cast<std::uint16_t>(point), Eigen::numext::bit_cast<std::uint16_t>(h)};
}

double RListMaintainer::EntryDistance(const MeshEntry& m, std::size_t p, std::size_t i) const {
  if (options_.distributed) return m.distances[p * capacity() + i];
  const Slot s = ListOf(m, p)[i];
  return Distance(Row(m, p), Row(*by_ordinal_[s.mesh], s.point), d_);
}

MeshNeighbor RListMaintainer::EntryOf(const MeshEntry& m, std::size_t p, std::size_t i) const {
  const Slot s = ListOf(m, p)[i];
  return {EntryDistance(m, p, i), by_ordinal_[s.mesh]->id, s.point};
}

void RListMaintainer::PutEntry(MeshEntry* m, std::size_t p, std::size_t i, const MeshNeighbor& e,
                               std::uint32_t ordinal) {
  ListOf(*m, p)[i] = MakeSlot(ordinal, e.point, e.distance);
  if (options_.distributed) m->distances[p * capacity() + i] = e.distance;
}

void RListMaintainer::MoveEntries(MeshEntry* m, std::size_t p, std::size_t from, std::size_t to, std::size_t count) {
  Slot* list = ListOf(*m, p);
  std::memmove(list + to, list + from, count * sizeof(Slot));
  if (options_.distributed) {
    double* d = &m->distances[p * capacity()];
    std::memmove(d + to, d + from, count * sizeof(double));
  }
}

bool RListMaintainer::SortsBefore(const MeshNeighbor& e, const MeshEntry& m, std::size_t p, std::size_t i) const {
  // Rounding to float16 moves a normal value by at most 2^-11 of itself (2^-10 leaves room for
  // the float rounding before it); below float16's smallest normal, or at +inf, the hint says
  // nothing.
  constexpr double kRelative = 0x1p-10, kSmallestNormal = 0x1p-14;
  const Slot s = ListOf(m, p)[i];
  const auto h = static_cast<double>(static_cast<float>(Eigen::numext::bit_cast<Eigen::half>(s.hint)));
  if (std::isfinite(h) && h >= kSmallestNormal) {
    if (h * (1 - kRelative) > e.distance) return true;
    if (h * (1 + kRelative) < e.distance) return false;
  }
  return e < EntryOf(m, p, i);
}

std::pair<double, std::uint64_t> RListMaintainer::Threshold(const MeshEntry& m, std::size_t p) const {
  // A list shorter than R holds every other classified mesh, so any new one enters it.
  const std::uint32_t n = m.length[p];
  if (static_cast<int>(n) < options_.r) return {kInf, std::numeric_limits<std::uint64_t>::max()};
  return {m.limits[p], by_ordinal_[ListOf(m, p)[n - 1].mesh]->id};
}

MeshNeighbor RListMaintainer::MeshDistance(const float* x, const MeshEntry& m) const {
  MeshNeighbor best{kInf, m.id, 0};
  for (std::size_t p = 0; p < Rows(m); ++p) {
    const double dist = Distance(x, Row(m, p), d_);
    if (dist < best.distance) best = {dist, m.id, static_cast<std::uint32_t>(p)};
  }
  return best;
}

double RListMaintainer::ComputeScore(const MeshEntry& m, std::size_t p) const {
  // Reused per thread: tens of thousands of scores per write, each would grow its own.
  thread_local std::vector<int> ranks;
  ranks.clear();
  if (m.class_id < 0) return std::nan("");  // unclassified: in the lists, not scored
  const Slot* list = ListOf(m, p);
  const std::size_t n = std::min<std::size_t>(m.length[p], static_cast<std::size_t>(options_.r));
  engine::RelevantRanks(n, m.class_id, [&](std::size_t i) { return by_ordinal_[list[i].mesh]->class_id; }, &ranks);
  return KeptScore(ranks, m.class_id);
}

double RListMaintainer::KeptScore(const std::vector<int>& ranks, int class_id) const {
  if (options_.score_gains) return engine::RankGain(options_.metric, ranks, options_.r);
  return engine::ScoreRanks(options_.metric, ranks, class_size_.at(class_id), options_.r);
}

void RListMaintainer::SetList(MeshEntry* m, std::size_t p, const std::vector<MeshNeighbor>& list) {
  const std::size_t n = std::min(list.size(), capacity());
  for (std::size_t i = 0; i < n; ++i) PutEntry(m, p, i, list[i], meshes_.at(list[i].mesh).ordinal);
  m->length[p] = static_cast<std::uint32_t>(n);
  ListChanged(m, p);
}

double RListMaintainer::LimitOf(const MeshEntry& m, std::size_t p) const {
  const std::uint32_t n = m.length[p];
  return static_cast<int>(n) < options_.r ? kInf : EntryDistance(m, p, n - 1);
}

void RListMaintainer::ListChanged(MeshEntry* m, std::size_t p) {
  const double limit = LimitOf(*m, p);
  m->limits[p] = limit;
  // Only the reverse-range search reads the tree's weights; a scan reads the limits.
  if (!options_.scan_candidates) {
    (void)tree_->SetWeight({m->id, static_cast<std::uint32_t>(p)}, limit);  // indexed: lists exist only for those
  }
}

void RListMaintainer::Rescore(int class_id, RListChanges* changes) {
  // A gain does not depend on the class's size: only the changed lists rescore.
  if (options_.score_gains) class_id = -1;
  for (const auto& [id, m] : meshes_) {
    if (class_id < 0 || m.class_id != class_id) continue;  // unclassified meshes have no scores
    for (std::size_t p = 0; p < Rows(m); ++p) changes->scores.insert({id, static_cast<std::uint32_t>(p)});
  }
  // A score reads a list's first R entries only: a list that changed beyond them (in its
  // spare entries) keeps its score, unless its class changed size (rescored above).
  for (const Label& l : changes->prefixes) changes->scores.insert(l);
  // Its owner still has a list to write.
  std::optional<std::uint64_t> last;
  for (const Label& l : changes->lists) {
    if (l.mesh != last) {
      const MeshEntry* m = Find(l.mesh);
      if (m != nullptr && m->held) changes->meshes.insert(l.mesh);
    }
    last = l.mesh;
  }
  struct Todo {
    MeshEntry* entry;
    std::uint32_t point;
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
    if (entry == nullptr || it->point >= Rows(*entry)) {  // a removed mesh's own descriptor
      it = changes->scores.erase(it);
      continue;
    }
    if (todo.empty() || todo.back().entry != entry) changes->meshes.insert(it->mesh);
    todo.push_back({entry, it->point});
    ++it;
  }
  // Scores read only the lists and classes, and each task writes its own: in parallel.
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, todo.size(), 256),
                    [&](const tbb::blocked_range<std::size_t>& range) {
                      for (std::size_t i = range.begin(); i != range.end(); ++i) {
                        todo[i].entry->scores[todo[i].point] = ComputeScore(*todo[i].entry, todo[i].point);
                      }
                    });
}

RListMaintainer::MeshEntry& RListMaintainer::AddEntry(std::uint64_t mesh, int class_id, std::vector<float> descriptors,
                                                      bool held) {
  const std::size_t rows = descriptors.size() / static_cast<std::size_t>(d_);
  MeshEntry& m = meshes_[mesh];
  m.id = mesh;
  m.class_id = class_id;
  m.held = held;
  m.descriptors = std::move(descriptors);
  m.slots.assign(rows * capacity(), Slot{});
  if (options_.distributed) m.distances.assign(rows * capacity(), kInf);
  m.length.assign(rows, 0);
  m.scores.assign(rows, std::nan(""));
  m.limits.assign(rows, kInf);
  if (free_ordinals_.empty()) {
    m.ordinal = static_cast<std::uint32_t>(by_ordinal_.size());
    by_ordinal_.push_back(&m);
  } else {
    m.ordinal = free_ordinals_.back();
    free_ordinals_.pop_back();
    by_ordinal_[m.ordinal] = &m;
  }
  descriptor_count_ += rows;
  if (class_id >= 0) ++class_size_[class_id];
  return m;
}

std::vector<MeshRows> RListMaintainer::HeldRows() const {
  std::vector<MeshRows> out;
  out.reserve(meshes_.size());
  for (const auto& [id, m] : meshes_) {
    if (m.held) out.push_back({id, &m.descriptors});
  }
  return out;
}

Status RListMaintainer::AddRemotes(const std::vector<std::pair<std::uint64_t, int>>& remote) {
  if (!remote.empty() && !options_.distributed) {
    return Status::Internal("only a distributed maintainer knows meshes of other shards");
  }
  for (const auto& [mesh, class_id] : remote) {
    SHAPEDB_RETURN_IF_ERROR(CheckClass(class_id));
    if (meshes_.contains(mesh)) return Status::InvalidArgument("mesh " + std::to_string(mesh) + " is given twice");
    AddEntry(mesh, class_id, {}, /*held=*/false);
  }
  return Status::OK();
}

Result<RListMaintainer::InsertPlan> RListMaintainer::PlanInsert(std::uint64_t mesh,
                                                                const std::vector<float>& descriptors) const {
  if (meshes_.contains(mesh)) return Status::AlreadyExists("mesh " + std::to_string(mesh) + " is already indexed");
  if (descriptors.empty() || descriptors.size() % static_cast<std::size_t>(d_) != 0) {
    return Status::InvalidArgument("descriptors must be a non-empty #P by " + std::to_string(d_) + " matrix");
  }
  if (!std::all_of(descriptors.begin(), descriptors.end(), [](float v) { return std::isfinite(v); })) {
    return Status::InvalidArgument("descriptors have a non-finite component");
  }
  if (by_ordinal_.size() >= std::numeric_limits<std::uint32_t>::max() && free_ordinals_.empty()) {
    return Status::InvalidArgument("a maintainer holds at most 2^32 - 1 meshes");
  }
  const std::size_t rows = descriptors.size() / static_cast<std::size_t>(d_);
  if (rows > kMaxRows) return Status::InvalidArgument("a mesh may have at most 65536 descriptors");
  const std::size_t limit = capacity();

  // Existing descriptors whose lists the new mesh may enter (options_.scan_candidates says how
  // they are found), each with its distance to the new mesh; it enters if that beats the
  // list's threshold. With the scan, one product also gives the new mesh's own lists: a tree
  // search per descriptor costs nearly as much as a scan here (high intrinsic dimension).
  InsertPlan plan;
  const std::vector<MeshRows> existing = HeldRows();
  if (options_.scan_candidates) {
    std::vector<double> cutoffs;  // every held descriptor's limit, in (mesh, point) order
    cutoffs.reserve(descriptor_count_);
    for (const auto& [id, m] : meshes_) {
      if (m.held) cutoffs.insert(cutoffs.end(), m.limits.begin(), m.limits.end());
    }
    CrossLists cross = ExactCrossLists(descriptors, mesh, existing, d_, limit, &cutoffs);
    if (cross.to_new.size() != descriptor_count_) {
      return Status::Internal("R-lists and indexed descriptors differ in number");
    }
    // to_new runs over the existing descriptors in (mesh, point) order; only those within
    // their limit can take the new mesh.
    std::size_t i = 0;
    for (const auto& [id, m] : meshes_) {
      if (!m.held) continue;
      for (std::size_t p = 0; p < Rows(m); ++p, ++i) {
        if (cross.to_new[i].distance <= m.limits[p]) {
          plan.enters.push_back({id, static_cast<std::uint32_t>(p), cross.to_new[i]});
        }
      }
    }
    plan.nearest_here = std::move(cross.own);
  } else {
    std::set<Label> reached;
    for (std::size_t j = 0; j < rows; ++j) {
      for (const index::Neighbor& x : tree_->ReverseRange(&descriptors[j * static_cast<std::size_t>(d_)])) {
        reached.insert(x.label);
      }
    }
    for (const Label& x : reached) {
      const float* v = Row(meshes_.at(x.mesh), x.point);
      MeshNeighbor best{kInf, mesh, 0};
      for (std::size_t p = 0; p < rows; ++p) {
        const double dist = Distance(v, &descriptors[p * static_cast<std::size_t>(d_)], d_);
        if (dist < best.distance) best = {dist, mesh, static_cast<std::uint32_t>(p)};
      }
      plan.enters.push_back({x.mesh, x.point, best});
    }
    plan.nearest_here = ExactMeshListsOf(descriptors, mesh, existing, d_, limit);
  }
  return plan;
}

Status RListMaintainer::ApplyInsert(const InsertPlan& plan, std::uint64_t mesh, int class_id,
                                    const std::vector<float>* rows_in,
                                    const std::vector<std::vector<MeshNeighbor>>& own, RListChanges* changes) {
  SHAPEDB_RETURN_IF_ERROR(CheckClass(class_id));
  if (meshes_.contains(mesh)) return Status::AlreadyExists("mesh " + std::to_string(mesh) + " is already indexed");
  if (rows_in == nullptr && !options_.distributed) {
    return Status::Internal("a maintainer of one shard holds every mesh it knows");
  }
  RListChanges local;
  RListChanges& out = changes ? *changes : local;
  const std::size_t limit = capacity();

  // The new mesh's ordinal is taken now, so that its entries can be written into the lists;
  // its own lists come after.
  MeshEntry& added = AddEntry(mesh, class_id, rows_in ? *rows_in : std::vector<float>(), rows_in != nullptr);
  for (const InsertPlan::Entry& c : plan.enters) {
    MeshEntry& m = meshes_.at(c.mesh);
    const std::size_t p = c.point;
    const MeshNeighbor& e = c.nearest;
    if (!(std::pair{e.distance, e.mesh} < Threshold(m, p))) continue;
    // The first entry the new one sorts before, by (distance, mesh, point), with distances
    // measured again where the bisection looks.
    std::size_t lo = 0, hi = m.length[p];
    while (lo < hi) {
      const std::size_t mid = lo + (hi - lo) / 2;
      if (SortsBefore(e, m, p, mid)) {
        hi = mid;
      } else {
        lo = mid + 1;
      }
    }
    const auto position = static_cast<std::uint32_t>(lo);
    if (position < static_cast<std::uint32_t>(options_.r)) out.prefixes.insert({m.id, c.point});
    // In place, within the list's fixed run of slots (the last one falls off when full).
    const std::size_t n = m.length[p];
    MoveEntries(&m, p, position, position + 1, std::min(n, limit - 1) - position);
    PutEntry(&m, p, position, e, added.ordinal);
    m.length[p] = static_cast<std::uint32_t>(std::min(n + 1, limit));
    ListChanged(&m, p);
    const Label x_label{m.id, c.point};
    out.lists.insert(x_label);
    out.splices.push_back({x_label, position, 0, e, m.length[p]});
  }
  if (rows_in != nullptr) {
    // The new descriptors become searchable, then get their own lists (which exclude them).
    const std::size_t rows = Rows(added);
    if (own.size() != rows) return Status::Internal("a new mesh's lists and rows differ in number");
    for (std::size_t j = 0; j < rows && tree_; ++j) {
      SHAPEDB_RETURN_IF_ERROR(tree_->Insert({mesh, static_cast<std::uint32_t>(j)}, Row(added, j)));
    }
    for (std::size_t j = 0; j < rows; ++j) {
      const Label l{mesh, static_cast<std::uint32_t>(j)};
      SetList(&added, j, own[j]);
      out.lists.insert(l);
      out.prefixes.insert(l);
      out.replaced.insert(l);
    }
  }
  Rescore(class_id, &out);
  return Status::OK();
}

Status RListMaintainer::Insert(std::uint64_t mesh, int class_id, const std::vector<float>& descriptors,
                               RListChanges* changes) {
  SHAPEDB_RETURN_IF_ERROR(CheckClass(class_id));
  SHAPEDB_ASSIGN_OR_RETURN(InsertPlan plan, PlanInsert(mesh, descriptors));
  // One shard: the nearest meshes here are the lists.
  return ApplyInsert(plan, mesh, class_id, &descriptors, plan.nearest_here, changes);
}

Result<std::vector<Label>> RListMaintainer::BeginRemove(std::uint64_t mesh, RListChanges* changes) {
  const auto found = meshes_.find(mesh);
  if (found == meshes_.end()) return Status::NotFound("mesh " + std::to_string(mesh) + " is not indexed");
  RListChanges& out = *changes;
  const int class_id = found->second.class_id;
  const std::uint32_t ordinal = found->second.ordinal;
  const std::size_t rows = Rows(found->second);
  for (std::size_t j = 0; j < rows && tree_; ++j) {
    SHAPEDB_RETURN_IF_ERROR(tree_->Remove({mesh, static_cast<std::uint32_t>(j)}));
  }
  descriptor_count_ -= rows;
  meshes_.erase(found);
  by_ordinal_[ordinal] = nullptr;
  if (class_id >= 0 && --class_size_[class_id] == 0) class_size_.erase(class_id);
  // The lists that hold the mesh, by one pass over all lists: an inverted index mesh ->
  // dependents cost more memory than the lists themselves (22 million set nodes per scale at
  // R = 128 on the PSB training set) to save a pass of a few tens of milliseconds.
  struct Dependent {
    MeshEntry* entry;
    std::uint32_t point;
    std::uint32_t position;
  };
  std::vector<MeshEntry*> entries;
  entries.reserve(meshes_.size());
  for (auto& [id, m] : meshes_) {
    if (m.held) entries.push_back(&m);
  }
  std::vector<std::vector<Dependent>> per_mesh(entries.size());
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, entries.size(), 8),
                    [&](const tbb::blocked_range<std::size_t>& range) {
                      for (std::size_t i = range.begin(); i != range.end(); ++i) {
                        MeshEntry& m = *entries[i];
                        for (std::size_t p = 0; p < Rows(m); ++p) {
                          const Slot* list = ListOf(m, p);
                          for (std::uint32_t k = 0; k < m.length[p]; ++k) {
                            if (list[k].mesh != ordinal) continue;
                            per_mesh[i].push_back({&m, static_cast<std::uint32_t>(p), k});
                            break;
                          }
                        }
                      }
                    });
  const std::size_t others = meshes_.size() - 1;  // for a dependent: every mesh but its own
  std::vector<Label> search_again;
  for (const std::vector<Dependent>& dependents : per_mesh) {
    for (const Dependent& dep : dependents) {
      MeshEntry& owner = *dep.entry;
      const std::size_t p = dep.point;
      const Label x{owner.id, dep.point};
      if (dep.position < static_cast<std::uint32_t>(options_.r)) out.prefixes.insert(x);
      MoveEntries(&owner, p, dep.position + 1, dep.position, owner.length[p] - dep.position - 1);
      --owner.length[p];
      out.splices.push_back({x, dep.position, 1, std::nullopt, owner.length[p]});
      if (static_cast<int>(owner.length[p]) < options_.r && owner.length[p] < others) {
        // The spare entries are used up: search again (FinishRemove).
        search_again.push_back(x);
      } else {
        ListChanged(&owner, p);
      }
      out.lists.insert(x);
    }
  }
  // The ordinal is free once no list names it.
  free_ordinals_.push_back(ordinal);
  out.meshes.insert(mesh);  // the callers' records of it (deleted, or rewritten without lists)
  return search_again;
}

const float* RListMaintainer::Descriptor(Label label) const {
  const MeshEntry* m = Find(label.mesh);
  return m == nullptr || label.point >= Rows(*m) ? nullptr : Row(*m, label.point);
}

std::vector<std::vector<MeshNeighbor>> RListMaintainer::NearestHere(const std::vector<float>& queries,
                                                                   const std::vector<std::uint64_t>& exclude,
                                                                   std::size_t limit) const {
  if (tree_) {
    std::vector<std::vector<MeshNeighbor>> out;
    for (std::size_t i = 0; i < exclude.size(); ++i) {
      out.push_back(tree_->NearestMeshes(&queries[i * static_cast<std::size_t>(d_)], limit, exclude[i], nullptr));
    }
    return out;
  }
  // One blocked product over every held descriptor for all of them (the tree's answers, ties
  // included: ExactMeshLists' contract).
  return ExactMeshListsOfRows(queries, exclude, HeldRows(), d_, limit);
}

RListMaintainer::SearchAgain RListMaintainer::SearchAgainOf(const std::vector<Label>& labels) const {
  SearchAgain out;
  for (const Label& x : labels) {
    const float* row = Descriptor(x);
    out.rows.insert(out.rows.end(), row, row + d_);
    out.exclude.push_back(x.mesh);
  }
  return out;
}

Status RListMaintainer::FinishRemove(const std::vector<Label>& searched,
                                     const std::vector<std::vector<MeshNeighbor>>& lists, int class_id,
                                     RListChanges* changes) {
  if (searched.size() != lists.size()) return Status::Internal("lists searched again and their labels differ");
  RListChanges& out = *changes;
  for (std::size_t i = 0; i < searched.size(); ++i) {
    const auto found = meshes_.find(searched[i].mesh);
    if (found == meshes_.end() || searched[i].point >= Rows(found->second)) {
      return Status::Internal("a list searched again is not held here");
    }
    SetList(&found->second, searched[i].point, lists[i]);
    out.replaced.insert(searched[i]);
  }
  // The mesh's own records were removed by BeginRemove's caller; it is no mesh of the lists.
  out.meshes.clear();
  // The class that shrank is rescored whole; every changed list in any case.
  Rescore(class_size_.contains(class_id) ? class_id : -1, &out);
  return Status::OK();
}

Status RListMaintainer::Remove(std::uint64_t mesh, RListChanges* changes) {
  RListChanges local;
  RListChanges& out = changes ? *changes : local;
  const int class_id = ClassOf(mesh);
  SHAPEDB_ASSIGN_OR_RETURN(const std::vector<Label> again, BeginRemove(mesh, &out));
  // One shard: the nearest meshes here are the lists.
  const SearchAgain asked = SearchAgainOf(again);
  return FinishRemove(again, NearestHere(asked.rows, asked.exclude, capacity()), class_id, &out);
}

Status RListMaintainer::IndexAll(std::vector<BulkMesh> meshes) {
  if (!meshes_.empty()) return Status::FailedPrecondition("a bulk load needs an empty maintainer");
  for (BulkMesh& m : meshes) {
    SHAPEDB_RETURN_IF_ERROR(CheckClass(m.class_id));
    if (m.descriptors.empty() || m.descriptors.size() % static_cast<std::size_t>(d_) != 0) {
      return Status::InvalidArgument("descriptors of mesh " + std::to_string(m.mesh) + " must be a non-empty #P by " +
                                     std::to_string(d_) + " matrix");
    }
    if (!std::all_of(m.descriptors.begin(), m.descriptors.end(), [](float v) { return std::isfinite(v); })) {
      return Status::InvalidArgument("descriptors of mesh " + std::to_string(m.mesh) + " have a non-finite component");
    }
    if (meshes_.contains(m.mesh)) return Status::InvalidArgument("mesh " + std::to_string(m.mesh) + " is given twice");
    if (m.descriptors.size() / static_cast<std::size_t>(d_) > kMaxRows) {
      return Status::InvalidArgument("mesh " + std::to_string(m.mesh) + " has more than 65536 descriptors");
    }
    AddEntry(m.mesh, m.class_id, std::move(m.descriptors));
  }
  if (!tree_) return Status::OK();
  for (const auto& [id, m] : meshes_) {
    for (std::size_t p = 0; p < Rows(m); ++p) {
      SHAPEDB_RETURN_IF_ERROR(tree_->Insert({id, static_cast<std::uint32_t>(p)}, Row(m, p)));
    }
  }
  tree_->Optimize();
  return Status::OK();
}

Status RListMaintainer::BuildAll(std::vector<BulkMesh> meshes) {
  SHAPEDB_RETURN_IF_ERROR(BuildHeld(std::move(meshes), {}));
  FinishLists();
  return Status::OK();
}

Status RListMaintainer::BuildHeld(std::vector<BulkMesh> meshes,
                                  const std::vector<std::pair<std::uint64_t, int>>& remote) {
  SHAPEDB_RETURN_IF_ERROR(IndexAll(std::move(meshes)));
  std::vector<MeshRows> rows;
  std::vector<std::pair<MeshEntry*, std::uint32_t>> list_of_row;  // the lists come mesh by mesh, point by point
  list_of_row.reserve(descriptor_count_);
  for (auto& [id, m] : meshes_) {
    rows.push_back({id, &m.descriptors});
    for (std::size_t p = 0; p < Rows(m); ++p) list_of_row.emplace_back(&m, static_cast<std::uint32_t>(p));
  }
  // Each list goes into its slots as soon as it is computed (from the worker threads; each
  // row writes only its own list), so that the lists of a scale are never held twice. Exact,
  // or its meshes proposed by a graph (a sharded build's lists are exact).
  ApproximateListOptions how = options_.approximate;
  if (options_.distributed) how.search_breadth = 0;
  ApproximateMeshListsInto(rows, d_, capacity(), how, [&](std::size_t row, const std::vector<MeshNeighbor>& list) {
    auto [m, p] = list_of_row[row];
    for (std::size_t i = 0; i < list.size(); ++i) PutEntry(m, p, i, list[i], meshes_.at(list[i].mesh).ordinal);
    m->length[p] = static_cast<std::uint32_t>(list.size());
  });
  // The other shards' meshes, by class; their descriptors come in MergeBlock.
  return AddRemotes(remote);
}

Status RListMaintainer::MergeBlock(const std::vector<std::uint64_t>& ids, const std::vector<std::vector<float>>& rows) {
  if (ids.size() != rows.size()) return Status::Internal("a block's ids and rows differ in number");
  if (ids.empty()) return Status::OK();
  std::vector<MeshRows> block;
  for (std::size_t i = 0; i < ids.size(); ++i) {
    const MeshEntry* m = Find(ids[i]);
    if (m == nullptr || m->held)
      return Status::Corruption("mesh " + std::to_string(ids[i]) + " of another shard is unknown here");
    block.push_back({ids[i], &rows[i]});
  }
  std::vector<float> queries;
  std::vector<std::uint64_t> exclude;
  std::vector<std::pair<MeshEntry*, std::uint32_t>> list_of_row;
  queries.reserve(descriptor_count_ * static_cast<std::size_t>(d_));
  for (auto& [id, m] : meshes_) {
    if (!m.held) continue;
    queries.insert(queries.end(), m.descriptors.begin(), m.descriptors.end());
    for (std::size_t p = 0; p < Rows(m); ++p) {
      exclude.push_back(id);
      list_of_row.emplace_back(&m, static_cast<std::uint32_t>(p));
    }
  }
  if (list_of_row.empty()) return Status::OK();
  const std::vector<std::vector<MeshNeighbor>> nearest = ExactMeshListsOfRows(queries, exclude, block, d_, capacity());
  tbb::parallel_for(std::size_t{0}, list_of_row.size(), [&](std::size_t r) {
    auto [m, p] = list_of_row[r];
    const std::vector<MeshNeighbor> merged = MergeSorted(List({m->id, p}), nearest[r], capacity());
    for (std::size_t i = 0; i < merged.size(); ++i) PutEntry(m, p, i, merged[i], meshes_.at(merged[i].mesh).ordinal);
    m->length[p] = static_cast<std::uint32_t>(merged.size());
  });
  return Status::OK();
}

Status RListMaintainer::MeasureBlock(const std::vector<std::uint64_t>& ids,
                                     const std::vector<std::vector<float>>& rows) {
  if (ids.size() != rows.size()) return Status::Internal("a block's ids and rows differ in number");
  std::map<std::uint32_t, const std::vector<float>*> by_ordinal;  // the block's meshes, by ordinal here
  for (std::size_t i = 0; i < ids.size(); ++i) {
    const MeshEntry* m = Find(ids[i]);
    if (m == nullptr || m->held)
      return Status::Corruption("mesh " + std::to_string(ids[i]) + " of another shard is unknown here");
    by_ordinal.emplace(m->ordinal, &rows[i]);
  }
  if (by_ordinal.empty()) return Status::OK();
  std::vector<MeshEntry*> entries;
  for (auto& [id, m] : meshes_) {
    if (m.held) entries.push_back(&m);
  }
  Status bad;
  std::mutex bad_mu;
  tbb::parallel_for(std::size_t{0}, entries.size(), [&](std::size_t e) {
    MeshEntry& m = *entries[e];
    for (std::size_t p = 0; p < Rows(m); ++p) {
      const Slot* list = ListOf(m, p);
      for (std::uint32_t i = 0; i < m.length[p]; ++i) {
        const auto it = by_ordinal.find(list[i].mesh);
        if (it == by_ordinal.end()) continue;
        const std::size_t at = static_cast<std::size_t>(list[i].point) * static_cast<std::size_t>(d_);
        if (at + static_cast<std::size_t>(d_) > it->second->size()) {
          std::lock_guard<std::mutex> lock(bad_mu);
          bad = Status::Corruption("R-list of mesh " + std::to_string(m.id) + " point " + std::to_string(p) +
                                   " names a descriptor its mesh does not have");
          continue;
        }
        const double d = Distance(Row(m, p), it->second->data() + at, d_);
        m.distances[p * capacity() + i] = d;
        ListOf(m, p)[i].hint = MakeSlot(0, 0, d).hint;
      }
    }
  });
  return bad;
}

void RListMaintainer::FinishLists() {
  std::vector<MeshEntry*> entries;
  entries.reserve(meshes_.size());
  for (auto& [id, m] : meshes_) {
    if (m.held) entries.push_back(&m);
  }
  // Limits and scores read only lists and classes, each task writing its own mesh's.
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, entries.size(), 4),
                    [&](const tbb::blocked_range<std::size_t>& range) {
                      for (std::size_t i = range.begin(); i != range.end(); ++i) {
                        MeshEntry& m = *entries[i];
                        for (std::size_t p = 0; p < Rows(m); ++p) {
                          m.limits[p] = LimitOf(m, p);
                          m.scores[p] = ComputeScore(m, p);
                        }
                      }
                    });
  // The tree is not safe for concurrent writes.
  if (!options_.scan_candidates) {
    for (MeshEntry* m : entries) {
      for (std::size_t p = 0; p < Rows(*m); ++p)
        (void)tree_->SetWeight({m->id, static_cast<std::uint32_t>(p)}, m->limits[p]);
    }
  }
}

Status RListMaintainer::BeginLoad(std::vector<BulkMesh> meshes) { return BeginLoadHeld(std::move(meshes), {}); }

Status RListMaintainer::BeginLoadHeld(std::vector<BulkMesh> meshes,
                                      const std::vector<std::pair<std::uint64_t, int>>& remote) {
  SHAPEDB_RETURN_IF_ERROR(IndexAll(std::move(meshes)));
  SHAPEDB_RETURN_IF_ERROR(AddRemotes(remote));
  for (auto& [id, m] : meshes_) m.loaded.assign(Rows(m), 0);
  loading_ = true;
  return Status::OK();
}

Status RListMaintainer::LoadList(Label label, const std::vector<StoredEntry>& stored) {
  const auto where = [&] {
    return "R-list of mesh " + std::to_string(label.mesh) + " point " + std::to_string(label.point);
  };
  if (!loading_) return Status::FailedPrecondition("LoadList outside a load");
  const auto found = meshes_.find(label.mesh);
  if (found == meshes_.end() || label.point >= Rows(found->second)) {
    return Status::Corruption(where() + " belongs to no indexed descriptor");
  }
  MeshEntry& m = found->second;
  if (m.loaded[label.point]) return Status::Corruption(where() + " is given twice");
  // A stored list is the exact first L meshes, min(R, others) <= L <= R + spare.
  const std::size_t want = std::min(static_cast<std::size_t>(options_.r), meshes_.size() - 1);
  if (stored.size() < want || stored.size() > capacity()) {
    return Status::Corruption(where() + " has " + std::to_string(stored.size()) + " entries, not " +
                              std::to_string(want) + " to " + std::to_string(capacity()));
  }
  // Reused per thread: the scales load in parallel, one list after another.
  thread_local std::vector<std::uint64_t> named;  // the list's meshes, sorted to find repeats
  named.clear();
  for (const auto& entry : stored) named.push_back(entry.first);
  std::sort(named.begin(), named.end());
  if (const auto twice = std::adjacent_find(named.begin(), named.end()); twice != named.end()) {
    return Status::Corruption(where() + " names mesh " + std::to_string(*twice) + " twice");
  }
  const float* x = Row(m, label.point);
  MeshNeighbor previous{};
  bool measured_all = true;
  for (std::size_t i = 0; i < stored.size(); ++i) {
    const auto [mesh, point] = stored[i];
    const MeshEntry* other = Find(mesh);
    // Every mesh has as many descriptors as this one (the database's points); another shard's
    // are measured when its block comes (MeasureBlock).
    const bool known = other != nullptr && mesh != label.mesh && point < (other->held ? Rows(*other) : Rows(m));
    if (!known) {
      return Status::Corruption(where() + " names mesh " + std::to_string(mesh) + " point " + std::to_string(point) +
                                ", which it cannot hold");
    }
    if (!other->held) {
      PutEntry(&m, label.point, i, {std::nan(""), mesh, point}, other->ordinal);
      measured_all = false;
      continue;
    }
    const MeshNeighbor e{Distance(x, Row(*other, point), d_), mesh, point};
    if (measured_all && i > 0 && !(previous < e)) return Status::Corruption(where() + " is out of order");
    previous = e;
    PutEntry(&m, label.point, i, e, other->ordinal);
  }
  m.length[label.point] = static_cast<std::uint32_t>(stored.size());
  m.loaded[label.point] = 1;
  return Status::OK();
}

Status RListMaintainer::FinishLoad() {
  if (!loading_) return Status::FailedPrecondition("FinishLoad outside a load");
  for (auto& [id, m] : meshes_) {
    for (std::size_t p = 0; p < Rows(m); ++p) {
      const std::string where = "R-list of mesh " + std::to_string(id) + " point " + std::to_string(p);
      if (!m.loaded[p]) return Status::Corruption(where + " is missing");
      if (!options_.distributed) continue;
      // Distributed: every distance is known now, and the list must be in order.
      for (std::uint32_t i = 0; i < m.length[p]; ++i) {
        if (std::isnan(m.distances[p * capacity() + i])) {
          return Status::Corruption(where + " names a descriptor of a mesh no shard holds");
        }
        if (i > 0 && !(EntryOf(m, p, i - 1) < EntryOf(m, p, i))) return Status::Corruption(where + " is out of order");
      }
    }
    m.loaded.clear();
    m.loaded.shrink_to_fit();
  }
  loading_ = false;
  FinishLists();
  return Status::OK();
}

Status RListMaintainer::LoadAll(std::vector<BulkMesh> meshes, const std::vector<std::vector<StoredEntry>>& lists) {
  SHAPEDB_RETURN_IF_ERROR(BeginLoad(std::move(meshes)));
  std::size_t i = 0;
  for (const auto& [id, m] : meshes_) {
    for (std::size_t p = 0; p < Rows(m); ++p, ++i) {
      if (i >= lists.size()) {
        return Status::Corruption("R-list of mesh " + std::to_string(id) + " point " + std::to_string(p) +
                                  " is missing");
      }
      SHAPEDB_RETURN_IF_ERROR(LoadList({id, static_cast<std::uint32_t>(p)}, lists[i]));
    }
  }
  if (i != lists.size()) return Status::Corruption("more R-lists than descriptors");
  return FinishLoad();
}

std::vector<MeshNeighbor> RListMaintainer::List(Label label) const {
  std::vector<MeshNeighbor> out;
  const MeshEntry* m = Find(label.mesh);
  if (m == nullptr || label.point >= Rows(*m)) return out;
  out.reserve(m->length[label.point]);
  for (std::uint32_t i = 0; i < m->length[label.point]; ++i) out.push_back(EntryOf(*m, label.point, i));
  return out;
}

RListMaintainer::ListAudit RListMaintainer::AuditList(Label label) const {
  ListAudit out;
  const MeshEntry* m = Find(label.mesh);
  if (m == nullptr || !m->held || label.point >= Rows(*m)) return out;
  std::vector<MeshRows> held;
  for (const auto& [id, e] : meshes_) {
    if (e.held) held.push_back({id, &e.descriptors});
  }
  const float* x = Row(*m, label.point);
  const std::vector<float> q(x, x + d_);
  const std::vector<MeshNeighbor> exact = ExactMeshListsOf(q, label.mesh, held, d_, capacity())[0];
  const std::vector<MeshNeighbor> list = List(label);
  out.recall = ListRecall(exact, list, static_cast<std::size_t>(options_.r));
  for (const MeshNeighbor& e : list) {
    const MeshEntry* other = Find(e.mesh);
    if (other == nullptr || !other->held) continue;
    for (std::size_t p = 0; p < Rows(*other); ++p) {
      const MeshNeighbor at{Distance(x, Row(*other, p), d_), e.mesh, static_cast<std::uint32_t>(p)};
      if (at < e) out.nearest_points = false;
    }
  }
  return out;
}

std::vector<StoredEntry> RListMaintainer::StoredList(Label label) const {
  std::vector<StoredEntry> out;
  const MeshEntry* m = Find(label.mesh);
  if (m == nullptr || label.point >= Rows(*m)) return out;
  const Slot* list = ListOf(*m, label.point);
  out.reserve(m->length[label.point]);
  for (std::uint32_t i = 0; i < m->length[label.point]; ++i)
    out.emplace_back(by_ordinal_[list[i].mesh]->id, list[i].point);
  return out;
}

std::size_t RListMaintainer::ListLength(Label label) const {
  const MeshEntry* m = Find(label.mesh);
  return m == nullptr || label.point >= Rows(*m) ? 0 : m->length[label.point];
}

double RListMaintainer::ListDistance(Label label, std::size_t i) const {
  return EntryDistance(*Find(label.mesh), label.point, i);
}

double RListMaintainer::Score(Label label) const {
  const MeshEntry* m = Find(label.mesh);
  return m == nullptr || label.point >= Rows(*m) ? std::nan("") : m->scores[label.point];
}

double RListMaintainer::NormalizedScore(Label label) const {
  const double kept = Score(label);
  if (!options_.score_gains || std::isnan(kept)) return kept;
  return engine::NormalizeGain(options_.metric, kept, ClassSize(Find(label.mesh)->class_id));
}

int RListMaintainer::ClassSize(int class_id) const {
  const auto it = class_size_.find(class_id);
  return it == class_size_.end() ? 0 : it->second;
}

RListMaintainer::Memory RListMaintainer::MemoryUse() const {
  Memory out;
  for (const auto& [id, m] : meshes_) {
    out.lists += m.slots.capacity() * sizeof(Slot);
    out.descriptors += m.descriptors.capacity() * sizeof(float);
    out.per_list +=
        m.length.capacity() * sizeof(std::uint32_t) + (m.scores.capacity() + m.limits.capacity()) * sizeof(double);
    out.distances += m.distances.capacity() * sizeof(double);
  }
  out.tree = tree_ ? tree_->MemoryUse() : 0;
  return out;
}

RListMaintainer::Snapshot RListMaintainer::Export() const {
  Snapshot s;
  for (const auto& [id, m] : meshes_) {
    for (std::size_t p = 0; p < Rows(m); ++p) {
      const Label l{id, static_cast<std::uint32_t>(p)};
      std::vector<MeshNeighbor> list = List(l);
      if (list.size() > static_cast<std::size_t>(options_.r)) list.resize(static_cast<std::size_t>(options_.r));
      s.lists[l] = std::move(list);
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
      std::vector<MeshNeighbor> all;
      for (const auto& [other, o] : meshes_) {
        if (other != id) all.push_back(MeshDistance(Row(m, p), o));
      }
      std::sort(all.begin(), all.end());
      if (all.size() > static_cast<std::size_t>(options_.r)) all.resize(static_cast<std::size_t>(options_.r));
      // The score of the list as the maintainer computes it: by the classes of its first R.
      std::vector<int> ranks;
      engine::RelevantRanks(all.size(), m.class_id, [&](std::size_t i) { return meshes_.at(all[i].mesh).class_id; },
                            &ranks);
      s.scores[l] = m.class_id < 0 ? std::nan("") : KeptScore(ranks, m.class_id);
      s.lists[l] = std::move(all);
    }
  }
  return s;
}

}  // namespace shapedb::index
