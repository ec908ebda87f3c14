// The maintained R-lists and scores equal a from-scratch computation after every step of
// random insert and remove sequences (exact, ties included), for several R and spare sizes.
#include <cmath>
#include <map>

#include <gtest/gtest.h>

#include "engine/common/random.h"
#include "engine/distinction/metrics.h"
#include "index/exact_lists.h"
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
  std::vector<std::vector<double>> centres(static_cast<std::size_t>(classes),
                                           std::vector<double>(static_cast<std::size_t>(d)));
  for (auto& c : centres) {
    for (double& x : c) x = rng.Normal() * 3;
  }
  std::vector<MeshData> out;
  for (int m = 0; m < meshes; ++m) {
    MeshData md;
    md.class_id = static_cast<int>(rng.UniformInt(0, classes - 1));
    for (int p = 0; p < rows; ++p) {
      for (int i = 0; i < d; ++i) {
        const double x =
            centres[static_cast<std::size_t>(md.class_id)][static_cast<std::size_t>(i)] + rng.Normal() * 1.5;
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
    const double got_score = got.scores.at(label), want_score = want.scores.at(label);
    if (std::isnan(want_score)) {
      ASSERT_TRUE(std::isnan(got_score)) << where << ": an unclassified mesh's descriptor has no score";
      continue;
    }
    ASSERT_EQ(got_score, want_score)
        << where << ": score of mesh " << label.mesh << " point " << label.point;
  }
}

// Every list with its spare entries, as a store keeps it.
std::map<Label, std::vector<MeshNeighbor>> FullLists(const RListMaintainer& m) {
  std::map<Label, std::vector<MeshNeighbor>> out;
  for (const auto& [label, unused] : m.Export().lists) out[label] = m.List(label);
  return out;
}

// The changes describe the step exactly: every list whose contents changed is in `lists`, and
// each one not `replaced` is what its splices, applied in order, make of its previous contents
// (what a store that writes edits instead of whole lists relies on).
void ExpectSplicesReproduce(const std::map<Label, std::vector<MeshNeighbor>>& before,
                            const std::map<Label, std::vector<MeshNeighbor>>& after, const RListChanges& changes,
                            const std::string& where) {
  for (const auto& [label, list] : after) {
    const bool changed = !before.contains(label) || before.at(label) != list;
    if (changed) {
      ASSERT_TRUE(changes.lists.contains(label)) << where << ": mesh " << label.mesh << " point " << label.point;
    }
  }
  for (const RListChanges::Splice& sp : changes.splices) ASSERT_TRUE(changes.lists.contains(sp.label)) << where;
  for (const Label& label : changes.lists) {
    if (!after.contains(label) || changes.replaced.contains(label)) continue;
    ASSERT_TRUE(before.contains(label)) << where << ": a new list must be replaced";
    std::vector<MeshNeighbor> list = before.at(label);
    int applied = 0;
    for (const RListChanges::Splice& sp : changes.splices) {
      if (sp.label != label) continue;
      ASSERT_LE(sp.position + sp.erase, list.size()) << where;
      list.erase(list.begin() + sp.position, list.begin() + sp.position + sp.erase);
      if (sp.inserted) list.insert(list.begin() + sp.position, *sp.inserted);
      ASSERT_LE(sp.length, list.size()) << where;
      list.resize(sp.length);
      ++applied;
    }
    EXPECT_GT(applied, 0) << where << ": mesh " << label.mesh << " point " << label.point;
    ASSERT_EQ(list, after.at(label)) << where << ": splices of mesh " << label.mesh << " point " << label.point;
  }
}

struct Case {
  int r, spare;
  bool scan = true;  // candidates by a full product (true) or the tree's reverse range (false)
  bool unclassified = false;  // every third mesh is in the lists unclassified (class -1)
  bool gains = false;         // scores kept as gains (RListOptions::score_gains)
};

class RListMaintainerTest : public ::testing::TestWithParam<Case> {};

TEST_P(RListMaintainerTest, EqualsFromScratchAfterEveryInsertAndRemove) {
  const Case c = GetParam();
  const int d = 6;
  std::vector<MeshData> meshes = MakeMeshes(static_cast<std::uint64_t>(c.r * 7 + c.spare), 40, 6, d, 4);
  if (c.unclassified) {
    for (std::size_t i = 0; i < meshes.size(); i += 3) meshes[i].class_id = -1;
  }
  RListOptions o;
  o.r = c.r;
  o.spare = c.spare;
  o.scan_candidates = c.scan;
  o.score_gains = c.gains;
  RListMaintainer m(d, o);
  engine::Rng rng(99);
  std::vector<std::uint64_t> in, out;
  for (std::size_t i = 0; i < meshes.size(); ++i) out.push_back(i + 1);
  for (int step = 0; step < 90; ++step) {
    const bool insert = !out.empty() && (in.size() < 3 || rng.Uniform() < 0.6);
    RListChanges changes;
    const std::map<Label, std::vector<MeshNeighbor>> full_before = FullLists(m);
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
      // Gains: the class's growth rescores nothing else.
      if (c.gains) {
        EXPECT_EQ(changes.scores, changes.prefixes) << "step " << step;
      }
    } else {
      const auto k = static_cast<std::size_t>(rng.UniformInt(0, static_cast<std::int64_t>(in.size()) - 1));
      const std::uint64_t id = in[k];
      in.erase(in.begin() + static_cast<std::ptrdiff_t>(k));
      ASSERT_OK(m.Remove(id, &changes));
      out.push_back(id);
    }
    ASSERT_NO_FATAL_FAILURE(ExpectSplicesReproduce(full_before, FullLists(m), changes, "step " + std::to_string(step)));
    ASSERT_NO_FATAL_FAILURE(
        ExpectEqualsFromScratch(m, "step " + std::to_string(step) + (insert ? " (insert)" : " (remove)")));
  }
  EXPECT_EQ(m.mesh_count(), in.size());
}

