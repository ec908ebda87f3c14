// Issue 20's question "does fusing a global descriptor (GHSD) into the ranking help?", measured
// in the tuning harness: Database::CrossValidate ranks every held-out query with a pds method
// and with GHSD (each fold's distinction computed without the fold), and the two lists are
// fused per query in three ways, each scored by the benchmark's own EvaluateRankings:
//   tail<T>    the pds list's first T targets kept, the rest (the targets the search matched
//              least or never searched: the candidate stage searches 96) reordered by GHSD;
//   borda<W>   targets by pds position + W x GHSD position (ties: pds position first);
//   rrf<W>     reciprocal rank fusion, by 1 / (60 + pds position) + W / (60 + GHSD position).
// Prints NN / 1-Tier / 2-Tier / E / DCG / macro DCG pooled over the held-out queries, and the DCG
// of each fold.
//
//   build/bench/bench_ghsd_fusion --db DB --cla F.cla [--folds 5] [--seed 0] [--method pds]
//   (--folds 0: leave-one-out, distinction computed in memory under F.cla)
#include <algorithm>
#include <cstdio>
#include <functional>
#include <string>
#include <vector>

#include "bench/bench_util.h"
#include "shapedb/shapedb.h"

namespace {

using shapedb::bench::Fail;
using List = std::vector<int>;

// Each target's position in `list` (0 = best), by target index; n is the number of meshes.
std::vector<int> PositionOf(const List& list, std::size_t n) {
  std::vector<int> pos(n, -1);
  for (std::size_t i = 0; i < list.size(); ++i) pos[static_cast<std::size_t>(list[i])] = static_cast<int>(i);
  return pos;
}

// The targets of `pds`, ordered by `key(pds position, GHSD position)` ascending, ties by pds
// position.
List OrderBy(const List& pds, const List& ghsd, std::size_t n, const std::function<double(int, int)>& key) {
  const std::vector<int> p = PositionOf(pds, n), g = PositionOf(ghsd, n);
  List out = pds;
  std::stable_sort(out.begin(), out.end(), [&](int a, int b) {
    const auto ia = static_cast<std::size_t>(a), ib = static_cast<std::size_t>(b);
    return key(p[ia], g[ia]) < key(p[ib], g[ib]);
  });
  return out;
}

struct Fusion {
  std::string name;
  std::function<List(const List& pds, const List& ghsd, std::size_t n)> fuse;
};

std::vector<Fusion> Fusions() {
  std::vector<Fusion> out;
  out.push_back({"pds", [](const List& p, const List&, std::size_t) { return p; }});
  out.push_back({"ghsd", [](const List&, const List& g, std::size_t) { return g; }});
  for (int t : {5, 10, 20, 40, 96}) {
    out.push_back({"tail" + std::to_string(t), [t](const List& p, const List& g, std::size_t n) {
                     const auto keep = static_cast<int>(std::min<std::size_t>(static_cast<std::size_t>(t), p.size()));
                     // The kept head first (by pds position), then the rest by GHSD position.
                     return OrderBy(p, g, n, [keep](int pp, int gp) {
                       return pp < keep ? static_cast<double>(pp) - 1e9 : static_cast<double>(gp);
                     });
                   }});
  }
  for (double w : {0.1, 0.25, 0.5, 1.0}) {
    char name[32];
    std::snprintf(name, sizeof name, "borda%g", w);
    out.push_back({name, [w](const List& p, const List& g, std::size_t n) {
                     return OrderBy(p, g, n, [w](int pp, int gp) { return pp + w * gp; });
                   }});
  }
  for (double w : {0.1, 0.25, 0.5, 1.0}) {
    char name[32];
    std::snprintf(name, sizeof name, "rrf%g", w);
    out.push_back({name, [w](const List& p, const List& g, std::size_t n) {
                     return OrderBy(p, g, n, [w](int pp, int gp) { return -(1.0 / (60 + pp) + w / (60 + gp)); });
                   }});
  }
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  std::string path, cla_path, method = "pds";
  int folds = 5;
  std::uint64_t seed = 0;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i];
    if (a == "--db") path = argv[i + 1];
    if (a == "--cla") cla_path = argv[i + 1];
    if (a == "--folds") folds = std::stoi(argv[i + 1]);
    if (a == "--seed") seed = std::stoull(argv[i + 1]);
    if (a == "--method") method = argv[i + 1];
  }
  shapedb::Options o;
  o.create_if_missing = false;
  o.read_only = true;
  auto db = shapedb::Database::Open(path, o);
  if (!db.ok()) return Fail(db.status());
  auto cla = shapedb::ReadClassificationFile(cla_path);
  if (!cla.ok()) return Fail(cla.status());
  std::vector<shapedb::MeshId> ids;
  std::vector<std::string> classes;
  const auto class_of = cla->ClassOfModel();
  for (const std::string& model : cla->ModelOrder()) {
    shapedb::Result<shapedb::MeshId> id = (*db)->FindByName(model);
    if (!id.ok()) id = (*db)->FindByName("m" + model);
    if (!id.ok()) return Fail(shapedb::Status::NotFound("model " + model + " is not stored"));
    ids.push_back(*id);
    classes.push_back(cla->classes[class_of.at(model)].name);
  }
  shapedb::CrossValidationOptions cv;
  if (folds > 0) {
    auto f = shapedb::StratifiedFolds(*cla, folds, seed);
    if (!f.ok()) return Fail(f.status());
    cv.fold_of = std::move(f).value();
  }
  const auto start = shapedb::bench::Clock::now();
  auto r = shapedb::CrossValidate(**db, ids, classes, {method, "ghsd"}, cv);
  if (!r.ok()) return Fail(r.status());
  std::printf("%s: %zu meshes, %s, method %s, %.0f s\n", path.c_str(), ids.size(),
              folds > 0 ? (std::to_string(folds) + "-fold cross-validation, seed " + std::to_string(seed)).c_str()
                        : "leave-one-out",
              method.c_str(), shapedb::bench::Since(start));
  std::printf("%-10s %6s %6s %6s %6s %6s %6s   per-fold DCG\n", "fusion", "NN", "1-T", "2-T", "E", "DCG", "macro");
  const std::size_t n = ids.size();
  for (const Fusion& f : Fusions()) {
    std::vector<List> fused(n);
    for (std::size_t q = 0; q < n; ++q) fused[q] = f.fuse(r->ranked[0][q], r->ranked[1][q], n);
    auto pooled = shapedb::EvaluateRankings(fused, *cla);
    if (!pooled.ok()) return Fail(pooled.status());
    const shapedb::RetrievalScores& s = pooled->micro;
    std::printf("%-10s %6.1f %6.1f %6.1f %6.1f %6.1f %6.1f  ", f.name.c_str(), 100 * s.nearest_neighbor,
                100 * s.first_tier, 100 * s.second_tier, 100 * s.e_measure, 100 * s.dcg, 100 * pooled->macro.dcg);
    for (int k = 0; k < folds; ++k) {
      std::vector<List> mine(n);
      for (std::size_t q = 0; q < n; ++q) {
        if (cv.fold_of[q] == k) mine[q] = fused[q];
      }
      auto one = shapedb::EvaluateRankings(mine, *cla);
      if (!one.ok()) return Fail(one.status());
      std::printf(" %5.1f", 100 * one->micro.dcg);
    }
    std::printf("\n");
  }
  return 0;
}
