// A new query's RTDs, every mesh against a stratified sample (issue 37, item 2;
// QueryOptions::rtd_sample): for one scale's compressed descriptors of a built database and
// perturbed copies of them (a collection of N meshes), the time of one query's RTDs measured
// against every mesh and sampled, and how far the sampled mapping's ranks are from the exact
// ones.
//
//   build/bench/bench_query_rtd --db .data/psb-base.db [--scale 1] [--copies 0,10,32,110]
//                               [--noise 0.3] [--queries 5] [--samples 256,1024,4096]
//                               [--exact 96]
//
// The queries are perturbed copies of stored meshes, not stored themselves (as a new file is).
// The meshes measured exactly stand for the query's candidates: the --exact meshes its rows vote
// for most (each row voting 1/(1+r) for the meshes of its 32 nearest, as the candidate stage
// votes), found here from the exact lists, so the figures are those of a candidate stage that
// finds the query's true neighbours. Rank error: for each query row and rank r in 16, 64, 256,
// |sampled Rank(d) - r| / r at the exact r-th distance d, median over rows and queries.
#include <algorithm>
#include <cstdio>
#include <map>
#include <numeric>
#include <sstream>
#include <string>
#include <vector>

#include "api/feature_index.h"
#include "bench/bench_util.h"
#include "bench/scale_descriptors.h"
#include "engine/distinction/batch_distinction.h"

namespace {

using shapedb::bench::Clock;
using shapedb::bench::Quantile;
using shapedb::bench::Since;

std::vector<int> Ints(const std::string& list) {
  std::vector<int> out;
  std::stringstream in(list);
  for (std::string item; std::getline(in, item, ',');) out.push_back(std::stoi(item));
  return out;
}

shapedb::engine::DescriptorSet Population(const shapedb::bench::ScaleDescriptors& c) {
  shapedb::engine::DescriptorSet set;
  std::size_t rows = 0;
  for (const auto& r : c.rows) rows += r.size() / static_cast<std::size_t>(c.d);
  set.features.resize(static_cast<Eigen::Index>(rows), c.d);
  set.first_row.push_back(0);
  for (const auto& r : c.rows) {
    const int n = static_cast<int>(r.size()) / c.d;
    std::copy(r.begin(), r.end(), set.features.data() + static_cast<std::ptrdiff_t>(set.first_row.back()) * c.d);
    set.first_row.push_back(set.first_row.back() + n);
    set.class_of_mesh.push_back(0);
  }
  return set;
}

// The `limit` meshes the rows of `dist` (#rows by #meshes) vote for most, each row 1/(1+r) for
// its 32 nearest meshes.
std::vector<int> MostVoted(const shapedb::engine::RowMatrixXf& dist, std::size_t limit) {
  std::vector<double> votes(static_cast<std::size_t>(dist.cols()), 0.0);
  std::vector<int> order(static_cast<std::size_t>(dist.cols()));
  for (Eigen::Index p = 0; p < dist.rows(); ++p) {
    std::iota(order.begin(), order.end(), 0);
    const std::size_t k = std::min<std::size_t>(32, order.size());
    std::partial_sort(order.begin(), order.begin() + static_cast<std::ptrdiff_t>(k), order.end(),
                      [&](int a, int b) { return dist(p, a) < dist(p, b); });
    for (std::size_t r = 0; r < k; ++r) votes[static_cast<std::size_t>(order[r])] += 1.0 / (1.0 + static_cast<double>(r));
  }
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return votes[static_cast<std::size_t>(a)] > votes[static_cast<std::size_t>(b)]; });
  order.resize(std::min(limit, order.size()));
  return order;
}

}  // namespace

