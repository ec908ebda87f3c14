// Exact nearest-neighbour indexes over one scale's compressed descriptors. Every index has the
// same interface and computes distances with the same function, so a fast index and its
// brute-force twin return identical answers, ties included.
#pragma once

#include <compare>
#include <cstdint>
#include <functional>
#include <memory>
#include <vector>

#include "shapedb/status.h"

namespace shapedb::index {

// One indexed descriptor: the mesh it belongs to and the index of its sample point.
struct Label {
  std::uint64_t mesh = 0;
  std::uint32_t point = 0;
  auto operator<=>(const Label&) const = default;
};

// A descriptor found by a query; ordered by (distance, label), which is how every result
// list is sorted.
struct Neighbor {
  double distance = 0;
  Label label;
  auto operator<=>(const Neighbor&) const = default;
};

// A mesh found by a query, at the distance of its nearest descriptor, with that descriptor's
// point; ordered by (distance, mesh).
struct MeshNeighbor {
  double distance = 0;
  std::uint64_t mesh = 0;
  std::uint32_t point = 0;
  auto operator<=>(const MeshNeighbor&) const = default;
};

// Euclidean distance between two d-vectors, accumulated in double in index order; the one
// distance function of every index.
[[nodiscard]] double Distance(const float* a, const float* b, int d);

// Which meshes a mesh query may return (for example only classified ones); null: all.
using MeshFilter = std::function<bool(std::uint64_t mesh)>;

class NearestIndex {
 public:
  virtual ~NearestIndex() = default;

  // Length of every indexed vector.
  [[nodiscard]] virtual int dimension() const = 0;
  // Number of indexed descriptors.
  [[nodiscard]] virtual std::size_t size() const = 0;
  // Sets a descriptor's weight, its reach for ReverseRange (initially -infinity: reaches
  // nothing); fails with NotFound if the label is not indexed.
  [[nodiscard]] virtual Status SetWeight(Label label, double weight) = 0;
  // Every descriptor x with distance(q, x) <= weight(x), sorted: the descriptors that q falls
  // within the reach of (with weights = R-list thresholds, the lists a new descriptor enters).
  [[nodiscard]] virtual std::vector<Neighbor> ReverseRange(const float* q) const = 0;
  // Reorganizes memory for faster queries (after a bulk load); answers do not change.
  virtual void Optimize() {}
  // Distances computed by queries so far (a measure of an index's work).
  [[nodiscard]] virtual std::uint64_t distance_evaluations() const = 0;
  // Bytes the index holds (its nodes, its copy of the vectors, its lookup tables), estimated
  // from the capacities of its containers.
  [[nodiscard]] virtual std::size_t MemoryUse() const = 0;
  // Adds a descriptor of `dimension()` floats; fails with AlreadyExists if the label is indexed.
  [[nodiscard]] virtual Status Insert(Label label, const float* v) = 0;
  // Removes a descriptor; fails with NotFound if the label is not indexed.
  [[nodiscard]] virtual Status Remove(Label label) = 0;
  // The min(k, size()) nearest descriptors to q, sorted.
  [[nodiscard]] virtual std::vector<Neighbor> KNearest(const float* q, std::size_t k) const = 0;
  // Every descriptor at distance <= r from q, sorted.
  [[nodiscard]] virtual std::vector<Neighbor> Range(const float* q, double r) const = 0;
  // The r nearest meshes to q other than `exclude` and accepted by `filter`, each at the
  // distance of its nearest descriptor, sorted (fewer when fewer meshes qualify). This is a
  // descriptor's retrieval list truncated to r meshes.
  [[nodiscard]] virtual std::vector<MeshNeighbor> NearestMeshes(const float* q, std::size_t r, std::uint64_t exclude,
                                                                const MeshFilter& filter) const = 0;
};

// A cover tree (Beygelzimer, Kakade and Langford 2006): O(log n) insert and remove, exact
// queries by best-first search with per-node bounds.
[[nodiscard]] std::unique_ptr<NearestIndex> NewCoverTree(int dimension);
// The brute-force twin: every query scans every descriptor.
[[nodiscard]] std::unique_ptr<NearestIndex> NewBruteForceIndex(int dimension);

}  // namespace shapedb::index
