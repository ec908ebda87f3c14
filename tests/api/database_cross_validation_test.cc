// Database::CrossValidate (issue 20): with nothing held out and the stored classes it is the
// leave-one-out evaluation of the stored distinction, list for list (the oracle); held out, a
// query is ranked against exactly the other folds; and the held-out meshes' labels and presence
// never reach the distinction they are scored with. The label test is shown to catch a leak by
// planting one: evaluated without held-out folds (every label in the distinction), the same
// relabelling changes the lists.
#include <algorithm>
#include <set>

#include <gtest/gtest.h>

#include "shapedb/eval.h"
#include "tests/test_util.h"

namespace shapedb {
namespace {

constexpr int kClasses = 4, kPerClass = 6;

struct Collection {
  std::unique_ptr<Database> db;
  std::vector<MeshId> ids;
  std::vector<std::string> classes;
};

// 24 classified procedural meshes of 4 classes, built with the default build.
Collection MakeCollection(const std::string& path) {
  Collection c;
  c.db = Database::Open(path, testing::FastOptions()).value();
  const std::vector<std::string> names = ProceduralClasses(kClasses);
  for (int i = 0; i < kClasses * kPerClass; ++i) {
    const std::string& cls = names[static_cast<std::size_t>(i) % names.size()];
    c.ids.push_back(c.db->Insert(GenerateShape(cls, 40 + static_cast<std::uint64_t>(i)).value(),
                                 {.name = "m" + std::to_string(i), .class_name = cls, .create_class = true})
                        .value());
    c.classes.push_back(cls);
  }
  EXPECT_TRUE(c.db->Build().ok());
  return c;
}

// Fold i % 3: every class has two meshes in each fold.
std::vector<int> ThreeFolds(std::size_t n) {
  std::vector<int> f;
  for (std::size_t i = 0; i < n; ++i) f.push_back(static_cast<int>((i / kClasses) % 3));
  return f;
}

const std::vector<std::string> kMethods = {"pds", "pds-exhaustive", "pds-maxrank64-f4", "ghsd", "local-l2@1"};

// One collection for every test (CrossValidate only reads): describing it is most of the time.
class DatabaseCrossValidationTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new testing::TempDir;
    collection_ = new Collection(MakeCollection(dir_->File("db")));
  }
  static void TearDownTestSuite() {
    delete collection_;
    delete dir_;
  }
  static const Collection& C() { return *collection_; }

 private:
  static testing::TempDir* dir_;
  static Collection* collection_;
};
testing::TempDir* DatabaseCrossValidationTest::dir_ = nullptr;
Collection* DatabaseCrossValidationTest::collection_ = nullptr;

TEST_F(DatabaseCrossValidationTest, NothingHeldOutUnderTheStoredClassesIsTheStoredLeaveOneOut) {
  const Collection& c = C();
  const CrossValidationResult r = CrossValidate(*c.db, c.ids, c.classes, kMethods, {}).value();
  EXPECT_EQ(r.folds, 0);
  const std::size_t n = c.ids.size();
  for (std::size_t m = 0; m < kMethods.size(); ++m) {
    const std::vector<float> matrix = DistanceMatrix(*c.db, c.ids, kMethods[m]).value();
    for (std::size_t q = 0; q < n; ++q) {
      std::vector<int> want;
      for (std::size_t t = 0; t < n; ++t) {
        if (t != q) want.push_back(static_cast<int>(t));
      }
      std::stable_sort(want.begin(), want.end(), [&](int a, int b) {
        return matrix[q * n + static_cast<std::size_t>(a)] < matrix[q * n + static_cast<std::size_t>(b)];
      });
      EXPECT_EQ(r.ranked[m][q], want) << kMethods[m] << " query " << q;
    }
  }
}

