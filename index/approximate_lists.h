// Approximate retrieval lists (issue 37; dissertation ch. 6: distinction needs only a short
// list, so an index that finds a descriptor's R nearest meshes without measuring the whole
// database approximates it at little cost). An HNSW graph (hnswlib, Malkov and Yashunin 2018)
// over every descriptor of one scale proposes candidates, mesh by mesh: each of a mesh's
// descriptors asks the graph for its `search_breadth` nearest descriptors, and the meshes they
// belong to, over all of the mesh's descriptors, are its candidates (a mesh's sample points are
// alike, so their neighbours overlap and the union is far wider than one point's). The lists of
// the mesh's descriptors are then computed exactly against the candidates (ExactMeshListsOf's
// blocked matrix products and exact distances), so the distances of a list are exactly those an
// exact list holds for the same meshes and only membership is approximate: a true neighbour
// that no descriptor of the mesh was proposed is absent, and the meshes after it move up.
//
// search_breadth = 0 makes the index exact: every list is computed by ExactMeshListsInto's
// matrix products over every mesh (no graph is built), which is the oracle the approximate
// lists are tested against and what a database below its approximation size uses.
//
// Cost: a graph of n descriptors costs about n log n distance evaluations to build and about
// search_breadth log n per descriptor to search; a mesh's exact lists cost P x (candidates x
// P) x d for P descriptors per mesh. The graph's construction runs on every core, so the graph
// (and therefore which meshes a list misses) depends on thread scheduling: approximate lists
// are reproducible in their distances, not in their membership.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <vector>

#include "index/exact_lists.h"
#include "index/nearest_index.h"

namespace shapedb::index {

struct ApproximateListOptions {
  // Links per descriptor in the graph (hnswlib's M). 16: on the PSB training half's FSD at
  // scale 1 (ef 64, every point) M 12, 16 and 24 recalled alike (0.567, 0.568, 0.568) with
  // graphs of 44, 49 and 60 MB, so M was not swept further (a bench run of 2026-12-25, before
  // the table of docs/benchmarks.md "Approximate lists", which sweeps ef and the stride).
  int graph_degree = 16;
  // Candidates kept while a descriptor is linked in (hnswlib's efConstruction).
  int construction_breadth = 200;
  // Descriptors each graph search returns (hnswlib's ef, with k = ef); the meshes among them,
  // over every searching descriptor of a mesh, are its lists' candidates. 0: exact (see above).
  // 1024 with search_stride 8: recall@128 0.951 on the PSB training half's FSD at 0.41x the
  // exact lists' seconds per list, 0.981 on three times as many meshes (docs/benchmarks.md,
  // "Approximate lists").
  int search_breadth = 1024;
  // Every search_stride-th descriptor of a mesh searches the graph (1: each one). A mesh's
  // neighbouring sample points propose much the same meshes, so a wider search of fewer of
  // them finds more candidates for the same work.
  int search_stride = 8;
  // The graph's random level assignment.
  std::uint64_t seed = 100;
};

// The graph over every descriptor of a set of meshes, answering list queries.
class ApproximateMeshListsIndex {
 public:
  virtual ~ApproximateMeshListsIndex() = default;
  // Indexes every row of every mesh (`meshes` must outlive the index: rows are not copied
  // twice, the graph keeps its own copy and the exact measure reads `meshes`).
  [[nodiscard]] static std::unique_ptr<ApproximateMeshListsIndex> Build(const std::vector<MeshRows>& meshes,
                                                                        int dimension,
                                                                        const ApproximateListOptions& options);
  // The lists of every descriptor of meshes[mesh] (point by point): each one's min(limit,
  // candidates) nearest candidate meshes, each at the exact distance of its nearest
  // descriptor, sorted by (distance, mesh). Where the graph proposes fewer than
  // min(limit, #meshes - 1) meshes, every mesh is a candidate (the lists are exact). Safe to
  // call from several threads at once.
  [[nodiscard]] virtual std::vector<std::vector<MeshNeighbor>> ListsOf(std::size_t mesh, std::size_t limit) const = 0;
  // The candidate meshes (indexes into `meshes`, ascending, never `mesh`) of meshes[mesh].
  [[nodiscard]] virtual std::vector<std::size_t> CandidatesOf(std::size_t mesh) const = 0;
  // Changes options.search_breadth (> 0) and search_stride (>= 1) for the queries after it (not
  // concurrently with them).
  virtual void set_search(int breadth, int stride) = 0;
  // Bytes the graph holds (its copy of the descriptors and its links).
  [[nodiscard]] virtual std::size_t MemoryUse() const = 0;
};

// Every row's list, as ExactMeshListsInto gives it (the same order of rows, the same emit
// contract: from worker threads, each row once), its membership from the graph when
// options.search_breadth > 0 and exactly ExactMeshListsInto's lists when it is 0.
void ApproximateMeshListsInto(const std::vector<MeshRows>& meshes, int dimension, std::size_t limit,
                              const ApproximateListOptions& options,
                              const std::function<void(std::size_t row, const std::vector<MeshNeighbor>& list)>& emit);

// The recall of a list against the exact one of the same descriptor: the share of the exact
// list's first min(r, its length) meshes among `found`'s first r (1 when the exact list is
// empty). What check --deep and the benches report.
[[nodiscard]] double ListRecall(const std::vector<MeshNeighbor>& exact, const std::vector<MeshNeighbor>& found,
                                std::size_t r);

}  // namespace shapedb::index
