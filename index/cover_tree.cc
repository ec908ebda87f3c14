// A cover tree in the explicit-level form of Beygelzimer, Kakade and Langford (2006): every
// node is one descriptor at an integer level i; its children lie within 2^i of it (covering)
// and are inserted only where no existing child covers them (separation). Each node also
// keeps an upper bound on the distance to any of its descendants, and queries prune with
// that bound alone, so answers are exact whatever shape removals leave the tree in.
//
// Removal promotes one child into the removed node's place (most nodes are leaves, which
// simply go), so it costs O(#children) and never rebuilds a subtree.
#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <queue>
#include <set>
#include <unordered_map>
#include <unordered_set>

#include "index/nearest_index.h"

namespace shapedb::index {
namespace {

// Covering radius base^level. The paper's base 2; on the PSB's compressed HSD a smaller base
// (1.6, 1.3, 1.15, as in Izbicki and Shelton's faster cover trees) builds faster but answers
// R-nearest-mesh queries 10-40 % slower (bench/index_bench.cc).
constexpr double kBase = 2.0;
constexpr double kInfinity = std::numeric_limits<double>::infinity();
constexpr int kMinLevel = -200;  // identical descriptors stack as children here, not deeper

struct LabelHash {
  std::size_t operator()(const Label& l) const {
    return std::hash<std::uint64_t>()(l.mesh * 0x9E3779B97F4A7C15ull ^ l.point);
  }
};

class CoverTree final : public NearestIndex {
 public:
  explicit CoverTree(int d) : d_(d) {}

  int dimension() const override { return d_; }
  std::size_t size() const override { return where_.size(); }
  std::uint64_t distance_evaluations() const override { return evaluations_.load(std::memory_order_relaxed); }
  void Optimize() override { Compact(); }
  std::size_t MemoryUse() const override {
    std::size_t children = 0;
    for (const Node& n : nodes_) children += n.children.capacity() * sizeof(int);
    // An unordered_map node holds the pair and a next pointer; the table one pointer a bucket.
    const std::size_t lookup =
        where_.size() * (sizeof(std::pair<const Label, int>) + sizeof(void*)) + where_.bucket_count() * sizeof(void*);
    return nodes_.capacity() * sizeof(Node) + children + data_.capacity() * sizeof(float) +
           free_.capacity() * sizeof(int) + lookup;
  }

  Status Insert(Label label, const float* v) override {
    if (where_.contains(label)) return Status::AlreadyExists("descriptor already indexed");
    if (!std::all_of(v, v + d_, [](float x) { return std::isfinite(x); })) {
      return Status::InvalidArgument("descriptor has a non-finite component");
    }
    const int n = NewNode(label, v);
    Place(n);
    if (where_.size() >= 1024 && where_.size() >= 2 * compacted_at_) Compact();
    return Status::OK();
  }

  Status Remove(Label label) override {
    const auto it = where_.find(label);
    if (it == where_.end()) return Status::NotFound("descriptor not indexed");
    const int n = it->second;
    where_.erase(it);
    Node& node = nodes_[n];
    const int parent = node.parent;
    int replacement = -1;
    if (!node.children.empty()) {
      // The first child takes the node's place and level and adopts its siblings: each lies
      // within 2 * base^(level - 1) <= base^level of it (base 2), so covering still holds,
      // and every former descendant x of the node has d(c, x) <= d(c, node) + max_dist(node).
      replacement = node.children.front();
      Node& c = nodes_[replacement];
      c.level = node.level;
      c.parent = parent;
      c.max_dist = std::max(c.max_dist, node.max_dist + Distance(Point(replacement), Point(n), d_));
      for (std::size_t i = 1; i < node.children.size(); ++i) {
        const int sibling = node.children[i];
        nodes_[sibling].parent = replacement;
        c.children.push_back(sibling);
        c.max_weight = std::max(c.max_weight, nodes_[sibling].max_weight);
      }
    }
    if (parent < 0) {
      root_ = replacement;
    } else {
      auto& siblings = nodes_[parent].children;
      auto at = std::find(siblings.begin(), siblings.end(), n);
      if (replacement >= 0) {
        *at = replacement;
      } else {
        siblings.erase(at);
      }
    }
    Free(n);
    return Status::OK();
  }

  std::vector<Neighbor> KNearest(const float* q, std::size_t k) const override {
    std::set<Neighbor> best;  // the k best so far
    if (k == 0) return {};
    Search(
        q,
        [&](int n, double d) {
          if (best.size() == k && d > best.rbegin()->distance) return;
          const Neighbor x{d, nodes_[n].label};
          if (best.size() < k) {
            best.insert(x);
          } else if (x < *best.rbegin()) {
            best.erase(std::prev(best.end()));
            best.insert(x);
          }
        },
        [&] { return best.size() < k ? kInfinity : best.rbegin()->distance; });
    return {best.begin(), best.end()};
  }