TEST_F(DatabaseCrossValidationTest, HeldOutQueriesRankExactlyTheOtherFolds) {
  const Collection& c = C();
  CrossValidationOptions o;
  o.fold_of = ThreeFolds(c.ids.size());
  std::vector<std::uint64_t> progress;
  o.progress = [&](std::uint64_t done, std::uint64_t total) {
    progress.push_back(done * 100 + total);
    return true;
  };
  const CrossValidationResult r = CrossValidate(*c.db, c.ids, c.classes, kMethods, o).value();
  EXPECT_EQ(r.folds, 3);
  EXPECT_EQ(progress, (std::vector<std::uint64_t>{103, 203, 303}));
  for (std::size_t m = 0; m < kMethods.size(); ++m) {
    for (std::size_t q = 0; q < c.ids.size(); ++q) {
      std::set<int> want;
      for (std::size_t t = 0; t < c.ids.size(); ++t) {
        if (o.fold_of[t] != o.fold_of[q]) want.insert(static_cast<int>(t));
      }
      const std::vector<int>& list = r.ranked[m][q];
      EXPECT_EQ(list.size(), want.size());
      EXPECT_EQ(std::set<int>(list.begin(), list.end()), want) << kMethods[m] << " query " << q;
    }
  }
  // The store is unchanged: the stored leave-one-out is what it was.
  EXPECT_TRUE(c.db->GetDistinctionInfo().value().complete);
  // A cancelled run says so.
  o.progress = [](std::uint64_t, std::uint64_t) { return false; };
  EXPECT_TRUE(CrossValidate(*c.db, c.ids, c.classes, {"pds"}, o).status().IsCancelled());
}

// A held-out query's RTDs are measured as a query from a file's (MeasureNewQueryRtds): a sample
// that reaches every training mesh ranks exactly as every mesh does, a small one differently.
TEST_F(DatabaseCrossValidationTest, HeldOutQueriesSampleTheirRtdsAsAQueryFromAFileDoes) {
  const Collection& c = C();
  CrossValidationOptions o;
  o.fold_of = ThreeFolds(c.ids.size());
  const CrossValidationResult r =
      CrossValidate(*c.db, c.ids, c.classes, {"pds-exhaustive", "pds-exhaustive-rtd100000", "pds-exhaustive-rtd1-c2"}, o)
          .value();
  EXPECT_EQ(r.ranked[1], r.ranked[0]);
  EXPECT_NE(r.ranked[2], r.ranked[0]);
}

// The lists of fold 0's queries, by mesh id, for every method.
std::vector<std::vector<std::vector<MeshId>>> FoldLists(const CrossValidationResult& r, const std::vector<MeshId>& ids,
                                                        const std::vector<int>& fold_of, int fold) {
  std::vector<std::vector<std::vector<MeshId>>> out(r.ranked.size());
  for (std::size_t m = 0; m < r.ranked.size(); ++m) {
    for (std::size_t q = 0; q < ids.size(); ++q) {
      if (!fold_of.empty() && fold_of[q] != fold) continue;
      std::vector<MeshId> list;
      for (int t : r.ranked[m][q]) list.push_back(ids[static_cast<std::size_t>(t)]);
      out[m].push_back(list);
    }
  }
  return out;
}

TEST_F(DatabaseCrossValidationTest, HeldOutLabelsNeverReachTheDistinctionAPlantedLeakIsCaught) {
  const Collection& c = C();
  const std::vector<int> folds = ThreeFolds(c.ids.size());
  // Every fold-0 mesh relabelled, each to a class of its own.
  std::vector<std::string> relabelled = c.classes;
  for (std::size_t i = 0; i < c.ids.size(); ++i) {
    if (folds[i] == 0) relabelled[i] = "x" + std::to_string(i);
  }
  CrossValidationOptions held;
  held.fold_of = folds;
  const std::vector<std::string> methods = {"pds", "pds-exhaustive"};
  const auto before = FoldLists(CrossValidate(*c.db, c.ids, c.classes, methods, held).value(), c.ids, folds, 0);
  const auto after = FoldLists(CrossValidate(*c.db, c.ids, relabelled, methods, held).value(), c.ids, folds, 0);
  EXPECT_EQ(before, after) << "a held-out label changed its fold's lists: it reached the distinction";

  // The planted leak: the same comparison with the fold's labels in the distinction (nothing
  // held out) sees the relabelling, so the check above can fail.
  const CrossValidationOptions leak;
  const auto leaky_before = FoldLists(CrossValidate(*c.db, c.ids, c.classes, methods, leak).value(), c.ids, {}, 0);
  const auto leaky_after = FoldLists(CrossValidate(*c.db, c.ids, relabelled, methods, leak).value(), c.ids, {}, 0);
  EXPECT_NE(leaky_before, leaky_after);
}

