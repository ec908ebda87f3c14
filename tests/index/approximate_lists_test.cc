// Approximate lists (index/approximate_lists.h) against their oracle, the exact lists: made
// exact they are the exact lists bit for bit; a graph search that reaches every descriptor
// gives the exact lists too; on clustered instances like sample points of shapes the default
// search's recall is above the deep check's documented bound (Options::min_list_recall), and
// every list's distances are exact for the meshes it names, whatever it misses.
#include "index/approximate_lists.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <map>

#include "engine/common/random.h"
#include "index/exact_lists.h"
#include "index/rlist_maintainer.h"
#include "shapedb/options.h"

namespace shapedb::index {
namespace {

// `meshes` meshes of `rows` descriptors each: a class centre, a mesh offset from it and a
// small spread per point, so that a mesh's own descriptors are near one another (as a shape's
// neighbouring sample points are) and its class's meshes near it.
std::vector<std::vector<float>> MakeRows(std::uint64_t seed, int meshes, int rows, int d, int classes) {
  engine::Rng rng(seed);
  std::vector<std::vector<double>> centres(static_cast<std::size_t>(classes), std::vector<double>(static_cast<std::size_t>(d)));
  for (auto& c : centres)
    for (double& x : c) x = rng.Normal() * 4;
  std::vector<std::vector<float>> out;
  for (int m = 0; m < meshes; ++m) {
    const auto& c = centres[static_cast<std::size_t>(rng.UniformInt(0, classes - 1))];
    std::vector<double> mesh(c);
    for (double& x : mesh) x += rng.Normal() * 1.5;
    std::vector<float> r;
    for (int p = 0; p < rows; ++p) {
      // Points drift along the mesh, so its far points are less alike than its near ones.
      for (int i = 0; i < d; ++i) r.push_back(static_cast<float>(mesh[static_cast<std::size_t>(i)] + rng.Normal()));
    }
    out.push_back(std::move(r));
  }
  return out;
}

std::vector<MeshRows> View(const std::vector<std::vector<float>>& rows) {
  std::vector<MeshRows> out;
  for (std::size_t m = 0; m < rows.size(); ++m) out.push_back({100 + 3 * m, &rows[m]});
  return out;
}

std::vector<std::vector<MeshNeighbor>> Lists(const std::vector<MeshRows>& meshes, int d, std::size_t limit,
                                             const ApproximateListOptions* options) {
  std::size_t total = 0;
  for (const MeshRows& m : meshes) total += m.rows->size() / static_cast<std::size_t>(d);
  std::vector<std::vector<MeshNeighbor>> out(total);
  const auto emit = [&](std::size_t row, const std::vector<MeshNeighbor>& list) { out[row] = list; };
  if (options == nullptr) {
    ExactMeshListsInto(meshes, d, limit, emit);
  } else {
    ApproximateMeshListsInto(meshes, d, limit, *options, emit);
  }
  return out;
}

TEST(ApproximateListsTest, MadeExactTheyAreTheExactLists) {
  const auto rows = MakeRows(1, 40, 12, 8, 5);
  const auto meshes = View(rows);
  ApproximateListOptions exact;
  exact.search_breadth = 0;
  EXPECT_EQ(Lists(meshes, 8, 10, &exact), Lists(meshes, 8, 10, nullptr));
}

TEST(ApproximateListsTest, AGraphSearchThatReachesEveryDescriptorGivesTheExactLists) {
  const auto rows = MakeRows(2, 30, 10, 6, 4);
  const auto meshes = View(rows);
  ApproximateListOptions everything;
  everything.search_breadth = 30 * 10;
  everything.search_stride = 1;
  EXPECT_EQ(Lists(meshes, 6, 8, &everything), Lists(meshes, 6, 8, nullptr));
}

TEST(ApproximateListsTest, TheDefaultSearchRecallsAboveTheDeepChecksBoundWithExactDistances) {
  constexpr int kMeshes = 400, kRows = 32, kD = 16;
  constexpr std::size_t kR = 32;
  for (std::uint64_t seed : {3, 4}) {
    const auto rows = MakeRows(seed, kMeshes, kRows, kD, 20);
    const auto meshes = View(rows);
    const ApproximateListOptions defaults;
    const auto got = Lists(meshes, kD, kR + kR / 2, &defaults);
    const auto want = Lists(meshes, kD, kR + kR / 2, nullptr);
    ASSERT_EQ(got.size(), want.size());
    double recall = 0;
    std::map<std::uint64_t, std::size_t> index_of;
    for (std::size_t m = 0; m < meshes.size(); ++m) index_of[meshes[m].mesh] = m;
    for (std::size_t row = 0; row < got.size(); ++row) {
      recall += ListRecall(want[row], got[row], kR);
      ASSERT_EQ(got[row].size(), want[row].size()) << "row " << row;
      const float* q = rows[row / kRows].data() + (row % kRows) * kD;
      for (std::size_t i = 0; i < got[row].size(); ++i) {
        const MeshNeighbor& e = got[row][i];
        if (i > 0) EXPECT_LT(got[row][i - 1], e) << "row " << row;
        EXPECT_NE(e.mesh, meshes[row / kRows].mesh);
        // The entry is its mesh's nearest descriptor, at the exact distance.
        const std::vector<MeshNeighbor> alone =
            ExactMeshListsOf(std::vector<float>(q, q + kD), 0, {meshes[index_of.at(e.mesh)]}, kD, 1)[0];
        ASSERT_EQ(alone.size(), 1u);
        EXPECT_EQ(alone[0], e) << "row " << row << " entry " << i;
      }
    }
    recall /= static_cast<double>(got.size());
    std::printf("seed %llu: recall@%zu %.4f\n", static_cast<unsigned long long>(seed), kR, recall);
    EXPECT_GE(recall, Options{}.min_list_recall) << "seed " << seed;
    EXPECT_LE(recall, 1.0);
  }
}

TEST(ApproximateListsTest, RecallCountsTheExactFirstRAmongTheFoundFirstR) {
  const std::vector<MeshNeighbor> exact = {{1, 10, 0}, {2, 11, 0}, {3, 12, 0}, {4, 13, 0}};
  EXPECT_EQ(ListRecall(exact, exact, 4), 1.0);
  EXPECT_EQ(ListRecall(exact, {{1, 10, 0}, {2, 12, 0}, {5, 14, 0}}, 3), 2.0 / 3.0);
  EXPECT_EQ(ListRecall(exact, {{1, 10, 0}, {2, 11, 0}, {3, 13, 0}}, 2), 1.0);  // 13 is past R
  EXPECT_EQ(ListRecall({}, {}, 4), 1.0);
}

// The maintainer built with approximate lists audits them against exact ones: on a sound
// build every entry is its mesh's nearest descriptor, and the recall is the lists' own.
TEST(ApproximateListsTest, AMaintainerBuiltApproximatelyAuditsItsLists) {
  const auto rows = MakeRows(5, 120, 16, 8, 8);
  RListOptions options;
  options.r = 8;
  options.approximate.search_breadth = 64;
  options.approximate.search_stride = 4;
  RListMaintainer m(8, options);
  std::vector<RListMaintainer::BulkMesh> bulk;
  for (std::size_t i = 0; i < rows.size(); ++i) bulk.push_back({100 + i, static_cast<int>(i % 8), rows[i]});
  ASSERT_TRUE(m.BuildAll(std::move(bulk)).ok());
  double recall = 0;
  int audited = 0;
  for (std::uint64_t id = 100; id < 100 + rows.size(); id += 7) {
    for (std::uint32_t p = 0; p < 16; p += 5) {
      const RListMaintainer::ListAudit a = m.AuditList({id, p});
      EXPECT_TRUE(a.nearest_points) << id << " " << p;
      recall += a.recall;
      ++audited;
    }
  }
  std::printf("maintainer audit recall %.4f\n", recall / audited);
  EXPECT_GE(recall / audited, Options{}.min_list_recall);
}

}  // namespace
}  // namespace shapedb::index