INSTANTIATE_TEST_SUITE_P(Sizes, RListMaintainerTest,
                         ::testing::Values(Case{1, 0}, Case{4, 0}, Case{4, 2}, Case{8, -1}, Case{16, 8}, Case{64, 0},
                                           Case{1, 0, false}, Case{4, 2, false}, Case{8, -1, false},
                                           Case{64, 0, false}, Case{4, 2, true, true}, Case{8, -1, false, true},
                                           Case{64, 0, true, true}, Case{4, 2, true, false, true},
                                           Case{8, -1, false, true, true}, Case{64, 0, true, true, true}),
                         [](const ::testing::TestParamInfo<Case>& p) {
                           return "R" + std::to_string(p.param.r) + "S" +
                                  std::to_string(p.param.spare < 0 ? 99 : p.param.spare) +
                                  (p.param.scan ? "Scan" : "Tree") + (p.param.unclassified ? "Unclassified" : "") +
                                  (p.param.gains ? "Gains" : "");
                         });

// Scores kept as gains read back, normalized, as the scores a maintainer keeping them
// normalized holds, bit for bit, after every write; and a write rescores only the lists it
// changed, where the normalized maintainer rescores the whole class it grows or shrinks.
TEST(RListMaintainer, GainsNormalizeToTheScoresAndRescoreOnlyChangedLists) {
  const int d = 5;
  std::vector<MeshData> meshes = MakeMeshes(2026, 60, 5, d, 3);  // three large classes
  for (std::size_t i = 0; i < meshes.size(); i += 7) meshes[i].class_id = -1;
  RListOptions o;
  o.r = 8;
  RListMaintainer plain(d, o);
  o.score_gains = true;
  RListMaintainer gains(d, o);
  EXPECT_TRUE(gains.options().score_gains);
  engine::Rng rng(7);
  std::vector<std::uint64_t> in, out;
  for (std::size_t i = 0; i < meshes.size(); ++i) out.push_back(i + 1);
  std::size_t rescored_plain = 0, rescored_gains = 0;
  std::map<Label, double> kept;
  for (int step = 0; step < 80; ++step) {
    const bool insert = !out.empty() && (in.size() < 3 || rng.Uniform() < 0.6);
    RListChanges a, b;
    if (insert) {
      const auto k = static_cast<std::size_t>(rng.UniformInt(0, static_cast<std::int64_t>(out.size()) - 1));
      const std::uint64_t id = out[k];
      out.erase(out.begin() + static_cast<std::ptrdiff_t>(k));
      ASSERT_OK(plain.Insert(id, meshes[id - 1].class_id, meshes[id - 1].descriptors, &a));
      ASSERT_OK(gains.Insert(id, meshes[id - 1].class_id, meshes[id - 1].descriptors, &b));
      in.push_back(id);
    } else {
      const auto k = static_cast<std::size_t>(rng.UniformInt(0, static_cast<std::int64_t>(in.size()) - 1));
      const std::uint64_t id = in[k];
      in.erase(in.begin() + static_cast<std::ptrdiff_t>(k));
      ASSERT_OK(plain.Remove(id, &a));
      ASSERT_OK(gains.Remove(id, &b));
      out.push_back(id);
    }
    EXPECT_EQ(a.prefixes, b.prefixes) << "step " << step;
    // Normalized, a classified write rescores its whole class (5 descriptors a mesh).
    if (const int cls = meshes[(insert ? in.back() : out.back()) - 1].class_id; cls >= 0) {
      EXPECT_GE(a.scores.size(), static_cast<std::size_t>(5 * plain.ClassSize(cls))) << "step " << step;
    }
    for (const Label& l : b.scores) EXPECT_TRUE(b.prefixes.contains(l)) << "step " << step;
    rescored_plain += a.scores.size();
    rescored_gains += b.scores.size();
    for (const auto& [label, score] : plain.Export().scores) {
      const double normalized = gains.NormalizedScore(label);
      if (std::isnan(score)) {
        EXPECT_TRUE(std::isnan(normalized));
        continue;
      }
      ASSERT_EQ(normalized, score) << "step " << step << " mesh " << label.mesh;
    }
    // A kept gain moves only where its list's first R entries did.
    const std::map<Label, double> now = gains.Export().scores;
    for (const auto& [label, score] : now) {
      const auto was = kept.find(label);
      if (was == kept.end() || b.prefixes.contains(label) || std::isnan(score)) continue;
      EXPECT_EQ(score, was->second) << "step " << step << " mesh " << label.mesh;
    }
    kept = now;
  }
  EXPECT_LT(rescored_gains, rescored_plain);
}