  std::vector<Neighbor> Range(const float* q, double r) const override {
    std::vector<Neighbor> out;
    if (root_ < 0) return out;
    std::vector<std::pair<int, double>> stack{{root_, QueryDistance(q, root_)}};
    while (!stack.empty()) {
      const auto [n, dn] = stack.back();
      stack.pop_back();
      if (dn <= r) out.push_back({dn, nodes_[n].label});
      for (int c : nodes_[n].children) {
        const double dc = QueryDistance(q, c);
        if (LowerBound(dc, nodes_[c].max_dist) <= r) stack.emplace_back(c, dc);
      }
    }
    std::sort(out.begin(), out.end());
    return out;
  }

  Status SetWeight(Label label, double weight) override {
    const auto it = where_.find(label);
    if (it == where_.end()) return Status::NotFound("descriptor not indexed");
    int n = it->second;
    const double old = nodes_[n].weight;
    nodes_[n].weight = weight;
    if (weight >= old) {
      // Raise the bounds on the way up until one already covers it.
      for (; n >= 0 && nodes_[n].max_weight < weight; n = nodes_[n].parent) nodes_[n].max_weight = weight;
      return Status::OK();
    }
    // Lowered: recompute bounds upwards while this subtree may have been what set them
    // (a stale bound is still an upper bound, only a weaker one).
    for (; n >= 0; n = nodes_[n].parent) {
      double m = nodes_[n].weight;
      for (int c : nodes_[n].children) m = std::max(m, nodes_[c].max_weight);
      if (m == nodes_[n].max_weight) break;
      const double was = nodes_[n].max_weight;
      nodes_[n].max_weight = m;
      if (nodes_[n].parent >= 0 && nodes_[nodes_[n].parent].max_weight != was) break;
    }
    return Status::OK();
  }

  std::vector<Neighbor> ReverseRange(const float* q) const override {
    std::vector<Neighbor> out;
    if (root_ < 0) return out;
    std::vector<std::pair<int, double>> stack{{root_, QueryDistance(q, root_)}};
    while (!stack.empty()) {
      const auto [n, dn] = stack.back();
      stack.pop_back();
      if (dn <= nodes_[n].weight) out.push_back({dn, nodes_[n].label});
      for (int c : nodes_[n].children) {
        if (nodes_[c].max_weight == -kInfinity) continue;
        const double dc = QueryDistance(q, c);
        if (LowerBound(dc, nodes_[c].max_dist) <= nodes_[c].max_weight) stack.emplace_back(c, dc);
      }
    }
    std::sort(out.begin(), out.end());
    return out;
  }

  std::vector<MeshNeighbor> NearestMeshes(const float* q, std::size_t r, std::uint64_t exclude,
                                          const MeshFilter& filter) const override {
    if (r == 0) return {};
    // The r best meshes so far, each at its best descriptor, and where each one is.
    std::set<MeshNeighbor> top;
    std::unordered_map<std::uint64_t, std::set<MeshNeighbor>::iterator> in_top;
    std::unordered_map<std::uint64_t, bool> accepted;
    Search(
        q,
        [&](int n, double d) {
          // Beyond the r-th best mesh: it can neither enter nor improve any of the r.
          if (top.size() == r && d > top.rbegin()->distance) return;
          const Label& l = nodes_[n].label;
          if (l.mesh == exclude) return;
          if (filter) {
            auto [it, fresh] = accepted.try_emplace(l.mesh, true);
            if (fresh) it->second = filter(l.mesh);
            if (!it->second) return;
          }
          const MeshNeighbor x{d, l.mesh, l.point};
          if (auto it = in_top.find(l.mesh); it != in_top.end()) {
            if (x < *it->second) {
              top.erase(it->second);
              it->second = top.insert(x).first;
            }
            return;
          }
          if (top.size() == r) {
            if (!(x < *top.rbegin())) return;
            in_top.erase(top.rbegin()->mesh);
            top.erase(std::prev(top.end()));
          }
          in_top[l.mesh] = top.insert(x).first;
        },
        [&] { return top.size() < r ? kInfinity : top.rbegin()->distance; });
    return {top.begin(), top.end()};
  }

 private:
  struct Node {
    Label label;
    int level = 0;
    int parent = -1;
    double max_dist = 0;             // >= the distance to every descendant
    double weight = -kInfinity;      // the caller's reach of this descriptor (ReverseRange)
    double max_weight = -kInfinity;  // >= the weight of this node and every descendant
    std::vector<int> children;
  };

  // A lower bound on the distance from q to anything under a node at distance d with bound
  // m; the slack absorbs rounding in the triangle inequality.
  static double LowerBound(double d, double m) { return std::max(0.0, d - m - 1e-9 * (d + m)); }

  const float* Point(int n) const { return &data_[static_cast<std::size_t>(n) * static_cast<std::size_t>(d_)]; }

  int NewNode(Label label, const float* v) {
    int n;
    if (!free_.empty()) {
      n = free_.back();
      free_.pop_back();
      nodes_[n] = Node{};
      std::copy_n(v, d_, &data_[static_cast<std::size_t>(n) * static_cast<std::size_t>(d_)]);
    } else {
      n = static_cast<int>(nodes_.size());
      nodes_.emplace_back();
      data_.insert(data_.end(), v, v + d_);
    }
    nodes_[n].label = label;
    where_[label] = n;
    return n;
  }

