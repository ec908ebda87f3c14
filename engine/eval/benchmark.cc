#include "engine/eval/benchmark.h"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "engine/common/random.h"

namespace shapedb::engine {

RetrievalScores ScoreRankedList(const std::vector<char>& relevant, int class_size) {
  RetrievalScores s;
  const int r = class_size - 1;
  if (r <= 0 || relevant.empty()) return s;
  const auto n = static_cast<int>(relevant.size());
  s.nearest_neighbor = relevant[0] ? 1.0 : 0.0;
  int hits = 0, hits_first = 0, hits_second = 0, hits_32 = 0;
  double dcg = 0;
  for (int i = 0; i < n; ++i) {
    if (!relevant[static_cast<std::size_t>(i)]) continue;
    ++hits;
    if (i < r) ++hits_first;
    if (i < 2 * r) ++hits_second;
    if (i < 32) ++hits_32;
    dcg += i == 0 ? 1.0 : 1.0 / std::log2(static_cast<double>(i + 1));
  }
  s.first_tier = static_cast<double>(hits_first) / r;
  s.second_tier = static_cast<double>(hits_second) / r;
  if (hits_32 > 0) {
    const double p = hits_32 / 32.0, rec = static_cast<double>(hits_32) / r;
    s.e_measure = 2.0 / (1.0 / p + 1.0 / rec);
  }
  double ideal = 1.0;
  for (int j = 2; j <= r; ++j) ideal += 1.0 / std::log2(static_cast<double>(j));
  s.dcg = dcg / ideal;
  return s;
}

std::vector<int> RankByDistance(const float* distances, int n, int query) {
  std::vector<int> order;
  order.reserve(static_cast<std::size_t>(n > 0 ? n - 1 : 0));
  for (int j = 0; j < n; ++j) {
    if (j != query) order.push_back(j);
  }
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return distances[a] < distances[b]; });
  return order;
}

}  // namespace shapedb::engine