std::vector<RListMaintainer::BulkMesh> Bulk(const std::vector<MeshData>& meshes, std::size_t count) {
  std::vector<RListMaintainer::BulkMesh> out;
  for (std::size_t i = 0; i < count; ++i) out.push_back({i + 1, meshes[i].class_id, meshes[i].descriptors});
  return out;
}

// Lists as a database stores them, (mesh, point) per entry, in label order: the first R
// entries of each (Export) or, with spare, the whole maintained list.
std::vector<std::vector<RListMaintainer::StoredEntry>> Stored(const RListMaintainer& m, bool with_spare) {
  std::vector<std::vector<RListMaintainer::StoredEntry>> out;
  for (const auto& [label, list] : m.Export().lists) {
    out.emplace_back();
    for (const MeshNeighbor& e : with_spare ? m.List(label) : list) out.back().emplace_back(e.mesh, e.point);
  }
  return out;
}

TEST(ExactMeshLists, EqualsTheCoverTreeIncludingTies) {
  for (int d : {3, 51}) {
    const std::vector<MeshData> meshes = MakeMeshes(static_cast<std::uint64_t>(d), 30, 9, d, 3);
    std::vector<MeshRows> rows;
    auto tree = NewCoverTree(d);
    for (std::size_t i = 0; i < meshes.size(); ++i) {
      rows.push_back({i + 1, &meshes[i].descriptors});
      for (std::size_t p = 0; p < 9; ++p)
        ASSERT_OK(tree->Insert({i + 1, static_cast<std::uint32_t>(p)},
                               &meshes[i].descriptors[p * static_cast<std::size_t>(d)]));
    }
    for (std::size_t limit : {std::size_t{1}, std::size_t{7}, std::size_t{100}}) {
      const auto lists = ExactMeshLists(rows, d, limit);
      ASSERT_EQ(lists.size(), meshes.size() * 9);
      for (std::size_t i = 0; i < meshes.size(); ++i) {
        for (std::size_t p = 0; p < 9; ++p) {
          const auto want =
              tree->NearestMeshes(&meshes[i].descriptors[p * static_cast<std::size_t>(d)], limit, i + 1, nullptr);
          ASSERT_EQ(lists[i * 9 + p], want) << "d " << d << " limit " << limit << " mesh " << i + 1 << " point " << p;
        }
      }
    }
  }
}