TEST_F(DatabaseCrossValidationTest, HeldOutGeometryNeverReachesTheDistinction) {
  // A held-out mesh takes no part in its fold's lists, scores or likelihood models: with one of
  // fold 0's meshes left out of the evaluation altogether, the other fold-0 queries' lists are
  // the same.
  const Collection& c = C();
  const std::vector<int> folds = ThreeFolds(c.ids.size());
  CrossValidationOptions all;
  all.fold_of = folds;
  const CrossValidationResult full = CrossValidate(*c.db, c.ids, c.classes, {"pds-exhaustive"}, all).value();
  const std::size_t dropped = 0;  // in fold 0
  ASSERT_EQ(folds[dropped], 0);
  std::vector<MeshId> ids;
  std::vector<std::string> classes;
  CrossValidationOptions fewer;
  for (std::size_t i = 0; i < c.ids.size(); ++i) {
    if (i == dropped) continue;
    ids.push_back(c.ids[i]);
    classes.push_back(c.classes[i]);
    fewer.fold_of.push_back(folds[i]);
  }
  const CrossValidationResult part = CrossValidate(*c.db, ids, classes, {"pds-exhaustive"}, fewer).value();
  std::vector<std::vector<MeshId>> a, b;
  for (std::size_t q = 0; q < c.ids.size(); ++q) {
    if (folds[q] != 0 || q == dropped) continue;
    std::vector<MeshId> list;
    for (int t : full.ranked[0][q]) list.push_back(c.ids[static_cast<std::size_t>(t)]);
    a.push_back(list);
  }
  for (std::size_t q = 0; q < ids.size(); ++q) {
    if (fewer.fold_of[q] != 0) continue;
    std::vector<MeshId> list;
    for (int t : part.ranked[0][q]) list.push_back(ids[static_cast<std::size_t>(t)]);
    b.push_back(list);
  }
  EXPECT_EQ(a, b);
}

// A method names its descriptor: -hsd is the evaluation on HSD, -fsd the evaluation on FSD
// (distinction computed on each), list for list; each ranks exactly the other folds.
TEST_F(DatabaseCrossValidationTest, MethodsNameTheirDescriptor) {
  const Collection& c = C();
  for (const bool held_out : {false, true}) {
    CrossValidationOptions o;
    if (held_out) o.fold_of = ThreeFolds(c.ids.size());
    CrossValidationOptions oh = o;
    oh.build.descriptor = DescriptorType::kHsd;
    const CrossValidationResult hsd = CrossValidate(*c.db, c.ids, c.classes, {"pds"}, oh).value();
    CrossValidationOptions of = o;
    of.build.descriptor = DescriptorType::kFsd;
    const CrossValidationResult fsd = CrossValidate(*c.db, c.ids, c.classes, {"pds"}, of).value();
    const CrossValidationResult named = CrossValidate(*c.db, c.ids, c.classes, {"pds-fsd", "pds-hsd"}, o).value();
    EXPECT_EQ(named.ranked[0], fsd.ranked[0]);
    EXPECT_EQ(named.ranked[1], hsd.ranked[0]);
    EXPECT_NE(fsd.ranked[0], hsd.ranked[0]) << "the descriptors rank differently";
    for (std::size_t q = 0; q < c.ids.size(); ++q) {
      std::set<int> want;
      for (std::size_t t = 0; t < c.ids.size(); ++t) {
        if (t != q && (!held_out || o.fold_of[t] != o.fold_of[q])) want.insert(static_cast<int>(t));
      }
      for (std::size_t m : {0u, 1u}) {
        const std::vector<int>& list = named.ranked[m][q];
        EXPECT_EQ(list.size(), want.size());
        EXPECT_EQ(std::set<int>(list.begin(), list.end()), want) << "query " << q;
      }
    }
  }
  // The stored distinction is one descriptor's (the first build's default): a matrix over the
  // other needs distinction computed in memory.
  const DescriptorType stored = c.db->GetDistinctionInfo().value().descriptor;
  EXPECT_EQ(stored, kDefaultDescriptor);
  const bool fsd_stored = stored == DescriptorType::kFsd;
  EXPECT_TRUE(DistanceMatrix(*c.db, c.ids, fsd_stored ? "pds-fsd" : "pds-hsd").ok());
  EXPECT_TRUE(DistanceMatrix(*c.db, c.ids, fsd_stored ? "pds-hsd" : "pds-fsd").status().IsFailedPrecondition());
  // Distinction is computed on HSD or FSD, in an evaluation too.
  CrossValidationOptions sd;
  sd.build.descriptor = DescriptorType::kSd;
  EXPECT_TRUE(CrossValidate(*c.db, c.ids, c.classes, {"pds"}, sd).status().IsInvalidArgument());
}

