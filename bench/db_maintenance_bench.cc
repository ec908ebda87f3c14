// Maintained distinction end to end (SPEC 3, dissertation Figure 6.3) on a database built with
// `shapedb build --mode maintained [--truncation R]`: 50 held-back classified meshes are removed,
// then each is inserted back into the others and removed again through the Database API.
// Prints the rebuild of the in-memory lists at the first write after opening,
// and per insert and per remove the median and p90 time under the writer lock (maintenance of
// every scale plus the atomic store write; descriptor computation excluded), the fraction of
// the database's descriptors whose stored R-list the insert changed, and the distinction
// records it rewrote. The held-back meshes are inserted again at the end (with new ids).
//
// With --each 1 every insert and remove is printed too (seconds; in memory, records, store).
// Then the inserts by the size of the class they enter (its classified meshes with the new
// one): median seconds and records rewritten per band of sizes; a database classified
// coarsely (the PSB's coarse1/2/3 classifications) has classes of hundreds.
//
//   build/bench/bench_db_maintenance --db DB [--held 50] [--seed 2006] [--each 0|1]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "api/database_impl.h"
#include "bench/bench_util.h"
#include "engine/common/random.h"
#include "shapedb/shapedb.h"

namespace {

using shapedb::bench::Fail;
using shapedb::bench::Quantile;

}  // namespace

