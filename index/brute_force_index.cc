// The brute-force twin of the cover tree: the oracle its tests compare against, and the
// baseline of its benchmark.
#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <map>
#include <unordered_map>

#include "index/nearest_index.h"

namespace shapedb::index {

double Distance(const float* a, const float* b, int d) {
  double s = 0;
  for (int i = 0; i < d; ++i) {
    const double t = static_cast<double>(a[i]) - static_cast<double>(b[i]);
    s += t * t;
  }
  return std::sqrt(s);
}

namespace {

class BruteForceIndex final : public NearestIndex {
 public:
  explicit BruteForceIndex(int d) : d_(d) {}

  int dimension() const override { return d_; }
  std::size_t size() const override { return labels_.size(); }
  std::uint64_t distance_evaluations() const override { return evaluations_.load(std::memory_order_relaxed); }

  Status Insert(Label label, const float* v) override {
    if (where_.contains(label)) return Status::AlreadyExists("descriptor already indexed");
    if (!std::all_of(v, v + d_, [](float x) { return std::isfinite(x); })) {
      return Status::InvalidArgument("descriptor has a non-finite component");
    }
    where_[label] = labels_.size();
    labels_.push_back(label);
    weights_.push_back(-std::numeric_limits<double>::infinity());
    data_.insert(data_.end(), v, v + d_);
    return Status::OK();
  }

  Status Remove(Label label) override {
    const auto it = where_.find(label);
    if (it == where_.end()) return Status::NotFound("descriptor not indexed");
    const std::size_t i = it->second, last = labels_.size() - 1;
    where_.erase(it);
    if (i != last) {
      labels_[i] = labels_[last];
      weights_[i] = weights_[last];
      std::copy_n(data_.begin() + static_cast<std::ptrdiff_t>(last * d_), d_,
                  data_.begin() + static_cast<std::ptrdiff_t>(i * d_));
      where_[labels_[i]] = i;
    }
    labels_.pop_back();
    weights_.pop_back();
    data_.resize(labels_.size() * static_cast<std::size_t>(d_));
    return Status::OK();
  }

  std::vector<Neighbor> KNearest(const float* q, std::size_t k) const override {
    std::vector<Neighbor> all = All(q);
    k = std::min(k, all.size());
    std::partial_sort(all.begin(), all.begin() + static_cast<std::ptrdiff_t>(k), all.end());
    all.resize(k);
    return all;
  }

  std::vector<Neighbor> Range(const float* q, double r) const override {
    std::vector<Neighbor> all = All(q);
    std::erase_if(all, [r](const Neighbor& n) { return n.distance > r; });
    std::sort(all.begin(), all.end());
    return all;
  }

  Status SetWeight(Label label, double weight) override {
    const auto it = where_.find(label);
    if (it == where_.end()) return Status::NotFound("descriptor not indexed");
    weights_[it->second] = weight;
    return Status::OK();
  }

  std::vector<Neighbor> ReverseRange(const float* q) const override {
    std::vector<Neighbor> all = All(q), out;
    for (std::size_t i = 0; i < all.size(); ++i) {
      if (all[i].distance <= weights_[i]) out.push_back(all[i]);
    }
    std::sort(out.begin(), out.end());
    return out;
  }

  std::vector<MeshNeighbor> NearestMeshes(const float* q, std::size_t r, std::uint64_t exclude,
                                          const MeshFilter& filter) const override {
    // Each mesh at its nearest descriptor, the lower point on a tie.
    std::unordered_map<std::uint64_t, MeshNeighbor> best;
    evaluations_.fetch_add(labels_.size(), std::memory_order_relaxed);
    for (std::size_t i = 0; i < labels_.size(); ++i) {
      const Label& l = labels_[i];
      if (l.mesh == exclude || (filter && !filter(l.mesh))) continue;
      const MeshNeighbor n{Distance(q, &data_[i * static_cast<std::size_t>(d_)], d_), l.mesh, l.point};
      auto [it, inserted] = best.emplace(l.mesh, n);
      if (!inserted && n < it->second) it->second = n;
    }
    std::vector<MeshNeighbor> out;
    out.reserve(best.size());
    for (const auto& [mesh, n] : best) out.push_back(n);
    r = std::min(r, out.size());
    std::partial_sort(out.begin(), out.begin() + static_cast<std::ptrdiff_t>(r), out.end());
    out.resize(r);
    return out;
  }

  std::size_t MemoryUse() const override {
    // A map node holds the pair and three pointers and a colour.
    return labels_.capacity() * sizeof(Label) + weights_.capacity() * sizeof(double) +
           data_.capacity() * sizeof(float) + where_.size() * (sizeof(std::pair<const Label, std::size_t>) + 32);
  }

 private:
  std::vector<Neighbor> All(const float* q) const {
    evaluations_.fetch_add(labels_.size(), std::memory_order_relaxed);
    std::vector<Neighbor> all(labels_.size());
    for (std::size_t i = 0; i < labels_.size(); ++i) {
      all[i] = {Distance(q, &data_[i * static_cast<std::size_t>(d_)], d_), labels_[i]};
    }
    return all;
  }

  int d_;
  mutable std::atomic<std::uint64_t> evaluations_{0};
  std::vector<Label> labels_;
  std::vector<double> weights_;
  std::vector<float> data_;
  std::map<Label, std::size_t> where_;
};

}  // namespace

std::unique_ptr<NearestIndex> NewBruteForceIndex(int dimension) { return std::make_unique<BruteForceIndex>(dimension); }

}  // namespace shapedb::index
