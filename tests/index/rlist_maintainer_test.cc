// The maintained R-lists and scores equal a from-scratch computation after every step of
// random insert and remove sequences (exact, ties included), for several R and spare sizes.
#include <gtest/gtest.h>

#include "engine/common/random.h"
#include "index/rlist_maintainer.h"
#include "tests/test_util.h"

namespace shapedb::index {
namespace {

struct MeshData {
  int class_id;
  std::vector<float> descriptors;
};

// Meshes of a few classes: each class has a centre, each mesh a jittered copy of it, and some
// coordinates are rounded so that equal distances occur.
std::vector<MeshData> MakeMeshes(std::uint64_t seed, int meshes, int rows, int d, int classes) {
  engine::Rng rng(seed);
  std::vector<std::vector<double>> centres(static_cast<std::size_t>(classes), std::vector<double>(static_cast<std::size_t>(d)));
  for (auto& c : centres) {
    for (double& x : c) x = rng.Normal() * 3;
  }
  std::vector<MeshData> out;
  for (int m = 0; m < meshes; ++m) {
    MeshData md;
    md.class_id = static_cast<int>(rng.UniformInt(0, classes - 1));
    for (int p = 0; p < rows; ++p) {
      for (int i = 0; i < d; ++i) {
        const double x = centres[static_cast<std::size_t>(md.class_id)][static_cast<std::size_t>(i)] + rng.Normal() * 1.5;
        md.descriptors.push_back(static_cast<float>(rng.Uniform() < 0.25 ? std::round(x) : x));
      }
    }
    out.push_back(std::move(md));
  }
  return out;
}

void ExpectEqualsFromScratch(const RListMaintainer& m, const std::string& where) {
  const RListMaintainer::Snapshot got = m.Export(), want = m.FromScratch();
  ASSERT_EQ(got.lists.size(), want.lists.size()) << where;
  for (const auto& [label, list] : want.lists) {
    ASSERT_TRUE(got.lists.contains(label)) << where;
    ASSERT_EQ(got.lists.at(label), list) << where << ": R-list of mesh " << label.mesh << " point " << label.point;
    ASSERT_EQ(got.scores.at(label), want.scores.at(label)) << where << ": score of mesh " << label.mesh << " point " << label.point;
  }
}

struct Case {
  int r, spare;
};

class RListMaintainerTest : public ::testing::TestWithParam<Case> {};

TEST_P(RListMaintainerTest, EqualsFromScratchAfterEveryInsertAndRemove) {
  const Case c = GetParam();
  const int d = 6;
  const std::vector<MeshData> meshes = MakeMeshes(static_cast<std::uint64_t>(c.r * 7 + c.spare), 40, 6, d, 4);
  RListOptions o;
  o.r = c.r;
  o.spare = c.spare;
  RListMaintainer m(d, o);
  engine::Rng rng(99);
  std::vector<std::uint64_t> in, out;
  for (std::size_t i = 0; i < meshes.size(); ++i) out.push_back(i + 1);
  for (int step = 0; step < 90; ++step) {
    const bool insert = !out.empty() && (in.size() < 3 || rng.Uniform() < 0.6);
    RListChanges changes;
    if (insert) {
      const auto k = static_cast<std::size_t>(rng.UniformInt(0, static_cast<std::int64_t>(out.size()) - 1));
      const std::uint64_t id = out[k];
      out.erase(out.begin() + static_cast<std::ptrdiff_t>(k));
      const RListMaintainer::Snapshot before = m.Export();
      ASSERT_OK(m.Insert(id, meshes[id - 1].class_id, meshes[id - 1].descriptors, &changes));
      in.push_back(id);
      // `prefixes` names exactly the R-lists that changed.
      const RListMaintainer::Snapshot after = m.Export();
      for (const auto& [label, list] : after.lists) {
        const bool changed = !before.lists.contains(label) || before.lists.at(label) != list;
        ASSERT_EQ(changed, changes.prefixes.contains(label)) << "step " << step;
      }
    } else {
      const auto k = static_cast<std::size_t>(rng.UniformInt(0, static_cast<std::int64_t>(in.size()) - 1));
      const std::uint64_t id = in[k];
      in.erase(in.begin() + static_cast<std::ptrdiff_t>(k));
      ASSERT_OK(m.Remove(id, &changes));
      out.push_back(id);
    }
    ASSERT_NO_FATAL_FAILURE(ExpectEqualsFromScratch(m, "step " + std::to_string(step) + (insert ? " (insert)" : " (remove)")));
  }
  EXPECT_EQ(m.mesh_count(), in.size());
}

INSTANTIATE_TEST_SUITE_P(Sizes, RListMaintainerTest,
                         ::testing::Values(Case{1, 0}, Case{4, 0}, Case{4, 2}, Case{8, -1}, Case{16, 8}, Case{64, 0}),
                         [](const ::testing::TestParamInfo<Case>& p) {
                           return "R" + std::to_string(p.param.r) + "S" +
                                  std::to_string(p.param.spare < 0 ? 99 : p.param.spare);
                         });

TEST(RListMaintainer, RefusesBadInput) {
  RListMaintainer m(3, {});
  EXPECT_TRUE(m.Insert(1, -1, {1, 2, 3}, nullptr).IsInvalidArgument());
  EXPECT_TRUE(m.Insert(1, 0, {1, 2}, nullptr).IsInvalidArgument());
  EXPECT_TRUE(m.Insert(1, 0, {1, 2, std::nanf("")}, nullptr).IsInvalidArgument());
  ASSERT_OK(m.Insert(1, 0, {1, 2, 3}, nullptr));
  EXPECT_TRUE(m.Insert(1, 0, {1, 2, 3}, nullptr).IsAlreadyExists());
  EXPECT_TRUE(m.Remove(2, nullptr).IsNotFound());
  EXPECT_EQ(m.mesh_count(), 1u);
}

}  // namespace
}  // namespace shapedb::index
