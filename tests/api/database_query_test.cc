// Queries by priority-driven search through the Database: results, classification, errors,
// and snapshot isolation while a writer changes the database.
#include <algorithm>
#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <map>
#include <set>
#include <thread>

#include <gtest/gtest.h>

#include "tests/test_util.h"

namespace shapedb {
namespace {

const std::vector<std::string> kClasses = {"chair", "table", "airplane", "mug"};

class DatabaseQueryTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new testing::TempDir();
    auto db = Database::Open(dir_->File("db"), testing::FastOptions()).value();
    for (int i = 0; i < 16; ++i) {
      const std::string& cls = kClasses[static_cast<std::size_t>(i) % 4];
      ASSERT_TRUE(db->Insert(GenerateShape(cls, static_cast<std::uint64_t>(i)).value(),
                             {.name = "m" + std::to_string(i), .class_name = cls, .create_class = true})
                      .ok());
    }
    // Exact: the concurrency test watches distinction go stale under the writer.
    BuildOptions exact;
    exact.mode = BuildMode::kExact;
    ASSERT_TRUE(db->Build(exact).ok());
  }
  static void TearDownTestSuite() {
    delete dir_;
    dir_ = nullptr;
  }
  // A private copy of the built database.
  std::unique_ptr<Database> Copy(const std::string& name) {
    const std::string path = local_.File(name);
    std::filesystem::copy(dir_->File("db"), path, std::filesystem::copy_options::recursive);
    return Database::Open(path, testing::FastOptions()).value();
  }
  static testing::TempDir* dir_;
  testing::TempDir local_;
};
testing::TempDir* DatabaseQueryTest::dir_ = nullptr;

// The evaluation's matrix under `method` places the query's matches, in the query's order, at
// positions 1, 2, ... of the query's row (the whole top, not only the complete matches).
void ExpectMatrixRanksLikeQuery(Database& db, MeshId query, const std::string& method, const QueryResult& r) {
  std::vector<MeshId> ids;
  for (const MeshInfo& m : db.List().value()) ids.push_back(m.id);
  const std::vector<float> matrix = DistanceMatrix(db, ids, method).value();
  const std::size_t row = static_cast<std::size_t>(std::find(ids.begin(), ids.end(), query) - ids.begin());
  for (std::size_t i = 0; i < r.matches.size(); ++i) {
    const std::size_t col = static_cast<std::size_t>(std::find(ids.begin(), ids.end(), r.matches[i].id) - ids.begin());
    EXPECT_EQ(matrix[row * ids.size() + col], static_cast<float>(i + 1)) << method << " match " << i;
  }
}

// Consecutive matches of r in order of summed cost plus missing_cost per missing correspondence.
void ExpectOrderedByPricedCost(const QueryResult& r, double missing_cost) {
  for (std::size_t i = 1; i < r.matches.size(); ++i) {
    const QueryMatch& a = r.matches[i - 1];
    const QueryMatch& b = r.matches[i];
    EXPECT_LE(a.cost - missing_cost * a.matched, b.cost - missing_cost * b.matched + 1e-9) << "match " << i;
  }
}

