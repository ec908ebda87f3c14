// Readers on snapshots while a writer inserts and removes: every read sees one committed
// state, and nobody waits for the writer.
#include <atomic>
#include <thread>

#include <gtest/gtest.h>

#include "tests/test_util.h"

namespace shapedb {
namespace {

TEST(DatabaseConcurrencyTest, ReadersSeeConsistentSnapshotsWhileAWriterWorks) {
  testing::TempDir dir;
  std::unique_ptr<Database> db = Database::Open(dir.File("db"), testing::FastOptions()).value();
  // Mesh i is always GenerateShape(class i % 8, seed i), so readers know its vertex count.
  const std::vector<std::string> classes = ProceduralClasses();
  std::vector<Mesh> meshes;
  for (int i = 0; i < 64; ++i)
    meshes.push_back(GenerateShape(classes[static_cast<std::size_t>(i) % 8], static_cast<std::uint64_t>(i)).value());

  std::atomic<bool> done{false};
  std::atomic<int> reads{0}, failures{0};
  std::vector<std::thread> readers;
  for (int r = 0; r < 3; ++r) {
    readers.emplace_back([&, r] {
      while (!done.load()) {
        if (r == 0) {
          // A full consistency check on one snapshot must pass at every moment.
          CheckReport report;
          const Status s = db->Check(&report);
          if (!s.ok()) {
            ++failures;
            ADD_FAILURE() << s.ToString();
          }
        } else {
          Result<std::vector<MeshInfo>> all = db->List();
          if (!all.ok()) {
            ++failures;
            continue;
          }
          MeshId last = 0;
          for (const MeshInfo& m : *all) {
            if (m.id <= last) ++failures;
            last = m.id;
            const int index = std::stoi(m.name.substr(1));
            if (m.vertex_count != static_cast<std::uint64_t>(meshes[static_cast<std::size_t>(index)].V.rows()))
              ++failures;
            Result<Mesh> g = db->GetGeometry(m.id);
            // Removed since the listing: fine. Present: must be whole.
            if (g.ok() && g->V.rows() != meshes[static_cast<std::size_t>(index)].V.rows()) ++failures;
            if (!g.ok() && !g.status().IsNotFound()) ++failures;
          }
        }
        ++reads;
      }
    });
  }
  std::vector<MeshId> live;
  for (int i = 0; i < 64; ++i) {
    const MeshId id =
        db->Insert(meshes[static_cast<std::size_t>(i)],
                   {.name = "m" + std::to_string(i), .class_name = classes[static_cast<std::size_t>(i) % 8], .create_class = true})
            .value();
    live.push_back(id);
    if (i % 3 == 2) {
      ASSERT_OK(db->Remove(live.front()));
      live.erase(live.begin());
    }
    if (i % 5 == 4) ASSERT_OK(db->SetClass(live.back(), "other", {.create_class = true}));
  }
  done = true;
  for (auto& t : readers) t.join();
  EXPECT_EQ(failures.load(), 0);
  EXPECT_GT(reads.load(), 3);
  EXPECT_OK(db->Check());
}

}  // namespace
}  // namespace shapedb
