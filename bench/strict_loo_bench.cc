// Strict leave-one-out on a maintained database (SPEC 3): each sampled query mesh is really
// removed from the database (maintenance updates every list it was in), queried as a new
// mesh from its geometry, and inserted back (maintenance again), so that its own features
// take no part in the distinction the query is matched against. Prints NN / 1-Tier / 2-Tier
// / E / DCG of the strict run next to the usual leave-one-out (the query excluded from the
// ranking only, QueryById) over the same queries, and the time per step.
//
//   build/bench/bench_strict_loo --db DB --cla F.cla [--sample 100] [--seed 7] [--top 100]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "bench/bench_util.h"
#include "engine/common/random.h"
#include "shapedb/shapedb.h"

namespace {

using shapedb::bench::Clock;
using shapedb::bench::Fail;
using shapedb::bench::Since;
double Median(std::vector<double> v) { return shapedb::bench::Quantile(std::move(v), 0.5); }

}  // namespace

int main(int argc, char** argv) {
  std::string path, cla_path;
  int sample = 100;
  int top = 100;  // ranks asked of each query; the rest rank after them, by model order
  std::uint64_t seed = 7;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i];
    if (a == "--db") path = argv[i + 1];
    if (a == "--cla") cla_path = argv[i + 1];
    if (a == "--sample") sample = std::stoi(argv[i + 1]);
    if (a == "--seed") seed = std::stoull(argv[i + 1]);
    if (a == "--top") top = std::stoi(argv[i + 1]);
  }
  shapedb::Options o;
  o.create_if_missing = false;
  auto db = shapedb::Database::Open(path, o);
  if (!db.ok()) return Fail(db.status());
  auto cla = shapedb::ReadClassificationFile(cla_path);
  if (!cla.ok()) return Fail(cla.status());
  const shapedb::DistinctionInfo info = (*db)->GetDistinctionInfo().value();
  if (!info.complete) {
    std::fprintf(stderr, "distinction is not complete (run shapedb build --mode maintained)\n");
    return 1;
  }
  const std::vector<std::string> models = cla->ModelOrder();
  const auto n = models.size();
  // Stored mesh name of each model, and the model of each name.
  std::vector<std::string> names(n);
  std::map<std::string, std::size_t> model_of;
  for (std::size_t i = 0; i < n; ++i) {
    for (const std::string& candidate : {models[i], "m" + models[i]}) {
      if ((*db)->FindByName(candidate).ok()) names[i] = candidate;
    }
    if (!names[i].empty()) model_of[names[i]] = i;
  }
  // Queries: models of classes the benchmark scores (more than 2 members, not "-1").
  const shapedb::Result<shapedb::BenchmarkResult> all =
      shapedb::EvaluateDistanceMatrix(std::vector<float>(n * n, 0), *cla);
  if (!all.ok()) return Fail(all.status());
  std::vector<std::size_t> queries;
  for (const shapedb::ModelScores& m : all->per_model) {
    for (std::size_t i = 0; i < n; ++i) {
      if (models[i] == m.model && !names[i].empty()) queries.push_back(i);
    }
  }
  // Models of the classification missing from the database are no queries and rank last in
  // both runs alike (they still count as relevant), so the two columns stay comparable.
  const std::size_t missing = n - model_of.size();
  if (missing > 0) std::printf("%zu models of the classification are not in the database\n", missing);
  shapedb::engine::Rng rng(seed);
  for (std::size_t i = queries.size(); i > 1; --i) {
    std::swap(queries[i - 1], queries[static_cast<std::size_t>(rng.UniformInt(0, static_cast<std::int64_t>(i) - 1))]);
  }
  if (sample > 0 && static_cast<std::size_t>(sample) < queries.size()) queries.resize(static_cast<std::size_t>(sample));
  std::printf("%s: %zu models, %zu sampled queries, distinction %s (R = %d)\n", path.c_str(), n, queries.size(),
              info.maintained ? "maintained" : "exact", info.truncation);

  shapedb::QueryOptions qo;
  // A full ranked list (top = all) makes the search complete a match with every target, many
  // times slower; the scores need the first ranks (tiers: 2(C - 1) <= 100 here, E: 32), and
  // the same cut applies to both columns.
  qo.top = std::min(top, static_cast<int>(n));
  // Row i of each matrix: the rank at which model i's query returned every other model.
  std::vector<float> strict(n * n, 1e30f), usual(n * n, 1e30f);
  const auto fill = [&](std::vector<float>* m, std::size_t row, const shapedb::QueryResult& r) {
    for (std::size_t p = 0; p < r.matches.size(); ++p) {
      const auto it = model_of.find(r.matches[p].name);
      if (it != model_of.end()) (*m)[row * n + it->second] = static_cast<float>(p + 1);
    }
  };
  std::vector<double> t_remove, t_query, t_insert, t_usual;
  for (std::size_t q : queries) {
    const shapedb::MeshId id = (*db)->FindByName(names[q]).value();
    auto t = Clock::now();
    const shapedb::Result<shapedb::QueryResult> by_id = (*db)->QueryById(id, qo);
    t_usual.push_back(Since(t));
    if (!by_id.ok()) return Fail(by_id.status());
    fill(&usual, q, *by_id);

    const shapedb::MeshInfo m = (*db)->Get(id).value();
    const shapedb::Mesh geometry = (*db)->GetGeometry(id).value();
    t = Clock::now();
    if (shapedb::Status s = (*db)->Remove(id); !s.ok()) return Fail(s);
    t_remove.push_back(Since(t));
    t = Clock::now();
    const shapedb::Result<shapedb::QueryResult> r = (*db)->Query(geometry, qo);
    t_query.push_back(Since(t));
    if (!r.ok()) return Fail(r.status());
    if (r->stale) {
      std::fprintf(stderr, "distinction went stale: the database is not maintained\n");
      return 1;
    }
    fill(&strict, q, *r);
    t = Clock::now();
    shapedb::InsertOptions io;
    io.name = m.name;
    io.class_name = m.class_name;
    if (shapedb::Result<shapedb::MeshId> back = (*db)->Insert(geometry, io); !back.ok()) return Fail(back.status());
    t_insert.push_back(Since(t));
  }
  const std::set<std::string> sampled = [&] {
    std::set<std::string> s;
    for (std::size_t q : queries) s.insert(models[q]);
    return s;
  }();
  std::printf("%-26s %6s %7s %7s %6s %6s\n", "leave-one-out", "NN", "1-Tier", "2-Tier", "E", "DCG");
  for (const auto& [label, matrix] :
       {std::pair{"usual (query excluded)", &usual}, std::pair{"strict (removed, reinserted)", &strict}}) {
    const shapedb::Result<shapedb::BenchmarkResult> b = shapedb::EvaluateDistanceMatrix(*matrix, *cla);
    if (!b.ok()) return Fail(b.status());
    shapedb::RetrievalScores sum;
    int count = 0;
    for (const shapedb::ModelScores& ms : b->per_model) {
      if (!sampled.contains(ms.model)) continue;
      sum.nearest_neighbor += ms.scores.nearest_neighbor;
      sum.first_tier += ms.scores.first_tier;
      sum.second_tier += ms.scores.second_tier;
      sum.e_measure += ms.scores.e_measure;
      sum.dcg += ms.scores.dcg;
      ++count;
    }
    const double c = std::max(1, count);
    std::printf("%-26s %6.1f %7.1f %7.1f %6.1f %6.1f\n", label, 100 * sum.nearest_neighbor / c,
                100 * sum.first_tier / c, 100 * sum.second_tier / c, 100 * sum.e_measure / c, 100 * sum.dcg / c);
  }
  std::printf(
      "median seconds: query by id %.3f; strict: remove %.3f, query from geometry %.3f (describe included), "
      "insert back %.3f (describe included)\n",
      Median(t_usual), Median(t_remove), Median(t_query), Median(t_insert));
  return 0;
}