// With missing_cost 0: correspondences matched first, then cost.
TEST_F(DatabaseQueryTest, QueryByIdRanksByCorrespondencesThenCostAsTheMatrixDoes) {
  auto db = Copy("a");
  QueryOptions o;
  o.top = 15;
  o.missing_cost = 0;
  o.pairs = true;
  const QueryResult r = db->QueryById(1, o).value();
  EXPECT_FALSE(r.stale);
  EXPECT_EQ(r.targets, 15u);
  ASSERT_EQ(r.matches.size(), 15u);
  for (std::size_t i = 0; i < r.matches.size(); ++i) {
    EXPECT_NE(r.matches[i].id, 1u);
    if (i > 0) {
      const QueryMatch& a = r.matches[i - 1];
      const QueryMatch& b = r.matches[i];
      EXPECT_TRUE(a.matched > b.matched || (a.matched == b.matched && a.cost <= b.cost));
    }
    // A complete scale holds k correspondences, a partial one fewer.
    EXPECT_GE(r.matches[i].matched, o.k * r.matches[i].complete_scales);
    EXPECT_LE(r.matches[i].matched,
              o.k * r.matches[i].complete_scales + (o.k - 1) * (3 - r.matches[i].complete_scales));  // 3 scales
  }
  // The leave-one-out matrix ranks the others exactly as the query does (the whole list: the
  // order beyond the complete matches is most of what the benchmark scores).
  ExpectMatrixRanksLikeQuery(*db, 1, "pds-miss0", r);
  // Pairs name real sample points of both meshes.
  const StoredDescriptors q = db->GetDescriptors(1).value();
  for (const MatchedPair& p : r.matches.front().pairs) {
    EXPECT_LT((q.positions.row(p.query_point).transpose() - p.query_position).norm(), 1e-6);
    const StoredDescriptors t = db->GetDescriptors(r.matches.front().id).value();
    EXPECT_LT((t.positions.row(p.target_point).transpose() - p.target_position).norm(), 1e-6);
  }
  // Deterministic.
  const QueryResult again = db->QueryById(1, o).value();
  for (std::size_t i = 0; i < r.matches.size(); ++i) {
    EXPECT_EQ(again.matches[i].id, r.matches[i].id);
    EXPECT_EQ(again.matches[i].cost, r.matches[i].cost);
  }
}

// QueryOptions::missing_cost: targets rank by summed cost less the price of each
// correspondence matched, in a query by id (candidate stage and exhaustive) and in the
// evaluation's matrix alike, and at a price near the costs the order differs from the
// matched-first one.
TEST_F(DatabaseQueryTest, AMissingCostRanksByCostLessItsPriceForEachCorrespondenceInQueryAndMatrix) {
  auto db = Copy("miss");
  QueryOptions o;
  o.top = 15;
  o.missing_cost = 0;
  const QueryResult plain = db->QueryById(1, o).value();
  ASSERT_EQ(plain.matches.size(), 15u);
  // A price of the order of one correspondence's cost: the median of cost per correspondence.
  std::vector<double> per;
  for (const QueryMatch& m : plain.matches) {
    if (m.matched > 0) per.push_back(m.cost / m.matched);
  }
  ASSERT_FALSE(per.empty());
  std::nth_element(per.begin(), per.begin() + per.size() / 2, per.end());
  char text[64];
  std::snprintf(text, sizeof text, "%.3g", per[per.size() / 2]);
  o.missing_cost = std::strtod(text, nullptr);
  ASSERT_GT(o.missing_cost, 0);
  const QueryResult r = db->QueryById(1, o).value();
  QueryOptions exhaustive = o;
  exhaustive.exhaustive = true;
  const QueryResult all = db->QueryById(1, exhaustive).value();
  ASSERT_EQ(r.matches.size(), 15u);
  ASSERT_EQ(all.matches.size(), 15u);
  bool reordered = false;
  for (std::size_t i = 0; i < r.matches.size(); ++i) {
    EXPECT_EQ(r.matches[i].id, all.matches[i].id) << "match " << i;
    reordered = reordered || r.matches[i].id != plain.matches[i].id;
  }
  ExpectOrderedByPricedCost(r, o.missing_cost);
  EXPECT_TRUE(reordered) << "a price of " << o.missing_cost << " left the matched-first order";
  ExpectMatrixRanksLikeQuery(*db, 1, std::string("pds-miss") + text, r);
  // The default price, in the query and in the evaluation's "pds".
  QueryOptions defaults;
  defaults.top = 15;
  const QueryResult d = db->QueryById(1, defaults).value();
  ASSERT_EQ(d.matches.size(), 15u);
  ExpectOrderedByPricedCost(d, defaults.missing_cost);
  ExpectMatrixRanksLikeQuery(*db, 1, "pds", d);
}

