#include "index/approximate_lists.h"

#include <hnswlib/hnswlib.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <limits>
#include <unordered_set>

namespace shapedb::index {
namespace {

class HnswMeshLists final : public ApproximateMeshListsIndex {
 public:
  HnswMeshLists(const std::vector<MeshRows>& meshes, int dimension, const ApproximateListOptions& options)
      : meshes_(meshes), d_(dimension), breadth_(static_cast<std::size_t>(options.search_breadth)),
        stride_(static_cast<std::size_t>(std::max(1, options.search_stride))),
        space_(static_cast<std::size_t>(dimension)) {
    const auto d = static_cast<std::size_t>(dimension);
    first_.push_back(0);
    for (const MeshRows& m : meshes) first_.push_back(first_.back() + m.rows->size() / d);
    const std::size_t n = first_.back();
    mesh_of_row_.resize(n);
    for (std::size_t m = 0; m < meshes.size(); ++m)
      std::fill(mesh_of_row_.begin() + static_cast<std::ptrdiff_t>(first_[m]),
                mesh_of_row_.begin() + static_cast<std::ptrdiff_t>(first_[m + 1]), static_cast<std::uint32_t>(m));
    graph_ = std::make_unique<hnswlib::HierarchicalNSW<float>>(
        &space_, std::max<std::size_t>(n, 1), static_cast<std::size_t>(std::max(2, options.graph_degree)),
        static_cast<std::size_t>(std::max(1, options.construction_breadth)), options.seed);
    graph_->setEf(std::max<std::size_t>(breadth_, 1));
    // The first descriptor alone, so that the concurrent insertions below have an entry point
    // (hnswlib links the others to whatever is already in the graph).
    if (n > 0) graph_->addPoint(RowData(0), 0);
    tbb::parallel_for(std::size_t{1}, std::max<std::size_t>(n, 1), [&](std::size_t row) {
      graph_->addPoint(RowData(row), row);
    });
  }

  std::vector<std::size_t> CandidatesOf(std::size_t mesh) const override {
    const std::size_t n = first_.back();
    const std::size_t k = std::min(n, breadth_);
    std::vector<char> seen(meshes_.size(), 0);
    seen[mesh] = 1;
    std::vector<std::size_t> out;
    for (std::size_t row = first_[mesh]; row < first_[mesh + 1]; row += stride_) {
      auto heap = graph_->searchKnn(RowData(row), k);
      for (; !heap.empty(); heap.pop()) {
        const std::uint32_t m = mesh_of_row_[heap.top().second];
        if (!seen[m]) seen[m] = 1, out.push_back(m);
      }
    }
    std::sort(out.begin(), out.end());
    return out;
  }

  std::vector<std::vector<MeshNeighbor>> ListsOf(std::size_t mesh, std::size_t limit) const override {
    std::vector<std::size_t> candidates = CandidatesOf(mesh);
    if (candidates.size() < std::min(limit, meshes_.size() - 1)) {
      candidates.clear();
      for (std::size_t m = 0; m < meshes_.size(); ++m)
        if (m != mesh) candidates.push_back(m);
    }
    std::vector<MeshRows> targets;
    targets.reserve(candidates.size());
    for (const std::size_t m : candidates) targets.push_back(meshes_[m]);
    return ExactMeshListsOf(*meshes_[mesh].rows, meshes_[mesh].mesh, targets, d_, limit);
  }

  void set_search(int breadth, int stride) override {
    breadth_ = static_cast<std::size_t>(std::max(1, breadth));
    stride_ = static_cast<std::size_t>(std::max(1, stride));
    graph_->setEf(breadth_);
  }

  std::size_t MemoryUse() const override {
    const std::size_t n = first_.back();
    // Level 0 holds every element's links and its copy of the vector; the upper levels about
    // 1/M of the elements' links each (hnswlib's level generator), counted as one more level.
    return n * (graph_->size_data_per_element_ + graph_->size_links_per_element_ + sizeof(void*) + sizeof(std::uint32_t)) +
           first_.size() * sizeof(std::size_t);
  }

  // The first row of meshes[mesh] among all rows (mesh by mesh, point by point).
  std::size_t FirstRow(std::size_t mesh) const { return first_[mesh]; }

  const float* RowData(std::size_t row) const {
    const std::uint32_t m = mesh_of_row_[row];
    return meshes_[m].rows->data() + (row - first_[m]) * static_cast<std::size_t>(d_);
  }

 private:
  const std::vector<MeshRows>& meshes_;
  int d_;
  std::size_t breadth_;
  std::size_t stride_;
  hnswlib::L2Space space_;                // must outlive graph_
  std::vector<std::size_t> first_;        // per mesh, its first row; then the number of rows
  std::vector<std::uint32_t> mesh_of_row_;
  std::unique_ptr<hnswlib::HierarchicalNSW<float>> graph_;
};

}  // namespace

std::unique_ptr<ApproximateMeshListsIndex> ApproximateMeshListsIndex::Build(const std::vector<MeshRows>& meshes,
                                                                            int dimension,
                                                                            const ApproximateListOptions& options) {
  return std::make_unique<HnswMeshLists>(meshes, dimension, options);
}

void ApproximateMeshListsInto(const std::vector<MeshRows>& meshes, int dimension, std::size_t limit,
                              const ApproximateListOptions& options,
                              const std::function<void(std::size_t row, const std::vector<MeshNeighbor>& list)>& emit) {
  if (options.search_breadth <= 0) {
    ExactMeshListsInto(meshes, dimension, limit, emit);
    return;
  }
  const HnswMeshLists lists(meshes, dimension, options);
  tbb::parallel_for(std::size_t{0}, meshes.size(), [&](std::size_t m) {
    const std::vector<std::vector<MeshNeighbor>> of_mesh = lists.ListsOf(m, limit);
    for (std::size_t p = 0; p < of_mesh.size(); ++p) emit(lists.FirstRow(m) + p, of_mesh[p]);
  });
}

double ListRecall(const std::vector<MeshNeighbor>& exact, const std::vector<MeshNeighbor>& found, std::size_t r) {
  const std::size_t want = std::min(r, exact.size());
  if (want == 0) return 1.0;
  std::unordered_set<std::uint64_t> got;
  for (std::size_t i = 0; i < std::min(r, found.size()); ++i) got.insert(found[i].mesh);
  std::size_t hit = 0;
  for (std::size_t i = 0; i < want; ++i) hit += got.count(exact[i].mesh);
  return static_cast<double>(hit) / static_cast<double>(want);
}

}  // namespace shapedb::index
