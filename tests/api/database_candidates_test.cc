// The candidate stage of queries (issue 17): with candidates for every target it is the
// exhaustive search, bit for bit (queries and the evaluation's matrices); with an exact index
// it does not lose the exhaustive search's best match on random collections; a stored mesh's
// own file still finds it first when only a few targets are searched.
#include <gtest/gtest.h>

#include "tests/test_util.h"

namespace shapedb {
namespace {

// A built collection of `per_class` meshes of each of 6 classes.
std::unique_ptr<Database> Collection(const std::string& path, std::uint64_t seed, int per_class) {
  std::unique_ptr<Database> db = Database::Open(path, testing::FastOptions()).value();
  const std::vector<std::string> classes = ProceduralClasses(6);
  for (int i = 0; i < per_class * 6; ++i) {
    const std::string& cls = classes[static_cast<std::size_t>(i) % classes.size()];
    EXPECT_TRUE(db->Insert(GenerateShape(cls, seed * 1000 + static_cast<std::uint64_t>(i)).value(),
                           {.name = "m" + std::to_string(i), .class_name = cls, .create_class = true})
                    .ok());
  }
  EXPECT_TRUE(db->Build().ok());
  return db;
}

void ExpectSameResult(const QueryResult& a, const QueryResult& b) {
  ASSERT_EQ(a.matches.size(), b.matches.size());
  for (std::size_t i = 0; i < a.matches.size(); ++i) {
    EXPECT_EQ(a.matches[i].id, b.matches[i].id) << "rank " << i;
    EXPECT_EQ(a.matches[i].cost, b.matches[i].cost) << "rank " << i;
    EXPECT_EQ(a.matches[i].matched, b.matches[i].matched) << "rank " << i;
    ASSERT_EQ(a.matches[i].pairs.size(), b.matches[i].pairs.size());
    for (std::size_t p = 0; p < a.matches[i].pairs.size(); ++p) {
      EXPECT_EQ(a.matches[i].pairs[p].query_point, b.matches[i].pairs[p].query_point);
      EXPECT_EQ(a.matches[i].pairs[p].target_point, b.matches[i].pairs[p].target_point);
      EXPECT_EQ(a.matches[i].pairs[p].cost, b.matches[i].pairs[p].cost);
    }
  }
}

TEST(DatabaseCandidatesTest, CandidatesForEveryTargetAreTheExhaustiveSearch) {
  testing::TempDir dir;
  std::unique_ptr<Database> db = Collection(dir.File("db"), 1, 4);
  QueryOptions exhaustive, all;
  exhaustive.exhaustive = true;
  exhaustive.top = all.top = 24;
  exhaustive.pairs = all.pairs = true;
  all.candidates = 24;  // the targets of a query by id: 23
  std::vector<MeshId> ids;
  for (const MeshInfo& m : db->List().value()) {
    ids.push_back(m.id);
    const QueryResult a = db->QueryById(m.id, exhaustive).value(), b = db->QueryById(m.id, all).value();
    EXPECT_EQ(a.candidates, 23u);
    EXPECT_EQ(b.candidates, 23u);
    EXPECT_LE(a.searched, 23u);
    ExpectSameResult(a, b);
  }
  EXPECT_EQ(DistanceMatrix(*db, ids, "pds-exhaustive").value(), DistanceMatrix(*db, ids, "pds-c24").value());
  // Fewer candidates search fewer targets, and the matrix still ranks every other mesh once.
  QueryOptions few;
  few.candidates = 5;
  EXPECT_LE(db->QueryById(ids.front(), few).value().candidates, 5u);
  const std::vector<float> m = DistanceMatrix(*db, ids, "pds-c5").value();
  for (std::size_t q = 0; q < ids.size(); ++q) {
    std::vector<float> row(m.begin() + static_cast<std::ptrdiff_t>(q * ids.size()),
                           m.begin() + static_cast<std::ptrdiff_t>((q + 1) * ids.size()));
    std::sort(row.begin(), row.end());
    for (std::size_t i = 0; i < row.size(); ++i) EXPECT_EQ(row[i], static_cast<float>(i)) << "row " << q;
  }
}

// Random collections, the index exact (every group probed), a third of the targets proposed:
// the best match of the candidate search is the exhaustive search's, for every query. (A
// property of the votes measured, not proven: with a fifth of the targets proposed, 2 of 150
// such queries lost it; on the PSB training set, 96 candidates of 903 lost none.)
TEST(DatabaseCandidatesTest, WithAnExactIndexTheExhaustiveBestMatchIsNeverLost) {
  int queries = 0;
  for (std::uint64_t seed : {2u, 3u, 5u}) {
    testing::TempDir dir;
    std::unique_ptr<Database> db = Collection(dir.File("db"), seed, 5);
    QueryOptions exhaustive, candidates;
    exhaustive.exhaustive = true;
    exhaustive.top = candidates.top = 1;
    candidates.candidates = 10;  // of 29 targets
    candidates.candidate_probes = 0;
    for (const MeshInfo& m : db->List().value()) {
      const QueryResult a = db->QueryById(m.id, exhaustive).value(), b = db->QueryById(m.id, candidates).value();
      ASSERT_EQ(b.candidates, 10u);
      ASSERT_FALSE(a.matches.empty());
      ASSERT_FALSE(b.matches.empty());
      EXPECT_EQ(a.matches.front().id, b.matches.front().id) << "seed " << seed << " query " << m.name;
      ++queries;
    }
  }
  EXPECT_EQ(queries, 90);
}

TEST(DatabaseCandidatesTest, AnInsertedMeshsOwnFileFindsItFirstAmongFewCandidates) {
  testing::TempDir dir;
  std::unique_ptr<Database> db = Collection(dir.File("db"), 5, 5);
  QueryOptions few;
  few.candidates = 4;
  for (const char* cls : {"chair", "lamp", "mug"}) {
    const std::string file = dir.File(std::string(cls) + ".off");
    ASSERT_OK(WriteMeshFile(file, GenerateShape(cls, 4242).value()));
    const MeshId id = db->InsertFile(file, {.class_name = cls, .create_class = true}).value();
    const QueryResult r = db->QueryFile(file, few).value();
    EXPECT_LE(r.candidates, 4u);
    ASSERT_FALSE(r.matches.empty());
    EXPECT_EQ(r.matches.front().id, id) << cls;
  }
}

}  // namespace
}  // namespace shapedb