// QueryOptions::scale_weights: weights of 1 are the plain sum; weight 0 on every scale but one
// ranks (and costs) as searching that scale alone; other weights reorder, alike in the query
// (candidate stage and exhaustive) and in the evaluation's matrix ("pds-sw..."); a list of the
// wrong length is refused by name.
TEST_F(DatabaseQueryTest, ScaleWeightsWeighEachScalesCostsInQueryAndMatrix) {
  auto db = Copy("sw");
  QueryOptions o;
  o.top = 15;
  const QueryResult plain = db->QueryById(3, o).value();
  ASSERT_EQ(plain.matches.size(), 15u);
  QueryOptions ones = o;
  ones.scale_weights = {1, 1, 1};  // the test database's scales 0.5, 1, 2
  const QueryResult same = db->QueryById(3, ones).value();
  ASSERT_EQ(same.matches.size(), 15u);
  for (std::size_t i = 0; i < 15; ++i) {
    EXPECT_EQ(same.matches[i].id, plain.matches[i].id);
    EXPECT_EQ(same.matches[i].cost, plain.matches[i].cost);
  }
  QueryOptions middle = o;
  middle.scale_weights = {0, 1, 0};
  QueryOptions alone = o;
  alone.scales = {1.0};
  const QueryResult a = db->QueryById(3, middle).value();
  const QueryResult b = db->QueryById(3, alone).value();
  ASSERT_EQ(a.matches.size(), 15u);
  ASSERT_EQ(b.matches.size(), 15u);
  for (std::size_t i = 0; i < 15; ++i) {
    EXPECT_EQ(a.matches[i].id, b.matches[i].id) << "match " << i;
    EXPECT_EQ(a.matches[i].cost, b.matches[i].cost) << "match " << i;
  }
  QueryOptions weighted = o;
  weighted.scale_weights = {2, 0.5, 1};
  const QueryResult w = db->QueryById(3, weighted).value();
  QueryOptions weighted_all = weighted;
  weighted_all.exhaustive = true;
  const QueryResult wall = db->QueryById(3, weighted_all).value();
  ASSERT_EQ(w.matches.size(), 15u);
  ASSERT_EQ(wall.matches.size(), 15u);
  bool reordered = false;
  for (std::size_t i = 0; i < 15; ++i) {
    EXPECT_EQ(w.matches[i].id, wall.matches[i].id) << "match " << i;
    reordered = reordered || w.matches[i].id != plain.matches[i].id;
  }
  EXPECT_TRUE(reordered) << "weights 2, 0.5, 1 left the order as it was";
  ExpectMatrixRanksLikeQuery(*db, 3, "pds-sw2:0.5:1", w);
  QueryOptions wrong = o;
  wrong.scale_weights = {1, 1, 1, 1};
  const Result<QueryResult> refused = db->QueryById(3, wrong);
  ASSERT_FALSE(refused.ok());
  EXPECT_TRUE(refused.status().IsInvalidArgument());
  EXPECT_NE(refused.status().message().find("scale_weights"), std::string::npos) << refused.status().ToString();
}

// QueryOptions::distinction_weight multiplies each correspondence's cost by 1 - beta x the
// target feature's stored score: a pair found both with and without the weight costs exactly
// that factor more without it, and no target's best match costs more with it.
TEST_F(DatabaseQueryTest, DistinctionWeightScalesPairCostsByTheTargetsStoredScores) {
  auto db = Copy("w");
  QueryOptions plain;
  plain.top = 15;
  plain.exhaustive = true;
  plain.pairs = true;
  QueryOptions weighted = plain;
  weighted.distinction_weight = 0.4;
  const QueryResult a = db->QueryById(2, plain).value();
  const QueryResult b = db->QueryById(2, weighted).value();
  ASSERT_EQ(a.matches.size(), b.matches.size());
  int same_pairs = 0;
  for (const QueryMatch& w : b.matches) {
    const auto u = std::find_if(a.matches.begin(), a.matches.end(), [&](const QueryMatch& m) { return m.id == w.id; });
    ASSERT_NE(u, a.matches.end());
    if (u->matched == w.matched) {
      EXPECT_LE(w.cost, u->cost + 1e-9) << "target " << w.id;
    }
    for (const MatchedPair& pw : w.pairs) {
      const double score =
          db->GetSurfaceDistinction(w.id, pw.scale).value().point_scores[static_cast<std::size_t>(pw.target_point)];
      for (const MatchedPair& pu : u->pairs) {
        if (pu.scale != pw.scale || pu.query_point != pw.query_point || pu.target_point != pw.target_point) continue;
        EXPECT_NEAR(pw.cost, pu.cost * (1 - 0.4 * std::clamp(static_cast<double>(score), 0.0, 1.0)),
                    1e-9 * (1 + pu.cost));
        ++same_pairs;
      }
    }
  }
  EXPECT_GE(same_pairs, 10);  // enough shared pairs for the check to mean something
}

