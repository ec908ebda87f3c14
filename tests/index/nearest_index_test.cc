// The cover tree against its brute-force twin: identical answers (distances, labels, order,
// ties) for k-nearest, range and nearest-mesh queries, through random inserts and removes,
// on random clustered vectors with duplicates and on real descriptors of generated meshes.
#include <algorithm>
#include <set>

#include <gtest/gtest.h>

#include "engine/common/random.h"
#include "index/nearest_index.h"
#include "tests/test_util.h"

namespace shapedb::index {
namespace {

struct Data {
  int d = 0;
  std::vector<Label> labels;
  std::vector<std::vector<float>> vectors;
};

// Clusters of descriptors per mesh, a few exact duplicates, and some coordinates on a grid
// so that equal distances (ties) occur.
Data ClusteredData(std::uint64_t seed, int meshes, int per_mesh, int d) {
  engine::Rng rng(seed);
  Data data;
  data.d = d;
  for (int m = 0; m < meshes; ++m) {
    std::vector<float> centre(static_cast<std::size_t>(d));
    for (float& c : centre) c = static_cast<float>(rng.Normal() * 4);
    for (int p = 0; p < per_mesh; ++p) {
      std::vector<float> v(static_cast<std::size_t>(d));
      if (p > 0 && rng.Uniform() < 0.05) {
        v = data.vectors.back();  // a duplicate of the previous descriptor
      } else {
        for (int i = 0; i < d; ++i) {
          const double x = centre[static_cast<std::size_t>(i)] + rng.Normal();
          v[static_cast<std::size_t>(i)] = static_cast<float>(rng.Uniform() < 0.3 ? std::round(x) : x);
        }
      }
      data.labels.push_back({static_cast<std::uint64_t>(m + 1), static_cast<std::uint32_t>(p)});
      data.vectors.push_back(std::move(v));
    }
  }
  return data;
}

Data RealDescriptors() {
  Data data;
  DescriptorOptions o;
  o.points = 64;
  o.scales = {1.0};
  o.sd = o.fsd = false;
  const std::vector<std::string> classes = ProceduralClasses();
  for (int m = 0; m < 24; ++m) {
    const Mesh mesh =
        GenerateShape(classes[static_cast<std::size_t>(m) % classes.size()], static_cast<std::uint64_t>(m)).value();
    const ShapeDescription s = Describe(mesh, o).value();
    const DescriptorMatrix& h = s.hsd[0];
    data.d = static_cast<int>(h.cols());
    for (Eigen::Index p = 0; p < h.rows(); ++p) {
      std::vector<float> v(static_cast<std::size_t>(h.cols()));
      for (Eigen::Index i = 0; i < h.cols(); ++i) v[static_cast<std::size_t>(i)] = static_cast<float>(h(p, i));
      data.labels.push_back({static_cast<std::uint64_t>(m + 1), static_cast<std::uint32_t>(p)});
      data.vectors.push_back(std::move(v));
    }
  }
  return data;
}

void ExpectSameAnswers(const NearestIndex& tree, const NearestIndex& brute, const Data& data, engine::Rng& rng,
                       int queries) {
  ASSERT_EQ(tree.size(), brute.size());
  for (int t = 0; t < queries; ++t) {
    // Queries: stored descriptors (distance-0 ties) and perturbed ones.
    std::vector<float> q =
        data.vectors[static_cast<std::size_t>(rng.UniformInt(0, static_cast<std::int64_t>(data.vectors.size()) - 1))];
    if (t % 2) {
      for (float& x : q) x += static_cast<float>(rng.Normal() * 0.5);
    }
    const std::size_t k = static_cast<std::size_t>(rng.UniformInt(1, 40));
    EXPECT_EQ(tree.KNearest(q.data(), k), brute.KNearest(q.data(), k)) << "query " << t;
    const std::vector<Neighbor> near = brute.KNearest(q.data(), 25);
    if (!near.empty()) {
      const double r = near.back().distance;  // a radius that lands exactly on a distance
      EXPECT_EQ(tree.Range(q.data(), r), brute.Range(q.data(), r)) << "query " << t;
    }
    const std::uint64_t exclude = static_cast<std::uint64_t>(rng.UniformInt(0, 10));
    const std::size_t r = static_cast<std::size_t>(rng.UniformInt(1, 30));
    EXPECT_EQ(tree.NearestMeshes(q.data(), r, exclude, nullptr), brute.NearestMeshes(q.data(), r, exclude, nullptr));
    EXPECT_EQ(tree.ReverseRange(q.data()), brute.ReverseRange(q.data())) << "query " << t;
    const MeshFilter odd = [](std::uint64_t m) { return m % 2 == 1; };
    EXPECT_EQ(tree.NearestMeshes(q.data(), r, exclude, odd), brute.NearestMeshes(q.data(), r, exclude, odd));
  }
}

void RunModel(const Data& data, std::uint64_t seed) {
  engine::Rng rng(seed);
  auto tree = NewCoverTree(data.d);
  auto brute = NewBruteForceIndex(data.d);
  std::set<std::size_t> in, out;
  for (std::size_t i = 0; i < data.labels.size(); ++i) out.insert(i);
  // Random inserts and removes, checking along the way.
  for (int step = 0; step < 6; ++step) {
    const int inserts = static_cast<int>(out.size() * 2 / 3), removes = static_cast<int>(in.size() / 3);
    for (int i = 0; i < inserts && !out.empty(); ++i) {
      auto it = out.begin();
      std::advance(it, rng.UniformInt(0, static_cast<std::int64_t>(out.size()) - 1));
      ASSERT_OK(tree->Insert(data.labels[*it], data.vectors[*it].data()));
      ASSERT_OK(brute->Insert(data.labels[*it], data.vectors[*it].data()));
      in.insert(*it);
      out.erase(it);
    }
    for (int i = 0; i < removes && !in.empty(); ++i) {
      auto it = in.begin();
      std::advance(it, rng.UniformInt(0, static_cast<std::int64_t>(in.size()) - 1));
      ASSERT_OK(tree->Remove(data.labels[*it]));
      ASSERT_OK(brute->Remove(data.labels[*it]));
      out.insert(*it);
      in.erase(it);
    }
    // Weights (reaches) on a random half, raised and lowered.
    for (std::size_t i : in) {
      if (rng.Uniform() < 0.5) continue;
      const double w = rng.Uniform(0, 8) * (data.d > 10 ? 3 : 1);
      ASSERT_OK(tree->SetWeight(data.labels[i], w));
      ASSERT_OK(brute->SetWeight(data.labels[i], w));
    }
    ASSERT_NO_FATAL_FAILURE(ExpectSameAnswers(*tree, *brute, data, rng, 40));
    if (step == 2) tree->Optimize();  // renumbered nodes answer the same
  }
  // Empty it completely, then refill: the root goes too.
  for (std::size_t i : in) ASSERT_OK(tree->Remove(data.labels[i]));
  EXPECT_EQ(tree->size(), 0u);
  EXPECT_TRUE(tree->KNearest(data.vectors[0].data(), 3).empty());
  for (std::size_t i = 0; i < data.labels.size(); i += 3)
    ASSERT_OK(tree->Insert(data.labels[i], data.vectors[i].data()));
  auto brute2 = NewBruteForceIndex(data.d);
  for (std::size_t i = 0; i < data.labels.size(); i += 3)
    ASSERT_OK(brute2->Insert(data.labels[i], data.vectors[i].data()));
  ASSERT_NO_FATAL_FAILURE(ExpectSameAnswers(*tree, *brute2, data, rng, 40));
}

TEST(CoverTreeTest, EqualsBruteForceOnClusteredDataWithTies) { RunModel(ClusteredData(1, 40, 30, 8), 11); }
TEST(CoverTreeTest, EqualsBruteForceInHighDimensions) { RunModel(ClusteredData(2, 20, 40, 51), 12); }
TEST(CoverTreeTest, EqualsBruteForceOnRealDescriptors) { RunModel(RealDescriptors(), 13); }

TEST(CoverTreeTest, AllIdenticalPointsStillWork) {
  auto tree = NewCoverTree(3);
  auto brute = NewBruteForceIndex(3);
  const float v[3] = {1, 2, 3};
  for (std::uint32_t i = 0; i < 300; ++i) {
    ASSERT_OK(tree->Insert({i % 7, i}, v));
    ASSERT_OK(brute->Insert({i % 7, i}, v));
  }
  EXPECT_EQ(tree->KNearest(v, 50), brute->KNearest(v, 50));
  EXPECT_EQ(tree->NearestMeshes(v, 5, 3, nullptr), brute->NearestMeshes(v, 5, 3, nullptr));
  for (std::uint32_t i = 0; i < 300; i += 2) ASSERT_OK(tree->Remove({i % 7, i}));
  EXPECT_EQ(tree->size(), 150u);
}

TEST(CoverTreeTest, RefusesDuplicatesUnknownLabelsAndNonFiniteVectors) {
  for (auto make : {NewCoverTree, NewBruteForceIndex}) {
    auto index = make(2);
    const float a[2] = {0, 1}, bad[2] = {0, std::numeric_limits<float>::infinity()};
    ASSERT_OK(index->Insert({1, 0}, a));
    EXPECT_TRUE(index->Insert({1, 0}, a).IsAlreadyExists());
    EXPECT_TRUE(index->Remove({2, 0}).IsNotFound());
    EXPECT_TRUE(index->Insert({3, 0}, bad).IsInvalidArgument());
    EXPECT_EQ(index->size(), 1u);
  }
}

}  // namespace
}  // namespace shapedb::index