int main(int argc, char** argv) {
  std::string path = ".data/psb-base.db";
  double scale = 1.0, noise = 0.3;
  std::vector<int> copies_list = {0, 10, 32, 110}, samples = {256, 1024, 4096};
  int queries = 5;
  std::size_t exact_meshes = 96;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i];
    if (a == "--db") path = argv[i + 1];
    if (a == "--scale") scale = std::stod(argv[i + 1]);
    if (a == "--copies") copies_list = Ints(argv[i + 1]);
    if (a == "--noise") noise = std::stod(argv[i + 1]);
    if (a == "--queries") queries = std::stoi(argv[i + 1]);
    if (a == "--samples") samples = Ints(argv[i + 1]);
    if (a == "--exact") exact_meshes = std::stoul(argv[i + 1]);
  }
  shapedb::Options o;
  o.create_if_missing = false;
  o.read_only = true;
  auto db = shapedb::Database::Open(path, o);
  if (!db.ok()) return shapedb::bench::Fail(db.status());
  shapedb::Result<shapedb::bench::ScaleDescriptors> stored = shapedb::bench::LoadScaleDescriptors(**db, scale);
  if (!stored.ok()) return shapedb::bench::Fail(stored.status());
  db->reset();
  const std::vector<double> sd = shapedb::bench::CoordinateDeviations(*stored);
  shapedb::engine::Rng rng(29);
  std::vector<shapedb::engine::RowMatrixXf> query_rows;
  for (int q = 0; q < queries; ++q) {
    const std::vector<float>& base = stored->rows[static_cast<std::size_t>(q) * stored->rows.size() / queries];
    const std::vector<float> rows = shapedb::bench::PerturbedCopy(base, sd, noise, &rng);
    query_rows.emplace_back(Eigen::Map<const shapedb::engine::RowMatrixXf>(
        rows.data(), static_cast<Eigen::Index>(rows.size()) / stored->d, stored->d));
  }
  std::printf("scale %g, %d dimensions; %d queries of %lld rows (perturbed at noise %g); %zu meshes measured exactly\n",
              scale, stored->d, queries, static_cast<long long>(query_rows.front().rows()), noise, exact_meshes);
  std::printf("%8s  %12s", "meshes", "every mesh");
  for (int m : samples) std::printf("  %8s %5s %5s %5s", ("s=" + std::to_string(m)).c_str(), "e16", "e64", "e256");
  std::printf("\n");
  for (int copies : copies_list) {
    shapedb::bench::ScaleDescriptors c = *stored;
    shapedb::engine::Rng copy_rng(11);
    shapedb::bench::AddPerturbedCopies(&c, copies, noise, &copy_rng);
    const shapedb::engine::DescriptorSet population = Population(c);
    const int n = population.mesh_count();
    std::vector<double> exact_ms;
    std::map<int, std::vector<double>> sampled_ms;
    std::map<int, std::map<int, std::vector<double>>> error;  // sample -> rank -> errors
    for (const shapedb::engine::RowMatrixXf& q : query_rows) {
      Clock::time_point t = Clock::now();
      const std::vector<shapedb::engine::RankToDifference> exact = shapedb::QueryRankToDifference(population, q);
      exact_ms.push_back(1e3 * Since(t));
      const shapedb::engine::RowMatrixXf dist = shapedb::engine::MinDistanceToMeshes(population, q, false);
      const std::vector<int> near = MostVoted(dist, exact_meshes);
      for (int m : samples) {
        t = Clock::now();
        const std::vector<shapedb::engine::RankToDifference> sampled =
            shapedb::SampledQueryRankToDifference(population, q, near, m);
        sampled_ms[m].push_back(1e3 * Since(t));
        for (Eigen::Index p = 0; p < q.rows(); ++p) {
          const auto& whole = exact[static_cast<std::size_t>(p)];
          for (std::size_t j = 0; j < whole.ranks().size(); ++j) {
            const int r = whole.ranks()[j];
            if (r != 16 && r != 64 && r != 256) continue;
            const double got = sampled[static_cast<std::size_t>(p)].Rank(whole.distances()[j]);
            error[m][r].push_back(std::abs(got - r) / r);
          }
        }
      }
    }
    std::printf("%8d  %9.1f ms", n, Quantile(exact_ms, 0.5));
    for (int m : samples) {
      std::printf("  %5.1f ms %5.2f %5.2f %5.2f", Quantile(sampled_ms[m], 0.5), Quantile(error[m][16], 0.5),
                  Quantile(error[m][64], 0.5), Quantile(error[m][256], 0.5));
    }
    std::printf("\n");
    std::fflush(stdout);
  }
  return 0;
}