TEST_F(DatabaseQueryTest, AStoredMeshsGeometryFindsItselfFirstAndClassifiesRight) {
  auto db = Copy("b");
  const Mesh geometry = db->GetGeometry(6).value();
  const QueryResult r = db->Query(geometry).value();
  ASSERT_FALSE(r.matches.empty());
  EXPECT_EQ(r.matches.front().id, 6u);
  EXPECT_GT(r.describe_seconds, 0.0);
  int right = 0;
  for (std::size_t c = 0; c < kClasses.size(); ++c) {
    const ClassifyResult cr = db->Classify(GenerateShape(kClasses[c], 1000 + c).value()).value();
    right += cr.class_name == kClasses[c] ? 1 : 0;
    EXPECT_GT(cr.score, 0.0);
    EXPECT_LE(cr.score, 1.0);
    EXPECT_FALSE(cr.classes.empty());
  }
  EXPECT_GE(right, 3) << "new shapes of 4 procedural classes";
  // Its RTDs sampled (QueryOptions::rtd_sample): a sample that reaches every mesh is the same
  // query; one of 2 meshes beside 3 candidates still finds the mesh itself first.
  QueryOptions sampled;
  sampled.rtd_sample_from = 0;
  sampled.rtd_sample = 100000;
  const QueryResult same = db->Query(geometry, sampled).value();
  ASSERT_EQ(same.matches.size(), r.matches.size());
  for (std::size_t i = 0; i < r.matches.size(); ++i) {
    EXPECT_EQ(same.matches[i].id, r.matches[i].id);
    EXPECT_EQ(same.matches[i].cost, r.matches[i].cost);
  }
  sampled.rtd_sample = 2;
  sampled.candidates = 3;
  EXPECT_EQ(db->Query(geometry, sampled).value().matches.front().id, 6u);
  QueryOptions fast;
  fast.fast = true;
  fast.fast_features = 4;
  fast.pairs = true;
  const QueryResult f = db->QueryById(2, fast).value();
  for (const QueryMatch& m : f.matches) {
    for (const MatchedPair& p : m.pairs) EXPECT_GE(p.query_point, 0);
  }
}