// The lists of fold 0's queries by a matrix of the stored search (pds-exhaustive ranks each
// target on its own, so a subset of targets ranks as the whole does), restricted to fold 0.
std::vector<std::vector<MeshId>> WithinFoldFromMatrix(const Database& db, const std::vector<MeshId>& ids,
                                                      const std::vector<int>& folds) {
  const std::size_t n = ids.size();
  const std::vector<float> matrix = DistanceMatrix(db, ids, "pds-exhaustive").value();
  std::vector<std::vector<MeshId>> out;
  for (std::size_t q = 0; q < n; ++q) {
    if (folds[q] != 0) continue;
    std::vector<std::size_t> want;
    for (std::size_t t = 0; t < n; ++t) {
      if (t != q && folds[t] == 0) want.push_back(t);
    }
    std::stable_sort(want.begin(), want.end(),
                     [&](std::size_t a, std::size_t b) { return matrix[q * n + a] < matrix[q * n + b]; });
    out.emplace_back();
    for (std::size_t t : want) out.back().push_back(ids[t]);
  }
  return out;
}

// Issue 36 item 5(b): a fold queried among itself ranks exactly as a database holding it does,
// queried by id within the fold: unlabeled beside the other folds' labels (the oracle: a copy
// of the collection with fold 0 unclassified, built), or with every label (the stored build).
TEST_F(DatabaseCrossValidationTest, FoldsQueriedAmongThemselvesRankAsTheDatabaseHoldingThem) {
  const Collection& c = C();
  const std::vector<int> folds = ThreeFolds(c.ids.size());
  CrossValidationOptions o;
  o.fold_of = folds;
  o.protocol = FoldProtocol::kLabeledFold;
  const CrossValidationResult labeled = CrossValidate(*c.db, c.ids, c.classes, {"pds-exhaustive"}, o).value();
  EXPECT_EQ(FoldLists(labeled, c.ids, folds, 0)[0], WithinFoldFromMatrix(*c.db, c.ids, folds));

  o.protocol = FoldProtocol::kUnlabeledFold;
  const CrossValidationResult unlabeled =
      CrossValidate(*c.db, c.ids, c.classes, {"pds-exhaustive", "ghsd", "pds"}, o).value();
  testing::TempDir dir;
  const Collection copy = MakeCollection(dir.File("copy"));
  for (std::size_t i = 0; i < copy.ids.size(); ++i) {
    if (folds[i] == 0) ASSERT_OK(copy.db->SetClass(copy.ids[i], "", {}));
  }
  ASSERT_TRUE(copy.db->Build().ok());
  EXPECT_EQ(FoldLists(unlabeled, c.ids, folds, 0)[0], WithinFoldFromMatrix(*copy.db, copy.ids, folds));
  // The unlabeled fold is measured against the classes the build predicted for its meshes:
  // where every prediction is the true class, the fold ranks as when labeled, and where one is
  // not, differently.
  bool predicted_right = true;
  for (std::size_t i = 0; i < copy.ids.size(); ++i) {
    if (folds[i] != 0) continue;
    const std::string predicted = copy.db->GetDistinction(copy.ids[i]).value().distinction_class;
    EXPECT_FALSE(predicted.empty()) << "mesh " << i;
    predicted_right = predicted_right && predicted == copy.classes[i];
  }
  if (predicted_right) {
    EXPECT_EQ(FoldLists(unlabeled, c.ids, folds, 0)[0], FoldLists(labeled, c.ids, folds, 0)[0]);
  } else {
    EXPECT_NE(FoldLists(unlabeled, c.ids, folds, 0)[0], FoldLists(labeled, c.ids, folds, 0)[0]);
  }
  // Exact mode predicts nothing: there the fold's labels are what tells the protocols apart.
  CrossValidationOptions exact = o;
  exact.build.mode = BuildMode::kExact;
  exact.protocol = FoldProtocol::kLabeledFold;
  const CrossValidationResult exact_labeled = CrossValidate(*c.db, c.ids, c.classes, {"pds-exhaustive"}, exact).value();
  exact.protocol = FoldProtocol::kUnlabeledFold;
  const CrossValidationResult exact_unlabeled =
      CrossValidate(*c.db, c.ids, c.classes, {"pds-exhaustive"}, exact).value();
  EXPECT_NE(FoldLists(exact_unlabeled, c.ids, folds, 0)[0], FoldLists(exact_labeled, c.ids, folds, 0)[0])
      << "the fold's labels changed nothing: the oracle could not tell the protocols apart";
  // Every query ranks exactly its own fold's other meshes, global methods too.
  for (std::size_t m = 0; m < 3; ++m) {
    for (std::size_t q = 0; q < c.ids.size(); ++q) {
      std::set<int> want;
      for (std::size_t t = 0; t < c.ids.size(); ++t) {
        if (t != q && folds[t] == folds[q]) want.insert(static_cast<int>(t));
      }
      const std::vector<int>& list = unlabeled.ranked[m][q];
      EXPECT_EQ(std::set<int>(list.begin(), list.end()), want) << "method " << m << " query " << q;
      EXPECT_EQ(list.size(), want.size());
    }
  }
  // With every label hidden the fold protocol is the unsupervised database's.
  o.protocol = FoldProtocol::kLabeledFold;
  o.hide_labels = true;
  EXPECT_TRUE(CrossValidate(*c.db, c.ids, c.classes, {"pds"}, o).ok());
  o.protocol = FoldProtocol::kUnlabeledFold;
  EXPECT_TRUE(CrossValidate(*c.db, c.ids, c.classes, {"pds"}, o).status().IsInvalidArgument());
  o.protocol = FoldProtocol::kHeldOut;
  EXPECT_TRUE(CrossValidate(*c.db, c.ids, c.classes, {"pds"}, o).status().IsInvalidArgument());
  // A protocol needs folds; the names round-trip.
  CrossValidationOptions loo;
  loo.protocol = FoldProtocol::kUnlabeledFold;
  EXPECT_TRUE(CrossValidate(*c.db, c.ids, c.classes, {"pds"}, loo).status().IsInvalidArgument());
  for (FoldProtocol p : {FoldProtocol::kHeldOut, FoldProtocol::kUnlabeledFold, FoldProtocol::kLabeledFold}) {
    EXPECT_EQ(ParseFoldProtocol(FoldProtocolName(p)).value(), p);
  }
  EXPECT_TRUE(ParseFoldProtocol("bogus").status().IsInvalidArgument());
}

