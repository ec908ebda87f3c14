// Exact R-list maintenance on one scale's compressed HSD descriptors of a built database
// (dissertation §6.2, Figure 6.3): the classified meshes minus 50 held back are loaded at once
// (BuildAll: cover tree, and exact lists from blocked matrix products), then each held-back mesh is inserted and
// removed again. Prints, per R, the median and p90 time per insert and per remove (in memory: descriptor computation
// and the store write excluded), the fraction of the database's descriptors whose R-list (first R entries) the insert
// changed, and the fraction rescored (lists changed, or their class grew).
//
// Lists an insert enters are found by a blocked product over all descriptors ("scan", the
// default) or by the cover tree's reverse-range search ("tree"); both run by default.
//
//   build/bench/bench_maintenance --db .data/psb.db [--scale 1.0] [--r 16,32,128] [--held 50]
//                                 [--candidates scan|tree|both]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "bench/bench_util.h"
#include "engine/common/random.h"
#include "index/rlist_maintainer.h"
#include "shapedb/shapedb.h"

namespace {

using shapedb::bench::Clock;
using shapedb::bench::Quantile;
using shapedb::bench::Since;

}  // namespace

int main(int argc, char** argv) {
  std::string path = ".data/psb.db", rs = "16,32,128";
  double scale = 1.0;
  int held = 50;
  std::string candidates = "both";  // scan, tree or both (one after the other, same run)
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i];
    if (a == "--db") path = argv[i + 1];
    if (a == "--scale") scale = std::stod(argv[i + 1]);
    if (a == "--r") rs = argv[i + 1];
    if (a == "--held") held = std::stoi(argv[i + 1]);
    if (a == "--candidates") candidates = argv[i + 1];
  }
  shapedb::Options o;
  o.create_if_missing = false;
  auto db = shapedb::Database::Open(path, o);
  if (!db.ok()) {
    std::fprintf(stderr, "%s\n", db.status().ToString().c_str());
    return 1;
  }
  const std::vector<double> scales = (*db)->descriptor_config().scales;
  const auto k = static_cast<std::size_t>(std::find(scales.begin(), scales.end(), scale) - scales.begin());
  if (k == scales.size()) {
    std::fprintf(stderr, "the database has no scale %g\n", scale);
    return 1;
  }
  struct M {
    std::uint64_t id;
    int class_id;
    std::vector<float> rows;
  };
  std::vector<M> meshes;
  std::map<std::string, int> classes;
  int d = 0;
  for (const shapedb::MeshInfo& m : (*db)->List().value()) {
    if (m.class_name.empty()) continue;
    const shapedb::StoredDescriptors s = (*db)->GetDescriptors(m.id).value();
    const shapedb::DescriptorMatrix& c = s.compressed[static_cast<int>(shapedb::DescriptorType::kHsd)][k];
    if (c.size() == 0) {
      std::fprintf(stderr, "mesh %s has no compressed descriptors (run shapedb build)\n", m.name.c_str());
      return 1;
    }
    d = static_cast<int>(c.cols());
    M x{m.id, classes.emplace(m.class_name, static_cast<int>(classes.size())).first->second, {}};
    for (Eigen::Index p = 0; p < c.rows(); ++p) {
      for (Eigen::Index j = 0; j < c.cols(); ++j) x.rows.push_back(static_cast<float>(c(p, j)));
    }
    meshes.push_back(std::move(x));
  }
  shapedb::engine::Rng rng(2006);
  std::vector<std::size_t> order(meshes.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  for (std::size_t i = order.size(); i > 1; --i)
    std::swap(order[i - 1], order[static_cast<std::size_t>(rng.UniformInt(0, static_cast<std::int64_t>(i) - 1))]);
  const std::vector<std::size_t> held_back(order.begin(), order.begin() + held),
      base(order.begin() + held, order.end());
  std::printf("scale %g: %zu classified meshes, %zu held back, %d-dimensional descriptors\n", scale, meshes.size(),
              held_back.size(), d);
  std::printf("%5s %6s %10s %10s %10s %10s %10s %12s %12s %10s\n", "R", "find", "load s", "ins med s", "ins p90 s",
              "rem med s", "rem p90 s", "R-lists chg %", "p90 chg %", "rescored %");
  std::stringstream list(rs);
  std::string item;
  std::vector<bool> modes;
  if (candidates != "tree") modes.push_back(true);
  if (candidates != "scan") modes.push_back(false);
  std::vector<std::pair<int, bool>> runs;
  while (std::getline(list, item, ',')) {
    for (bool scan : modes) runs.emplace_back(std::stoi(item), scan);
  }
  for (const auto& [r, scan] : runs) {
    shapedb::index::RListOptions ro;
    ro.r = r;
    ro.scan_candidates = scan;
    shapedb::index::RListMaintainer m(d, ro);
    auto t0 = Clock::now();
    std::vector<shapedb::index::RListMaintainer::BulkMesh> bulk;
    for (std::size_t i : base) bulk.push_back({meshes[i].id, meshes[i].class_id, meshes[i].rows});
    if (const shapedb::Status s = m.BuildAll(std::move(bulk)); !s.ok()) {
      std::fprintf(stderr, "%s\n", s.ToString().c_str());
      return 1;
    }
    const double load = Since(t0);
    std::vector<double> t_ins, t_rem, changed, rescored;
    for (std::size_t i : held_back) {
      const double before = static_cast<double>(m.descriptor_count());
      shapedb::index::RListChanges c;
      t0 = Clock::now();
      const shapedb::Status s = m.Insert(meshes[i].id, meshes[i].class_id, meshes[i].rows, &c);
      t_ins.push_back(Since(t0));
      if (!s.ok()) {
        std::fprintf(stderr, "%s\n", s.ToString().c_str());
        return 1;
      }
      const auto own = meshes[i].rows.size() / static_cast<std::size_t>(d);
      changed.push_back(100.0 * static_cast<double>(c.prefixes.size() - own) / before);
      rescored.push_back(100.0 * static_cast<double>(c.scores.size() - own) / before);
      t0 = Clock::now();
      (void)m.Remove(meshes[i].id, nullptr);
      t_rem.push_back(Since(t0));
    }
    std::printf("%5d %6s %10.1f %10.3f %10.3f %10.3f %10.3f %12.2f %12.2f %10.2f\n", ro.r, scan ? "scan" : "tree", load,
                Quantile(t_ins, 0.5), Quantile(t_ins, 0.9), Quantile(t_rem, 0.5), Quantile(t_rem, 0.9),
                Quantile(changed, 0.5), Quantile(changed, 0.9), Quantile(rescored, 0.5));
    std::fflush(stdout);
  }
  return 0;
}