  void Free(int n) {
    nodes_[n] = Node{};
    free_.push_back(n);
  }

  static double Cover(int level) { return std::pow(kBase, level); }

  // Puts a detached node into the tree.
  void Place(int p) {
    if (root_ < 0) {
      root_ = p;
      nodes_[p].level = 0;
      nodes_[p].parent = -1;
      return;
    }
    const float* v = Point(p);
    double d = Distance(v, Point(root_), d_);
    // Raise the root until it covers the new point; its children keep their levels, which
    // stay below the root's (the explicit-level form allows the gap).
    Node& root = nodes_[root_];
    while (d > Cover(root.level)) ++root.level;
    int x = root_;
    for (;;) {
      nodes_[x].max_dist = std::max(nodes_[x].max_dist, d);
      if (nodes_[x].level <= kMinLevel) break;
      // Descend into the nearest child that covers the point.
      int next = -1;
      double next_d = std::numeric_limits<double>::infinity();
      for (int c : nodes_[x].children) {
        const double dc = Distance(v, Point(c), d_);
        if (dc <= Cover(nodes_[c].level) && dc < next_d) {
          next = c;
          next_d = dc;
        }
      }
      if (next < 0) break;
      x = next;
      d = next_d;
    }
    nodes_[p].parent = x;
    nodes_[p].level = nodes_[x].level - 1;
    nodes_[x].children.push_back(p);
  }

  // Renumbers the nodes breadth first, so that every node's children, and their vectors, lie
  // next to each other in memory: a query then reads the vectors it needs in runs instead of
  // one cache miss each (on the PSB this alone makes queries ~2x faster). Amortized O(1) per
  // insert: done whenever the tree has doubled.
  void Compact() {
    std::vector<int> order;
    order.reserve(where_.size());
    if (root_ >= 0) order.push_back(root_);
    for (std::size_t i = 0; i < order.size(); ++i) {
      for (int c : nodes_[order[i]].children) order.push_back(c);
    }
    std::vector<int> renumber(nodes_.size(), -1);
    for (std::size_t i = 0; i < order.size(); ++i) renumber[order[i]] = static_cast<int>(i);
    std::vector<Node> nodes(order.size());
    std::vector<float> data(order.size() * static_cast<std::size_t>(d_));
    for (std::size_t i = 0; i < order.size(); ++i) {
      Node& n = nodes[i];
      n = std::move(nodes_[order[i]]);
      n.parent = n.parent < 0 ? -1 : renumber[n.parent];
      for (int& c : n.children) c = renumber[c];
      std::copy_n(Point(order[i]), d_, &data[i * static_cast<std::size_t>(d_)]);
      where_[n.label] = static_cast<int>(i);
    }
    nodes_ = std::move(nodes);
    data_ = std::move(data);
    free_.clear();
    root_ = order.empty() ? -1 : 0;
    compacted_at_ = where_.size();
  }

  // Branch and bound: computes the distance of every node that may lie within bound() of q,
  // calling visit(node, distance) on each; nodes are expanded nearest bound first, and a
  // subtree is skipped once its lower bound exceeds bound(), which only ever shrinks. Ties at
  // the bound are kept, so callers that sort by (distance, label) get exact answers.
  template <typename Visit, typename Bound>
  void Search(const float* q, Visit&& visit, Bound&& bound) const {
    if (root_ < 0) return;
    struct Entry {
      double lower;
      int node;
      bool operator>(const Entry& o) const { return lower > o.lower || (lower == o.lower && node > o.node); }
    };
    std::priority_queue<Entry, std::vector<Entry>, std::greater<>> heap;
    const double dr = QueryDistance(q, root_);
    visit(root_, dr);
    if (!nodes_[root_].children.empty()) heap.push({LowerBound(dr, nodes_[root_].max_dist), root_});
    while (!heap.empty()) {
      const Entry e = heap.top();
      heap.pop();
      if (e.lower > bound()) return;
      for (int c : nodes_[e.node].children) {
        const double dc = QueryDistance(q, c);
        visit(c, dc);
        if (!nodes_[c].children.empty()) {
          const double lower = LowerBound(dc, nodes_[c].max_dist);
          if (lower <= bound()) heap.push({lower, c});
        }
      }
    }
  }

  // Distances computed by queries (not inserts), for the benchmarks.
  double QueryDistance(const float* q, int n) const {
    evaluations_.fetch_add(1, std::memory_order_relaxed);
    return Distance(q, Point(n), d_);
  }

  int d_;
  int root_ = -1;
  mutable std::atomic<std::uint64_t> evaluations_{0};
  std::size_t compacted_at_ = 0;  // size at the last Compact()
  std::vector<Node> nodes_;
  std::vector<float> data_;
  std::vector<int> free_;
  std::unordered_map<Label, int, LabelHash> where_;
};

}  // namespace

std::unique_ptr<NearestIndex> NewCoverTree(int dimension) { return std::make_unique<CoverTree>(dimension); }

}  // namespace shapedb::index