// The fused product of an insert gives both directions exactly as ExactMeshListsOf does:
// every existing row's nearest new row, and every new row's list of existing meshes (ties,
// from the rounded coordinates, included); meshes of different sizes, an empty set of them.
TEST(ExactMeshLists, CrossListsEqualBothDirectionsOfExactMeshListsOf) {
  for (int d : {3, 51}) {
    std::vector<MeshData> meshes = MakeMeshes(static_cast<std::uint64_t>(d) + 5, 25, 9, d, 3);
    for (std::size_t i = 0; i < meshes.size(); i += 4)
      meshes[i].descriptors.resize(static_cast<std::size_t>(d) * (1 + i % 7));
    const std::vector<float>& fresh = meshes.back().descriptors;
    const std::uint64_t fresh_id = meshes.size();
    std::vector<MeshRows> existing;
    for (std::size_t i = 0; i + 1 < meshes.size(); ++i) existing.push_back({i + 1, &meshes[i].descriptors});
    const std::vector<MeshRows> target{{fresh_id, &fresh}};
    for (std::size_t limit : {std::size_t{1}, std::size_t{5}, std::size_t{100}}) {
      const CrossLists cross = ExactCrossLists(fresh, fresh_id, existing, d, limit);
      ASSERT_EQ(cross.own, ExactMeshListsOf(fresh, fresh_id, existing, d, limit)) << "d " << d << " limit " << limit;
      std::vector<float> all;
      for (const MeshRows& m : existing) all.insert(all.end(), m.rows->begin(), m.rows->end());
      const auto to_new = ExactMeshListsOf(all, 0, target, d, 1);
      ASSERT_EQ(cross.to_new.size(), to_new.size());
      for (std::size_t i = 0; i < to_new.size(); ++i)
        ASSERT_EQ(cross.to_new[i], to_new[i].front()) << "d " << d << " row " << i;
    }
    const CrossLists none = ExactCrossLists(fresh, fresh_id, {}, d, 10);
    EXPECT_TRUE(none.to_new.empty());
    ASSERT_EQ(none.own.size(), fresh.size() / static_cast<std::size_t>(d));
    EXPECT_TRUE(none.own.front().empty());
  }
}

// With cutoffs, every existing row within its cutoff (at it included, and an infinite one)
// gets exactly the same nearest new row as without; a row beyond it gets that or +inf, and
// most rows far beyond theirs get +inf. Cutoffs at the exact distances test the margin.
TEST(ExactMeshLists, CrossListsWithCutoffsAreExactWithinThem) {
  for (int d : {3, 51}) {
    const std::vector<MeshData> meshes = MakeMeshes(static_cast<std::uint64_t>(d) + 11, 20, 9, d, 3);
    const std::vector<float>& fresh = meshes.back().descriptors;
    const std::uint64_t fresh_id = meshes.size();
    std::vector<MeshRows> existing;
    for (std::size_t i = 0; i + 1 < meshes.size(); ++i) existing.push_back({i + 1, &meshes[i].descriptors});
    const CrossLists plain = ExactCrossLists(fresh, fresh_id, existing, d, 5);
    engine::Rng rng(static_cast<std::uint64_t>(d));
    std::vector<double> cutoffs;
    for (std::size_t i = 0; i < plain.to_new.size(); ++i) {
      const double exact = plain.to_new[i].distance;
      switch (i % 4) {
        case 0: cutoffs.push_back(exact); break;  // exactly at it
        case 1: cutoffs.push_back(std::numeric_limits<double>::infinity()); break;
        case 2: cutoffs.push_back(exact * rng.Uniform(1.0, 2.0)); break;   // above it
        default: cutoffs.push_back(exact * rng.Uniform(0.0, 0.5)); break;  // far below it
      }
    }
    const CrossLists cut = ExactCrossLists(fresh, fresh_id, existing, d, 5, &cutoffs);
    ASSERT_EQ(cut.own, plain.own);
    ASSERT_EQ(cut.to_new.size(), plain.to_new.size());
    std::size_t skipped = 0, beyond = 0;
    for (std::size_t i = 0; i < plain.to_new.size(); ++i) {
      if (plain.to_new[i].distance <= cutoffs[i]) {
        ASSERT_EQ(cut.to_new[i], plain.to_new[i]) << "d " << d << " row " << i;
        continue;
      }
      ++beyond;
      if (cut.to_new[i].distance == std::numeric_limits<double>::infinity()) {
        ++skipped;
      } else {
        ASSERT_EQ(cut.to_new[i], plain.to_new[i]) << "d " << d << " row " << i;
      }
    }
    EXPECT_GT(beyond, 0u);
    EXPECT_GT(skipped, beyond / 2) << "d " << d;
  }
}