// Issue 36 item 2, a regression test: meshes inserted unclassified into a labeled, maintained
// database (slightly scaled copies of classified ones) are found alike by id and by their files,
// and are targets like the classified ones. Round 2 gave them an all-zero RTD, which maps every
// distance to the last rank: a query by id then ranked other unclassified meshes first whatever
// their shape, and a query by file passed them over.
TEST(UnclassifiedQueryTest, ByIdAndByFileAgreeAndUnclassifiedTargetsAreNotFavoured) {
  testing::TempDir dir;
  auto db = Database::Open(dir.File("db"), testing::FastOptions()).value();
  std::vector<MeshId> originals;
  for (int i = 0; i < 24; ++i) {
    const std::string& cls = kClasses[static_cast<std::size_t>(i) % 4];
    originals.push_back(db->Insert(GenerateShape(cls, static_cast<std::uint64_t>(i)).value(),
                                   {.name = "m" + std::to_string(i), .class_name = cls, .create_class = true})
                            .value());
  }
  ASSERT_TRUE(db->Build().ok());
  // Two copies per class, inserted unclassified after the build (live targets at once).
  std::map<MeshId, MeshId> original_of;
  std::map<MeshId, Mesh> geometry;
  for (int i = 0; i < 8; ++i) {
    Mesh m = db->GetGeometry(originals[static_cast<std::size_t>(i)]).value();
    m.V *= 1.05;
    const MeshId id = db->Insert(m, {.name = "u" + std::to_string(i)}).value();
    original_of[id] = originals[static_cast<std::size_t>(i)];
    geometry[id] = std::move(m);
  }
  QueryOptions o;
  o.top = 11;
  double unclassified_in_tops = 0;
  int copy_ranks_behind = 0, pairs_seen = 0;
  for (const auto& [id, original] : original_of) {
    const QueryResult by_id = db->QueryById(id, o).value();
    const QueryResult by_file = db->Query(geometry[id], o).value();
    std::vector<MeshId> ids, files;
    for (const QueryMatch& m : by_id.matches) ids.push_back(m.id);
    for (const QueryMatch& m : by_file.matches) {
      if (m.id != id) files.push_back(m.id);  // by file, the stored copy itself is a target
    }
    ids.resize(10);
    files.resize(10);
    const int agree = static_cast<int>(
        std::count_if(ids.begin(), ids.end(), [&](MeshId m) { return std::find(files.begin(), files.end(), m) != files.end(); }));
    EXPECT_GE(agree, 9) << "mesh " << id;
    // The original, the same shape, is among the best either way.
    EXPECT_NE(std::find(ids.begin(), ids.begin() + 3, original), ids.begin() + 3) << "mesh " << id;
    EXPECT_NE(std::find(files.begin(), files.begin() + 3, original), files.begin() + 3) << "mesh " << id;
    unclassified_in_tops += static_cast<double>(std::count_if(
                                files.begin(), files.end(), [&](MeshId m) { return original_of.contains(m); })) /
                            10.0;
    // Where another copy and its original both are in the top, the copy is not systematically
    // behind (an unclassified target is scored as a classified one would be).
    for (const auto& [copy, its_original] : original_of) {
      const auto c = std::find(files.begin(), files.end(), copy), p = std::find(files.begin(), files.end(), its_original);
      if (copy == id || c == files.end() || p == files.end()) continue;
      ++pairs_seen;
      if (c > p) ++copy_ranks_behind;
    }
  }
  // Unclassified meshes are 7 of the 31 other targets of each query.
  const double share_of_targets = 7.0 / 31.0;
  EXPECT_LE(unclassified_in_tops / static_cast<double>(original_of.size()), share_of_targets);
  EXPECT_GT(pairs_seen, 0);
  std::printf("unclassified share of the tops %.3f (of the targets %.3f); a copy behind its original in %d of %d\n",
              unclassified_in_tops / static_cast<double>(original_of.size()), share_of_targets, copy_ranks_behind,
              pairs_seen);
  EXPECT_OK(db->CheckDeep());
}

TEST_F(DatabaseQueryTest, BadQueriesAreRefusedClearly) {
  auto db = Copy("c");
  Mesh bad = testing::UnitCube();
  bad.V(0, 1) = std::nan("");
  EXPECT_TRUE(db->Query(bad).status().IsInvalidArgument());
  testing::WriteFile(local_.File("bad.off"), "OFF\n3 1 0\n0 0 0\n1 0 0\n");
  const Status s = db->QueryFile(local_.File("bad.off")).status();
  EXPECT_TRUE(s.IsInvalidArgument());
  EXPECT_NE(s.message().find("bad.off:"), std::string::npos) << s.message();
  EXPECT_TRUE(db->QueryById(999).status().IsNotFound());
  QueryOptions o;
  o.top = 0;
  EXPECT_TRUE(db->QueryById(1, o).status().IsInvalidArgument());
  o = QueryOptions{};
  o.scales = {7.0};
  EXPECT_TRUE(db->QueryById(1, o).status().IsInvalidArgument());
  // An empty database refuses rather than crash; one without classes builds unsupervised
  // distinction and answers (issue 36; it refused before).
  auto empty = Database::Open(local_.File("empty"), testing::FastOptions()).value();
  EXPECT_EQ(empty->Query(testing::UnitCube()).status().code(), Status::Code::kFailedPrecondition);
  auto unlabelled = Database::Open(local_.File("unlabelled"), testing::FastOptions()).value();
  for (int i = 0; i < 3; ++i)
    ASSERT_TRUE(unlabelled->Insert(GenerateShape("mug", static_cast<std::uint64_t>(i)).value(), {}).ok());
  EXPECT_TRUE(unlabelled->Build().value().unsupervised);
  EXPECT_EQ(unlabelled->Query(testing::UnitCube()).value().matches.size(), 3u);
}

