// Maintained distinction (SPEC 3): after a maintained build, every insert, remove,
// reclassification and reopen leaves stored R-lists, scores, RTD prefixes and selections
// exactly equal to a computation from scratch on the same meshes (CheckDeep), and equal to
// what a new maintained build writes.
#include <cmath>

#include <gtest/gtest.h>

#include "engine/common/random.h"
#include "tests/test_util.h"

namespace shapedb {
namespace {

// Every stored distinction field of every mesh, for comparing two states.
std::map<MeshId, std::vector<ScaleDistinction>> AllDistinction(const Database& db) {
  std::map<MeshId, std::vector<ScaleDistinction>> out;
  for (const MeshInfo& m : db.List().value()) out[m.id] = db.GetDistinction(m.id).value().scales;
  return out;
}

void ExpectSameDistinction(const std::map<MeshId, std::vector<ScaleDistinction>>& a,
                           const std::map<MeshId, std::vector<ScaleDistinction>>& b) {
  ASSERT_EQ(a.size(), b.size());
  for (const auto& [id, scales] : a) {
    const auto& other = b.at(id);
    ASSERT_EQ(scales.size(), other.size());
    for (std::size_t k = 0; k < scales.size(); ++k) {
      const ScaleDistinction &x = scales[k], &y = other[k];
      ASSERT_EQ(x.scores.size(), y.scores.size());
      for (std::size_t p = 0; p < x.scores.size(); ++p) {
        if (std::isnan(x.scores[p])) {
          EXPECT_TRUE(std::isnan(y.scores[p])) << "mesh " << id;
        } else {
          EXPECT_EQ(x.scores[p], y.scores[p]) << "mesh " << id << " scale " << k << " point " << p;
        }
      }
      // A build refits the likelihood model, so selections by predicted distinction may move.
      if (!x.selected_by_prediction) {
        EXPECT_EQ(x.selected, y.selected) << "mesh " << id << " scale " << k;
      }
      EXPECT_EQ(x.rtd_ranks, y.rtd_ranks) << "mesh " << id << " scale " << k;
      EXPECT_TRUE(x.rtd == y.rtd) << "mesh " << id << " scale " << k;
      EXPECT_EQ(x.selected_by_prediction, y.selected_by_prediction);
    }
  }
}

class DatabaseMaintenanceTest : public ::testing::Test {
 protected:
  void SetUp() override {
    db_ = Database::Open(path(), testing::FastOptions()).value();
    for (int i = 0; i < 12; ++i) {
      ASSERT_TRUE(db_->Insert(Shape(i), {.name = "m" + std::to_string(i), .class_name = i == 11 ? "" : Class(i), .create_class = true}).ok());
    }
  }
  std::string path() const { return dir_.File("db"); }
  static std::string Class(int i) { return ProceduralClasses()[static_cast<std::size_t>(i) % 4]; }
  static Mesh Shape(int i) { return GenerateShape(Class(i), static_cast<std::uint64_t>(i)).value(); }
  void Reopen() {
    db_.reset();
    db_ = Database::Open(path(), testing::FastOptions()).value();
  }
  void ExpectExact(const std::string& where) {
    CheckReport report;
    const Status s = db_->CheckDeep(&report);
    EXPECT_TRUE(s.ok()) << where << ": " << s.ToString();
    const DistinctionInfo info = db_->GetDistinctionInfo().value();
    EXPECT_TRUE(info.complete) << where;
    EXPECT_TRUE(info.maintained) << where;
  }
  // Without predicted classes: maintenance predicts none (a build does), so only then does a
  // new build equal the maintained state when unclassified meshes were inserted
  // (PartlyLabeledTest covers maintenance under predictions, by the deep check).
  BuildOptions Maintained(int r) {
    BuildOptions o;
    o.mode = BuildMode::kMaintained;
    o.truncation = r;
    o.predict_classes = false;
    return o;
  }
  testing::TempDir dir_;
  std::unique_ptr<Database> db_;
};

TEST_F(DatabaseMaintenanceTest, RandomInsertsRemovesReclassificationsAndReopensStayExact) {
  ASSERT_TRUE(db_->Build(Maintained(4)).ok());
  const DistinctionInfo info = db_->GetDistinctionInfo().value();
  EXPECT_TRUE(info.maintained);
  EXPECT_EQ(info.truncation, 4);
  ASSERT_NO_FATAL_FAILURE(ExpectExact("after the build"));

  engine::Rng rng(2026);
  int next_shape = 12;
  for (int step = 0; step < 30; ++step) {
    const std::vector<MeshInfo> meshes = db_->List().value();
    const double u = rng.Uniform();
    std::string what;
    if (u < 0.35 || meshes.size() < 6) {
      const int i = next_shape++;
      const std::string cls = rng.Uniform() < 0.2 ? "" : Class(i);
      ASSERT_TRUE(db_->Insert(Shape(i), {.name = "m" + std::to_string(i), .class_name = cls, .create_class = true}).ok());
      what = "insert of m" + std::to_string(i) + (cls.empty() ? " (unclassified)" : "");
    } else if (u < 0.6) {
      const MeshInfo& m =
          meshes[static_cast<std::size_t>(rng.UniformInt(0, static_cast<std::int64_t>(meshes.size()) - 1))];
      ASSERT_TRUE(db_->Remove(m.id).ok());
      what = "remove of " + m.name;
    } else if (u < 0.85) {
      const MeshInfo& m =
          meshes[static_cast<std::size_t>(rng.UniformInt(0, static_cast<std::int64_t>(meshes.size()) - 1))];
      const double v = rng.Uniform();
      const std::string cls = v < 0.25 ? "" : Class(static_cast<int>(rng.UniformInt(0, 3)));
      ASSERT_TRUE(db_->SetClass(m.id, cls, {.create_class = true}).ok());
      what = "set-class of " + m.name + " to '" + cls + "'";
    } else {
      Reopen();
      what = "reopen";
    }
    ASSERT_NO_FATAL_FAILURE(ExpectExact("step " + std::to_string(step) + ", " + what));
  }
  // A fresh maintained build of the same meshes writes the same lists, scores, RTDs and
  // selections of classified meshes.
  const auto maintained = AllDistinction(*db_);
  ASSERT_TRUE(db_->Build(Maintained(4)).ok());
  ASSERT_NO_FATAL_FAILURE(ExpectSameDistinction(maintained, AllDistinction(*db_)));
}

// A maintained state keeps scores as gains (issue 37: a class's growth rescores nothing); read
// back they are the scores an exact build of the same R computes, through every insert into a
// class, remove from it and reclassification.
TEST_F(DatabaseMaintenanceTest, ScoresKeptAsGainsReadAsAnExactBuildsOfTheSameR) {
  BuildOptions exact = Maintained(4);
  exact.mode = BuildMode::kExact;
  const auto expect_exact_scores = [&](const std::string& where) {
    const auto maintained = AllDistinction(*db_);
    ASSERT_TRUE(db_->Build(exact).ok());
    ASSERT_FALSE(db_->GetDistinctionInfo().value().maintained);
    const auto computed = AllDistinction(*db_);
    ASSERT_EQ(maintained.size(), computed.size());
    int scored = 0;
    for (const auto& [id, scales] : maintained) {
      for (std::size_t k = 0; k < scales.size(); ++k) {
        const std::vector<float>&x = scales[k].scores, &y = computed.at(id)[k].scores;
        ASSERT_EQ(x.size(), y.size());
        for (std::size_t p = 0; p < x.size(); ++p) {
          if (std::isnan(y[p])) {
            EXPECT_TRUE(std::isnan(x[p])) << where << ", mesh " << id;
            continue;
          }
          ++scored;
          EXPECT_GE(x[p], 0.0f);
          EXPECT_LE(x[p], 1.0f);
          EXPECT_NEAR(x[p], y[p], 1e-6) << where << ", mesh " << id << " scale " << k << " point " << p;
        }
      }
    }
    EXPECT_GT(scored, 0) << where;
    ASSERT_TRUE(db_->Build(Maintained(4)).ok());
  };
  ASSERT_TRUE(db_->Build(Maintained(4)).ok());
  ASSERT_NO_FATAL_FAILURE(expect_exact_scores("after the build"));
  // Each write below changes a class's size and so the ideal its members are normalized by.
  ASSERT_TRUE(db_->Insert(Shape(12), {.name = "m12", .class_name = Class(12), .create_class = true}).ok());
  ASSERT_TRUE(db_->Insert(Shape(16), {.name = "m16", .class_name = Class(16), .create_class = true}).ok());
  ASSERT_NO_FATAL_FAILURE(ExpectExact("after two inserts into a class"));
  const auto inserted = AllDistinction(*db_);
  ASSERT_NO_FATAL_FAILURE(expect_exact_scores("after two inserts into a class"));
  // The rebuild in between stores what maintenance had (gains, not normalized scores).
  ASSERT_NO_FATAL_FAILURE(ExpectSameDistinction(inserted, AllDistinction(*db_)));
  ASSERT_TRUE(db_->Remove(db_->FindByName("m4").value()).ok());
  ASSERT_TRUE(db_->SetClass(db_->FindByName("m1").value(), Class(2)).ok());
  ASSERT_NO_FATAL_FAILURE(ExpectExact("after a remove and a reclassification"));
  ASSERT_NO_FATAL_FAILURE(expect_exact_scores("after a remove and a reclassification"));
}

TEST_F(DatabaseMaintenanceTest, QueriesWorkAndExactBuildLeavesMaintenance) {
  ASSERT_TRUE(db_->Build(Maintained(8)).ok());
  ASSERT_TRUE(db_->Insert(Shape(12), {.name = "m12", .class_name = Class(12), .create_class = true}).ok());
  Result<QueryResult> q = db_->QueryById(db_->FindByName("m12").value(), {});
  ASSERT_TRUE(q.ok()) << q.status().ToString();
  EXPECT_FALSE(q->matches.empty());
  // An exact build goes back to exact batch distinction and drops the R-lists (Check reports
  // any R-list left in a database that is not maintained).
  BuildOptions exact;
  exact.mode = BuildMode::kExact;
  ASSERT_TRUE(db_->Build(exact).ok());
  EXPECT_FALSE(db_->GetDistinctionInfo().value().maintained);
  CheckReport deep_report;
  const Status deep = db_->CheckDeep(&deep_report);
  EXPECT_TRUE(deep.ok()) << deep.ToString();
  // Back in exact mode an insert makes distinction stale again.
  ASSERT_TRUE(db_->Insert(Shape(13), {.name = "m13", .class_name = Class(13), .create_class = true}).ok());
  EXPECT_FALSE(db_->GetDistinctionInfo().value().complete);
  EXPECT_TRUE(db_->CheckDeep().ok());
}

// Regression (found by the kill test): after an interrupted maintained build, lists are stale;
// removing a mesh then must neither leave its own lists behind nor make the others' lists,
// which may name it, count as corruption. The next build replaces them.
TEST_F(DatabaseMaintenanceTest, RemovalAfterAnInterruptedMaintainedBuildKeepsTheStoreConsistent) {
  ASSERT_TRUE(db_->Build(Maintained(4)).ok());
  BuildOptions cancelled = Maintained(4);
  int calls = 0;
  cancelled.progress = [&](std::uint64_t, std::uint64_t) { return ++calls < 2; };  // stop while writing distinction
  EXPECT_TRUE(db_->Build(cancelled).status().IsCancelled());
  EXPECT_FALSE(db_->GetDistinctionInfo().value().complete);
  const std::vector<MeshInfo> meshes = db_->List().value();
  ASSERT_TRUE(db_->Remove(meshes[2].id).ok());
  ASSERT_TRUE(db_->SetClass(meshes[3].id, "").ok());
  CheckReport report;
  EXPECT_TRUE(db_->CheckDeep(&report).ok()) << (report.problems.empty() ? "" : report.problems.front());
  Reopen();
  ASSERT_TRUE(db_->Build(Maintained(4)).ok());
  ASSERT_NO_FATAL_FAILURE(ExpectExact("after the next build"));
}

TEST_F(DatabaseMaintenanceTest, ARListLongerThanTheMeshesAllowKeepsEveryOtherMesh) {
  // R beyond the number of meshes: every list holds all other classified meshes, and
  // removals down to two classified meshes stay exact.
  ASSERT_TRUE(db_->Build(Maintained(64)).ok());
  ASSERT_NO_FATAL_FAILURE(ExpectExact("after the build"));
  std::vector<MeshInfo> meshes = db_->List().value();
  while (meshes.size() > 3) {
    ASSERT_TRUE(db_->Remove(meshes.front().id).ok());
    meshes = db_->List().value();
    ASSERT_NO_FATAL_FAILURE(ExpectExact("with " + std::to_string(meshes.size()) + " meshes"));
  }
}

// Regression: maintained RTDs are prefixes up to rank R. Without an extrapolated tail every
// distance beyond the R-th mesh mapped to rank R, so no correspondence could cost more than
// alpha_rank (2R)^4 plus the capped geometric terms, the rank threshold rejected nothing and
// queries compared everything with everything (86 s per PSB query at R = 128).
TEST_F(DatabaseMaintenanceTest, RtdPrefixesRankDistancesBeyondR) {
  constexpr int r = 2;
  ASSERT_TRUE(db_->Build(Maintained(r)).ok());
  QueryOptions o;
  o.max_rank = 0;    // no threshold: see the costs the rank term gives
  o.gamma_rank = 4;  // steep enough that saturated ranks stand out from the geometric terms
  o.pairs = true;
  Result<QueryResult> q = db_->QueryById(db_->FindByName("m0").value(), o);
  ASSERT_TRUE(q.ok()) << q.status().ToString();
  double worst = 0;
  for (const QueryMatch& m : q->matches) {
    for (const MatchedPair& p : m.pairs) worst = std::max(worst, p.cost);
  }
  const double saturated = 0.01 * std::pow(2.0 * r, 4) + 2 * 0.25 * 0.25;
  EXPECT_GT(worst, saturated);
  const double whole = 0.01 * std::pow(2.0 * 11, 4) + 2 * 0.25 * 0.25;  // 12 meshes in the lists
  EXPECT_LE(worst, whole);
}

// Distinction, RTDs, selections and priority-driven search on FSDs (the dissertation's best
// descriptor): exact and maintained builds record the type, inserts in maintained mode
// compress the new mesh exactly as the store does (FSDs are stored as float16), and queries
// by id and from geometry use the same descriptors.
TEST_F(DatabaseMaintenanceTest, FsdDistinctionExactAndMaintained) {
  BuildOptions exact;
  exact.descriptor = DescriptorType::kFsd;
  ASSERT_TRUE(db_->Build(exact).ok());
  DistinctionInfo info = db_->GetDistinctionInfo().value();
  EXPECT_EQ(info.descriptor, DescriptorType::kFsd);
  EXPECT_TRUE(db_->CheckDeep().ok());
  const MeshId m0 = db_->FindByName("m0").value();
  Result<QueryResult> by_id = db_->QueryById(m0, {});
  ASSERT_TRUE(by_id.ok()) << by_id.status().ToString();
  ASSERT_FALSE(by_id->matches.empty());
  Result<QueryResult> by_mesh = db_->Query(Shape(0), {});
  ASSERT_TRUE(by_mesh.ok()) << by_mesh.status().ToString();
  ASSERT_FALSE(by_mesh->matches.empty());
  EXPECT_EQ(by_mesh->matches.front().id, m0);  // the same shape, described again

  BuildOptions maintained = Maintained(4);
  maintained.descriptor = DescriptorType::kFsd;
  ASSERT_TRUE(db_->Build(maintained).ok());
  ASSERT_NO_FATAL_FAILURE(ExpectExact("after the FSD maintained build"));
  EXPECT_EQ(db_->GetDistinctionInfo().value().descriptor, DescriptorType::kFsd);
  ASSERT_TRUE(db_->Insert(Shape(12), {.name = "m12", .class_name = Class(12), .create_class = true}).ok());
  ASSERT_NO_FATAL_FAILURE(ExpectExact("after an insert"));
  ASSERT_TRUE(db_->SetClass(db_->FindByName("m3").value(), Class(5), {.create_class = true}).ok());
  ASSERT_NO_FATAL_FAILURE(ExpectExact("after a reclassification"));
  Reopen();
  ASSERT_TRUE(db_->Remove(db_->FindByName("m12").value()).ok());
  ASSERT_NO_FATAL_FAILURE(ExpectExact("after a reopen and a removal"));
  // A rebuild keeps the database's descriptor, as it keeps its mode; back to HSD when asked.
  ASSERT_TRUE(db_->Build().ok());
  EXPECT_EQ(db_->GetDistinctionInfo().value().descriptor, DescriptorType::kFsd);
  BuildOptions hsd;
  hsd.descriptor = DescriptorType::kHsd;
  const BuildReport report = db_->Build(hsd).value();
  EXPECT_EQ(report.descriptor, DescriptorType::kHsd);
  EXPECT_EQ(db_->GetDistinctionInfo().value().descriptor, DescriptorType::kHsd);
  EXPECT_TRUE(db_->CheckDeep().ok());
  ASSERT_TRUE(db_->Build().ok());
  EXPECT_EQ(db_->GetDistinctionInfo().value().descriptor, DescriptorType::kHsd) << "kept";
}

// A first build without a descriptor takes kDefaultDescriptor when the database describes FSDs,
// HSD when it does not (and FSD is then refused).
TEST_F(DatabaseMaintenanceTest, AFirstBuildTakesTheDefaultDescriptorWhereItIsDescribed) {
  {
    // With one classified mesh distinction is unsupervised, on the descriptor a first build
    // takes (the report said HSD whatever the database described).
    testing::TempDir one;
    std::unique_ptr<Database> db = Database::Open(one.File("db"), testing::FastOptions()).value();
    ASSERT_TRUE(db->Insert(Shape(0), {.name = "m0", .class_name = Class(0), .create_class = true}).ok());
    ASSERT_TRUE(db->Insert(Shape(1), {.name = "m1"}).ok());
    ASSERT_TRUE(db->Insert(Shape(2), {.name = "m2"}).ok());
    const Result<BuildReport> built = db->Build();
    ASSERT_TRUE(built.ok()) << built.status().ToString();
    const BuildReport& r = *built;
    EXPECT_EQ(r.distinction_generation, 1u);
    EXPECT_TRUE(r.unsupervised);
    EXPECT_EQ(r.classified_meshes, 1u);
    EXPECT_EQ(r.descriptor, kDefaultDescriptor);
  }
  const BuildReport first = db_->Build().value();
  EXPECT_EQ(first.descriptor, kDefaultDescriptor);
  EXPECT_EQ(db_->GetDistinctionInfo().value().descriptor, kDefaultDescriptor);

  testing::TempDir other;
  Options no_fsd = testing::FastOptions();
  no_fsd.descriptors.emplace();
  no_fsd.descriptors->fsd = false;
  std::unique_ptr<Database> db = Database::Open(other.File("db"), no_fsd).value();
  for (int i = 0; i < 8; ++i) {
    ASSERT_TRUE(db->Insert(Shape(i), {.name = "m" + std::to_string(i), .class_name = Class(i), .create_class = true}).ok());
  }
  BuildOptions fsd;
  fsd.descriptor = DescriptorType::kFsd;
  EXPECT_TRUE(db->Build(fsd).status().IsFailedPrecondition());
  EXPECT_EQ(db->Build().value().descriptor, DescriptorType::kHsd);
  EXPECT_EQ(db->GetDistinctionInfo().value().descriptor, DescriptorType::kHsd);
}

}  // namespace
}  // namespace shapedb
