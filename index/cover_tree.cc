// A cover tree in the explicit-level form of Beygelzimer, Kakade and Langford (2006): every
// node is one descriptor at an integer level i; its children lie within 2^i of it (covering)
// and are inserted only where no existing child covers them (separation). Each node also
// keeps an upper bound on the distance to any of its descendants, and queries prune with
// that bound alone, so answers are exact whatever shape removals leave the tree in.
//
// Removal promotes one child into the removed node's place (most nodes are leaves, which
// simply go), so it costs O(#children) and never rebuilds a subtree.
#include <algorithm>
#include <cmath>
#include <limits>
#include <queue>
#include <unordered_map>
#include <unordered_set>

#include "index/nearest_index.h"

namespace shapedb::index {
namespace {

constexpr int kMinLevel = -64;  // identical descriptors stack as children here, not deeper

struct LabelHash {
  std::size_t operator()(const Label& l) const { return std::hash<std::uint64_t>()(l.mesh * 0x9E3779B97F4A7C15ull ^ l.point); }
};

class CoverTree final : public NearestIndex {
 public:
  explicit CoverTree(int d) : d_(d) {}

  int dimension() const override { return d_; }
  std::size_t size() const override { return where_.size(); }

  Status Insert(Label label, const float* v) override {
    if (where_.contains(label)) return Status::AlreadyExists("descriptor already indexed");
    if (!std::all_of(v, v + d_, [](float x) { return std::isfinite(x); })) {
      return Status::InvalidArgument("descriptor has a non-finite component");
    }
    const int n = NewNode(label, v);
    Place(n);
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
      // within 2 * 2^(level - 1) = 2^level of it, so covering still holds, and every former
      // descendant x of the node has d(c, x) <= d(c, node) + max_dist(node).
      replacement = node.children.front();
      Node& c = nodes_[replacement];
      c.level = node.level;
      c.parent = parent;
      c.max_dist = std::max(c.max_dist, node.max_dist + Distance(Point(replacement), Point(n), d_));
      for (std::size_t i = 1; i < node.children.size(); ++i) {
        const int sibling = node.children[i];
        nodes_[sibling].parent = replacement;
        c.children.push_back(sibling);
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
    std::vector<Neighbor> out;
    if (k == 0) return out;
    Walk(q, [&](const Neighbor& n) {
      out.push_back(n);
      return out.size() < k;
    });
    return out;
  }

  std::vector<Neighbor> Range(const float* q, double r) const override {
    std::vector<Neighbor> out;
    if (root_ < 0) return out;
    std::vector<std::pair<int, double>> stack{{root_, Distance(q, Point(root_), d_)}};
    while (!stack.empty()) {
      const auto [n, dn] = stack.back();
      stack.pop_back();
      if (dn <= r) out.push_back({dn, nodes_[n].label});
      for (int c : nodes_[n].children) {
        const double dc = Distance(q, Point(c), d_);
        if (LowerBound(dc, nodes_[c].max_dist) <= r) stack.emplace_back(c, dc);
      }
    }
    std::sort(out.begin(), out.end());
    return out;
  }

  std::vector<MeshNeighbor> NearestMeshes(const float* q, std::size_t r, std::uint64_t exclude,
                                          const MeshFilter& filter) const override {
    std::vector<MeshNeighbor> out;
    if (r == 0) return out;
    std::unordered_set<std::uint64_t> seen;
    Walk(q, [&](const Neighbor& n) {
      const std::uint64_t m = n.label.mesh;
      if (m == exclude || seen.contains(m)) return true;
      seen.insert(m);
      if (filter && !filter(m)) return true;
      out.push_back({n.distance, m, n.label.point});
      return out.size() < r;
    });
    return out;
  }

 private:
  struct Node {
    Label label;
    int level = 0;
    int parent = -1;
    double max_dist = 0;  // >= the distance to every descendant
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

  static double Cover(int level) { return std::ldexp(1.0, level); }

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

  // Emits descriptors in (distance, label) order until `emit` returns false.
  template <typename Emit>
  void Walk(const float* q, Emit&& emit) const {
    if (root_ < 0) return;
    // Entries: (key, kind, label, node). Nodes (kind 0) expand before points (kind 1) at an
    // equal key, so a point is emitted only when nothing unexpanded can hold a closer or
    // equally close, lower-labelled one.
    struct Entry {
      double key;
      int kind;
      Label label;
      int node;
      bool operator>(const Entry& o) const {
        if (key != o.key) return key > o.key;
        if (kind != o.kind) return kind > o.kind;
        return label > o.label;
      }
    };
    std::priority_queue<Entry, std::vector<Entry>, std::greater<>> heap;
    const double dr = Distance(q, Point(root_), d_);
    heap.push({dr, 1, nodes_[root_].label, root_});
    if (!nodes_[root_].children.empty()) heap.push({LowerBound(dr, nodes_[root_].max_dist), 0, {}, root_});
    while (!heap.empty()) {
      const Entry e = heap.top();
      heap.pop();
      if (e.kind == 1) {
        if (!emit(Neighbor{e.key, e.label})) return;
        continue;
      }
      for (int c : nodes_[e.node].children) {
        const double dc = Distance(q, Point(c), d_);
        heap.push({dc, 1, nodes_[c].label, c});
        if (!nodes_[c].children.empty()) heap.push({LowerBound(dc, nodes_[c].max_dist), 0, {}, c});
      }
    }
  }

  int d_;
  int root_ = -1;
  std::vector<Node> nodes_;
  std::vector<float> data_;
  std::vector<int> free_;
  std::unordered_map<Label, int, LabelHash> where_;
};

}  // namespace

std::unique_ptr<NearestIndex> NewCoverTree(int dimension) { return std::make_unique<CoverTree>(dimension); }

}  // namespace shapedb::index