// Readers running while a writer removes and inserts see, every one of them, the answer of
// some committed state. In exact mode the writes make distinction stale (and inserted meshes
// wait for a build); maintained, every write keeps it complete and each insert is a target
// at once.
void ExpectQueriesSeeCommittedStates(const std::function<std::unique_ptr<Database>(const std::string&)>& copy,
                                     bool maintained) {
  // The writer's operations, replayed first on a copy to record every state's answer.
  const auto ops = [maintained](Database& db, int step) {
    if (step % 2 == 0) {
      ASSERT_OK(db.Remove(static_cast<MeshId>(2 + step)));  // a built mesh leaves the targets
    } else {
      ASSERT_TRUE(db.Insert(GenerateShape("lamp", static_cast<std::uint64_t>(step)).value(),
                            {.name = "new" + std::to_string(step), .class_name = maintained ? "lamp" : std::string(), .create_class = true})
                      .ok());
    }
  };
  const auto open = [&](const std::string& name) {
    std::unique_ptr<Database> db = copy(name);
    if (maintained) {
      BuildOptions b;
      b.mode = BuildMode::kMaintained;
      EXPECT_TRUE(db->Build(b).ok());
    }
    return db;
  };
  constexpr int kSteps = 8;
  QueryOptions o;
  o.top = 5;
  std::set<std::vector<MeshId>> states;
  {
    auto replay = open("replay");
    const auto answer = [&] {
      std::vector<MeshId> ids;
      for (const QueryMatch& m : replay->QueryById(1, o).value().matches) ids.push_back(m.id);
      return ids;
    };
    states.insert(answer());
    for (int step = 0; step < kSteps; ++step) {
      ops(*replay, step);
      states.insert(answer());
    }
  }
  auto db = open("live");
  std::atomic<bool> done{false};
  std::atomic<int> queries{0}, inconsistent{0}, stale{0};
  std::vector<std::thread> readers;
  for (int r = 0; r < 2; ++r) {
    readers.emplace_back([&] {
      while (!done.load()) {
        Result<QueryResult> q = db->QueryById(1, o);
        if (!q.ok()) {
          ++inconsistent;
          continue;
        }
        std::vector<MeshId> ids;
        for (const QueryMatch& m : q->matches) ids.push_back(m.id);
        if (!states.contains(ids)) ++inconsistent;
        stale += q->stale ? 1 : 0;
        ++queries;
      }
    });
  }
  for (int step = 0; step < kSteps; ++step) {
    ops(*db, step);
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  done = true;
  for (auto& t : readers) t.join();
  EXPECT_EQ(inconsistent.load(), 0);
  EXPECT_GT(queries.load(), 4);
  if (maintained) {
    EXPECT_EQ(stale.load(), 0);
    // Every inserted lamp is a target from its own write on.
    EXPECT_GT(states.size(), 2u);
  } else {
    EXPECT_GT(stale.load(), 0);
  }
  EXPECT_OK(db->Check());
}

TEST_F(DatabaseQueryTest, QueriesSeeOneCommittedStateWhileAWriterWorks) {
  ExpectQueriesSeeCommittedStates([&](const std::string& name) { return Copy(name); }, /*maintained=*/false);
}

TEST_F(DatabaseQueryTest, MaintainedQueriesSeeOneCommittedStateWhileAWriterWorks) {
  ExpectQueriesSeeCommittedStates([&](const std::string& name) { return Copy(name + "-maintained"); },
                                  /*maintained=*/true);
}

}  // namespace
}  // namespace shapedb