TEST(RListMaintainer, BulkBuildAndStoredLoadEqualFromScratchAndStayExact) {
  const int d = 5;
  const std::vector<MeshData> meshes = MakeMeshes(17, 36, 7, d, 4);
  RListOptions o;
  o.r = 6;
  RListMaintainer built(d, o);
  ASSERT_OK(built.BuildAll(Bulk(meshes, 30)));
  ASSERT_NO_FATAL_FAILURE(ExpectEqualsFromScratch(built, "after BuildAll"));

  // Stored as their first R entries.
  const RListMaintainer::Snapshot stored = built.Export();
  RListMaintainer loaded(d, o);
  ASSERT_OK(loaded.LoadAll(Bulk(meshes, 30), Stored(built, false)));
  const RListMaintainer::Snapshot again = loaded.Export();
  EXPECT_EQ(again.lists, stored.lists);
  EXPECT_EQ(again.scores, stored.scores);

  // Stored with their spare entries (what a database keeps), the lists load back the same.
  const std::vector<std::vector<RListMaintainer::StoredEntry>> full = Stored(built, true);
  for (const auto& list : full) ASSERT_GT(list.size(), static_cast<std::size_t>(o.r));  // BuildAll keeps R + R/2
  RListMaintainer with_spare(d, o);
  ASSERT_OK(with_spare.LoadAll(Bulk(meshes, 30), full));
  EXPECT_EQ(with_spare.Export().lists, stored.lists);

  // All stay exact under further inserts and removes.
  for (RListMaintainer* m : {&built, &loaded, &with_spare}) {
    for (std::uint64_t id = 31; id <= 36; ++id) {
      ASSERT_OK(m->Insert(id, meshes[id - 1].class_id, meshes[id - 1].descriptors, nullptr));
      ASSERT_NO_FATAL_FAILURE(ExpectEqualsFromScratch(*m, "insert " + std::to_string(id)));
    }
    for (std::uint64_t id : {3u, 31u, 8u, 9u, 10u}) {
      ASSERT_OK(m->Remove(id, nullptr));
      ASSERT_NO_FATAL_FAILURE(ExpectEqualsFromScratch(*m, "remove " + std::to_string(id)));
    }
  }
  EXPECT_EQ(built.Export().lists, loaded.Export().lists);
}