namespace shapedb {

using engine::DeriveSeed;
using engine::RankByDistance;
using engine::Rng;
using engine::ScoreRankedList;

namespace {

void Add(RetrievalScores* sum, const RetrievalScores& s, double w = 1) {
  sum->nearest_neighbor += w * s.nearest_neighbor;
  sum->first_tier += w * s.first_tier;
  sum->second_tier += w * s.second_tier;
  sum->e_measure += w * s.e_measure;
  sum->dcg += w * s.dcg;
}

}  // namespace

Result<BenchmarkResult> EvaluateRankings(const std::vector<std::vector<int>>& ranked, const Classification& cla) {
  const std::vector<std::string> models = cla.ModelOrder();
  const auto n = static_cast<int>(models.size());
  if (ranked.size() != models.size()) {
    return Status::InvalidArgument("rankings of " + std::to_string(ranked.size()) + " queries; the classification has " +
                                   std::to_string(n) + " models");
  }
  std::vector<int> class_of(static_cast<std::size_t>(n));
  std::vector<int> class_size(cla.classes.size(), 0);
  {
    int idx = 0;
    for (std::size_t c = 0; c < cla.classes.size(); ++c) {
      for (std::size_t m = 0; m < cla.classes[c].models.size(); ++m)
        class_of[static_cast<std::size_t>(idx++)] = static_cast<int>(c);
      class_size[c] = static_cast<int>(cla.classes[c].models.size());
    }
  }
  BenchmarkResult result;
  std::vector<RetrievalScores> class_sum(cla.classes.size());
  std::vector<int> class_queries(cla.classes.size(), 0);
  std::vector<char> relevant;
  std::vector<char> seen(static_cast<std::size_t>(n));
  for (int q = 0; q < n; ++q) {
    const std::vector<int>& order = ranked[static_cast<std::size_t>(q)];
    if (order.empty()) continue;
    const auto c = static_cast<std::size_t>(class_of[static_cast<std::size_t>(q)]);
    if (class_size[c] <= 2 || cla.classes[c].name == "-1") continue;
    std::fill(seen.begin(), seen.end(), 0);
    relevant.assign(order.size(), 0);
    int members = 0;
    for (std::size_t i = 0; i < order.size(); ++i) {
      const int t = order[i];
      if (t < 0 || t >= n || t == q || seen[static_cast<std::size_t>(t)]) {
        return Status::InvalidArgument("the ranking of query " + std::to_string(q) + " names model index " +
                                       std::to_string(t) + " twice, itself or out of range");
      }
      seen[static_cast<std::size_t>(t)] = 1;
      relevant[i] = class_of[static_cast<std::size_t>(t)] == static_cast<int>(c);
      members += relevant[i];
    }
    if (members == 0) continue;
    ModelScores ms{models[static_cast<std::size_t>(q)], cla.classes[c].name, ScoreRankedList(relevant, members + 1)};
    Add(&class_sum[c], ms.scores);
    ++class_queries[c];
    Add(&result.micro, ms.scores);
    result.per_model.push_back(std::move(ms));
  }
  if (result.per_model.empty()) return Status::InvalidArgument("no class has more than 2 models: nothing to evaluate");
  const double queries = static_cast<double>(result.per_model.size());
  RetrievalScores micro;
  Add(&micro, result.micro, 1.0 / queries);
  result.micro = micro;
  int classes = 0;
  for (std::size_t c = 0; c < cla.classes.size(); ++c) {
    if (class_queries[c] == 0) continue;
    ClassScores cs{cla.classes[c].name, class_size[c], {}};
    Add(&cs.mean, class_sum[c], 1.0 / class_queries[c]);
    Add(&result.macro, cs.mean);
    result.per_class.push_back(cs);
    ++classes;
  }
  RetrievalScores macro;
  Add(&macro, result.macro, 1.0 / classes);
  result.macro = macro;
  return result;
}

Result<BenchmarkResult> EvaluateDistanceMatrix(const std::vector<float>& matrix, const Classification& cla) {
  const auto n = static_cast<int>(cla.model_count());
  if (matrix.size() != static_cast<std::size_t>(n) * static_cast<std::size_t>(n)) {
    return Status::InvalidArgument("distance matrix has " + std::to_string(matrix.size()) +
                                   " entries; the classification has " + std::to_string(n) + " models, so " +
                                   std::to_string(static_cast<std::size_t>(n) * static_cast<std::size_t>(n)) +
                                   " were expected");
  }
  for (std::size_t i = 0; i < matrix.size(); ++i) {
    if (!(matrix[i] >= 0)) {
      return Status::InvalidArgument("distance matrix entry (" + std::to_string(i / static_cast<std::size_t>(n)) +
                                     ", " + std::to_string(i % static_cast<std::size_t>(n)) + ") is negative or NaN");
    }
  }
  std::vector<std::vector<int>> ranked(static_cast<std::size_t>(n));
  for (int q = 0; q < n; ++q) {
    ranked[static_cast<std::size_t>(q)] =
        RankByDistance(matrix.data() + static_cast<std::size_t>(q) * static_cast<std::size_t>(n), n, q);
  }
  return EvaluateRankings(ranked, cla);
}

Result<std::vector<int>> StratifiedFolds(const Classification& cla, int folds, std::uint64_t seed) {
  if (folds < 2) return Status::InvalidArgument("cross-validation needs at least 2 folds, not " + std::to_string(folds));
  std::vector<int> out;
  out.reserve(cla.model_count());
  int next = 0;
  for (std::size_t c = 0; c < cla.classes.size(); ++c) {
    const std::size_t size = cla.classes[c].models.size();
    std::vector<int> fold(size);
    for (std::size_t i = 0; i < size; ++i) fold[i] = (next + static_cast<int>(i)) % folds;
    next = (next + static_cast<int>(size)) % folds;
    // Fisher-Yates with the project's portable generator, one stream per class.
    Rng rng(DeriveSeed(seed, c));
    for (std::size_t i = size; i > 1; --i) {
      std::swap(fold[i - 1], fold[static_cast<std::size_t>(rng.UniformInt(0, static_cast<std::int64_t>(i) - 1))]);
    }
    out.insert(out.end(), fold.begin(), fold.end());
  }
  return out;
}

}  // namespace shapedb