int main(int argc, char** argv) {
  std::string path = ".data/psb-maintained.db";
  int held = 50;
  std::uint64_t seed = 2006;
  bool each = false;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i];
    if (a == "--db") path = argv[i + 1];
    if (a == "--held") held = std::stoi(argv[i + 1]);
    if (a == "--seed") seed = std::stoull(argv[i + 1]);
    if (a == "--each") each = std::string(argv[i + 1]) != "0";
  }
  shapedb::Options o;
  o.create_if_missing = false;
  auto opened = shapedb::Database::Open(path, o);
  if (!opened.ok()) return Fail(opened.status());
  shapedb::Database* db = opened->get();  // calls through the public interface (its defaults)
  auto* impl = dynamic_cast<shapedb::DatabaseImpl*>(db);
  const shapedb::DistinctionInfo info = db->GetDistinctionInfo().value();
  if (!info.maintained || !info.complete) {
    std::fprintf(stderr, "%s is not maintained (run: shapedb --db %s build --mode maintained)\n", path.c_str(),
                 path.c_str());
    return 1;
  }
  struct Held {
    std::string name, cls;
    shapedb::Mesh mesh;
  };
  std::vector<shapedb::MeshInfo> classified;
  for (const shapedb::MeshInfo& m : db->List().value()) {
    if (!m.class_name.empty()) classified.push_back(m);
  }
  shapedb::engine::Rng rng(seed);
  for (std::size_t i = classified.size(); i > 1; --i) {
    std::swap(classified[i - 1],
              classified[static_cast<std::size_t>(rng.UniformInt(0, static_cast<std::int64_t>(i) - 1))]);
  }
  held = std::min<int>(held, static_cast<int>(classified.size()) - 2);
  std::vector<Held> back;
  for (int i = 0; i < held; ++i) {
    const shapedb::MeshInfo& m = classified[static_cast<std::size_t>(i)];
    back.push_back({m.name, m.class_name, db->GetGeometry(m.id).value()});
  }
  const std::size_t scales = db->descriptor_config().scales.size();
  const auto points = static_cast<std::size_t>(db->descriptor_config().points);
  std::printf("%s: %zu classified meshes, R = %d, %zu scales x %zu points; %d held back\n", path.c_str(),
              classified.size(), info.truncation, scales, points, held);
  std::vector<double> t_first_removes;
  for (int i = 0; i < held; ++i) {
    if (shapedb::Status s = db->Remove(classified[static_cast<std::size_t>(i)].id); !s.ok()) return Fail(s);
    if (i == 0) {
      std::printf("first write after open: in-memory R-lists rebuilt from the store in %.1f s\n",
                  db->GetDistinctionInfo().value().load_seconds);
    } else {
      t_first_removes.push_back(impl->TEST_last_write().seconds);
    }
  }
  const double others =
      static_cast<double>(classified.size() - static_cast<std::size_t>(held)) * static_cast<double>(points * scales);
  std::vector<double> t_ins, t_rem, changed, records, maintain, encode, commit, mbytes, rem_maintain, rem_encode,
      rem_commit;
  // Classified meshes per class while the held-back ones are out.
  std::map<std::string, int> class_size;
  for (std::size_t i = static_cast<std::size_t>(held); i < classified.size(); ++i) ++class_size[classified[i].class_name];
  std::vector<int> sizes;  // of the class each insert entered, the new mesh included
  for (const Held& h : back) {
    shapedb::InsertOptions io;
    io.name = h.name;
    io.class_name = h.cls;
    shapedb::Result<shapedb::MeshId> id = db->Insert(h.mesh, io);
    if (!id.ok()) return Fail(id.status());
    const shapedb::WriteStats w = impl->TEST_last_write();
    sizes.push_back(class_size[h.cls] + 1);
    t_ins.push_back(w.seconds);
    changed.push_back(100.0 * static_cast<double>(w.lists_changed - points * scales) / others);
    records.push_back(static_cast<double>(w.records_written));
    maintain.push_back(w.maintain_seconds);
    encode.push_back(w.records_seconds);
    commit.push_back(w.commit_seconds);
    mbytes.push_back(static_cast<double>(w.batch_bytes) / 1e6);
    if (shapedb::Status s = db->Remove(*id); !s.ok()) return Fail(s);
    const shapedb::WriteStats r = impl->TEST_last_write();
    t_rem.push_back(r.seconds);
    rem_maintain.push_back(r.maintain_seconds);
    rem_encode.push_back(r.records_seconds);
    rem_commit.push_back(r.commit_seconds);
    if (each) {
      std::printf(
          "  %-12s class of %4d: insert %.3f s (%.3f + %.3f + %.3f), lists changed %.2f%%, %.0f records, %.1f MB; "
          "remove %.3f s (%.3f + %.3f + %.3f)\n",
          h.name.c_str(), sizes.back(), w.seconds, w.maintain_seconds, w.records_seconds, w.commit_seconds,
          changed.back(), records.back(), mbytes.back(), r.seconds, r.maintain_seconds, r.records_seconds,
          r.commit_seconds);
    }
    std::fflush(stdout);
  }
  std::printf(
      "insert: median %.3f s, p90 %.3f s; R-lists changed median %.2f%%, p90 %.2f%% of the other meshes' descriptors; "
      "distinction records rewritten median %.0f\n",
      Quantile(t_ins, 0.5), Quantile(t_ins, 0.9), Quantile(changed, 0.5), Quantile(changed, 0.9),
      Quantile(records, 0.5));
  std::printf("remove: median %.3f s, p90 %.3f s (removes from the full database: median %.3f s)\n",
              Quantile(t_rem, 0.5), Quantile(t_rem, 0.9), Quantile(t_first_removes, 0.5));
  std::printf(
      "insert parts, median s: lists and scores in memory %.3f, records computed and compared %.3f, store write %.3f; "
      "batch %.1f MB\n",
      Quantile(maintain, 0.5), Quantile(encode, 0.5), Quantile(commit, 0.5), Quantile(mbytes, 0.5));
  std::printf(
      "remove parts, median s: lists and scores in memory %.3f, records computed and compared %.3f, store write %.3f\n",
      Quantile(rem_maintain, 0.5), Quantile(rem_encode, 0.5), Quantile(rem_commit, 0.5));
  std::printf("insert by the size of the class it enters: %-11s %7s %9s %9s %9s\n", "class size", "inserts",
              "median s", "p90 s", "records");
  for (const auto& [lo, hi] : std::vector<std::pair<int, int>>{{1, 15}, {16, 63}, {64, 255}, {256, 1 << 30}}) {
    std::vector<double> t, rec;
    for (std::size_t i = 0; i < sizes.size(); ++i) {
      if (sizes[i] < lo || sizes[i] > hi) continue;
      t.push_back(t_ins[i]);
      rec.push_back(records[i]);
    }
    if (t.empty()) continue;
    const std::string band = hi > (1 << 29) ? std::to_string(lo) + "+" : std::to_string(lo) + "-" + std::to_string(hi);
    std::printf("%48s %-11s %7zu %9.3f %9.3f %9.0f\n", "", band.c_str(), t.size(), Quantile(t, 0.5), Quantile(t, 0.9),
                Quantile(rec, 0.5));
  }
  for (const Held& h : back) {
    shapedb::InsertOptions io;
    io.name = h.name;
    io.class_name = h.cls;
    if (shapedb::Result<shapedb::MeshId> id = db->Insert(h.mesh, io); !id.ok()) return Fail(id.status());
  }
  return 0;
}