TEST(RListMaintainer, LoadRefusesMalformedStoredLists) {
  const int d = 3;
  const std::vector<MeshData> meshes = MakeMeshes(5, 6, 2, d, 2);
  RListOptions o;
  o.r = 2;
  RListMaintainer built(d, o);
  ASSERT_OK(built.BuildAll(Bulk(meshes, 6)));
  const std::vector<std::vector<RListMaintainer::StoredEntry>> good = Stored(built, false);
  const auto refuses = [&](std::vector<std::vector<RListMaintainer::StoredEntry>> lists) {
    RListMaintainer m(d, o);
    return m.LoadAll(Bulk(meshes, 6), lists).IsCorruption();
  };
  auto bad = good;
  bad[0][0].first = 99;  // unknown mesh
  EXPECT_TRUE(refuses(bad));
  bad = good;
  bad[0][0].first = 1;  // its own mesh
  EXPECT_TRUE(refuses(bad));
  bad = good;
  bad[0][0].second = 7;  // no such point
  EXPECT_TRUE(refuses(bad));
  bad = good;
  std::swap(bad[0][0], bad[0][1]);  // out of order
  EXPECT_TRUE(refuses(bad));
  bad = good;
  bad[0][1] = {bad[0][0].first, bad[0][0].second == 0 ? 1u : 0u};  // one mesh twice
  {
    RListMaintainer m(d, o);
    const Status twice = m.LoadAll(Bulk(meshes, 6), bad);
    EXPECT_TRUE(twice.IsCorruption());
    EXPECT_NE(twice.message().find("twice"), std::string::npos) << twice.ToString();
  }
  bad = good;
  bad[0].pop_back();  // too short
  EXPECT_TRUE(refuses(bad));
  bad = good;
  bad[0].insert(bad[0].end(), {{2, 0}, {3, 0}, {4, 0}, {5, 0}});  // longer than R + spare
  EXPECT_TRUE(refuses(bad));
  bad = good;
  bad.pop_back();  // a list missing
  EXPECT_TRUE(refuses(bad));
  EXPECT_FALSE(refuses(good));
}

// Classes of small ids are looked up in a flat array and of huge ones in the mesh map: the
// same meshes under huge ids (same order, so the same ties) get the same lists and scores as
// under small ids, through inserts and removes.
TEST(RListMaintainer, HugeMeshIdsScoreAsSmallOnes) {
  const int d = 5;
  const std::vector<MeshData> meshes = MakeMeshes(31, 16, 4, d, 3);
  RListOptions o;
  o.r = 6;
  RListMaintainer small(d, o), huge(d, o);
  const std::uint64_t offset = std::uint64_t{1} << 40;
  const auto expect_same = [&](const std::string& where) {
    const RListMaintainer::Snapshot a = small.Export(), b = huge.Export();
    ASSERT_EQ(a.scores.size(), b.scores.size()) << where;
    for (const auto& [label, score] : a.scores) {
      const Label big{label.mesh + offset, label.point};
      ASSERT_TRUE(b.scores.contains(big)) << where;
      EXPECT_EQ(b.scores.at(big), score) << where << ": mesh " << label.mesh << " point " << label.point;
      ASSERT_EQ(b.lists.at(big).size(), a.lists.at(label).size()) << where;
      for (std::size_t i = 0; i < a.lists.at(label).size(); ++i)
        EXPECT_EQ(b.lists.at(big)[i].mesh, a.lists.at(label)[i].mesh + offset);
    }
    ASSERT_NO_FATAL_FAILURE(ExpectEqualsFromScratch(huge, where));
  };
  for (std::size_t i = 0; i < meshes.size(); ++i) {
    ASSERT_OK(small.Insert(i + 1, meshes[i].class_id, meshes[i].descriptors, nullptr));
    ASSERT_OK(huge.Insert(i + 1 + offset, meshes[i].class_id, meshes[i].descriptors, nullptr));
  }
  ASSERT_NO_FATAL_FAILURE(expect_same("after inserts"));
  for (std::size_t i = 0; i < meshes.size(); i += 3) {
    ASSERT_OK(small.Remove(i + 1, nullptr));
    ASSERT_OK(huge.Remove(i + 1 + offset, nullptr));
  }
  ASSERT_NO_FATAL_FAILURE(expect_same("after removes"));
}

TEST(RListMaintainer, RefusesBadInput) {
  RListMaintainer m(3, {});
  EXPECT_TRUE(m.Insert(1, -2, {1, 2, 3}, nullptr).IsInvalidArgument());  // a class, or -1 for none
  EXPECT_TRUE(m.Insert(1, 0, {1, 2}, nullptr).IsInvalidArgument());
  EXPECT_TRUE(m.Insert(1, 0, {1, 2, std::nanf("")}, nullptr).IsInvalidArgument());
  ASSERT_OK(m.Insert(1, 0, {1, 2, 3}, nullptr));
  EXPECT_TRUE(m.Insert(1, 0, {1, 2, 3}, nullptr).IsAlreadyExists());
  EXPECT_TRUE(m.Remove(2, nullptr).IsNotFound());
  EXPECT_EQ(m.mesh_count(), 1u);
}

}  // namespace
}  // namespace shapedb::index