TEST_F(DatabaseCrossValidationTest, BadRequestsAreRefusedClearly) {
  const Collection& c = C();
  CrossValidationOptions o;
  o.fold_of = ThreeFolds(c.ids.size());
  EXPECT_TRUE(CrossValidate(*c.db, c.ids, c.classes, {"local-l2-distinct"}, o).status().IsInvalidArgument());
  EXPECT_TRUE(CrossValidate(*c.db, c.ids, c.classes, {"local-l2-random"}, o).status().IsInvalidArgument());
  EXPECT_TRUE(CrossValidate(*c.db, c.ids, c.classes, {"bogus"}, o).status().IsInvalidArgument());
  EXPECT_TRUE(CrossValidate(*c.db, c.ids, {"a"}, {"pds"}, o).status().IsInvalidArgument());
  std::vector<MeshId> twice = c.ids;
  twice.back() = twice.front();
  EXPECT_TRUE(CrossValidate(*c.db, twice, c.classes, {"pds"}, o).status().IsInvalidArgument());
  CrossValidationOptions one;
  one.fold_of.assign(c.ids.size(), 0);
  EXPECT_TRUE(CrossValidate(*c.db, c.ids, c.classes, {"pds"}, one).status().IsInvalidArgument());
  std::vector<MeshId> unknown = c.ids;
  unknown.back() = 99999;
  EXPECT_TRUE(CrossValidate(*c.db, unknown, c.classes, {"pds"}, o).status().IsNotFound());
}

}  // namespace
}  // namespace shapedb
