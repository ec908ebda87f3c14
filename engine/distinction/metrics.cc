#include "engine/distinction/metrics.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

namespace shapedb::engine {
namespace {

struct Named {
  DistinctionMetric metric;
  const char* name;
};
constexpr Named kNames[] = {
    {DistinctionMetric::kNn, "nn"},
    {DistinctionMetric::kNn3, "nn3"},
    {DistinctionMetric::kTopTen, "top10"},
    {DistinctionMetric::kFirstTier, "tier1"},
    {DistinctionMetric::kSecondTier, "tier2"},
    {DistinctionMetric::kEMeasure, "e"},
    {DistinctionMetric::kDcg, "dcg"},
    {DistinctionMetric::kDcgX1, "dcg-x1"},
    {DistinctionMetric::kDcgX2, "dcg-x2"},
    {DistinctionMetric::kDcgX4, "dcg-x4"},
    {DistinctionMetric::kDcgX8, "dcg-x8"},
    {DistinctionMetric::kDcgX16, "dcg-x16"},
};

int PowerOf(DistinctionMetric m) {
  switch (m) {
    case DistinctionMetric::kDcgX1: return 1;
    case DistinctionMetric::kDcgX2: return 2;
    case DistinctionMetric::kDcgX4: return 4;
    case DistinctionMetric::kDcgX8: return 8;
    case DistinctionMetric::kDcgX16: return 16;
    default: return 0;
  }
}

// DCG weights 1 / log2(rank) and their running sums (the ideal DCG of a class of size j + 1),
// computed once in the same order ScoreRanks would: scoring sums up to a class size of them
// per list, and a maintained insert rescores tens of thousands of lists.
struct DcgTable {
  static constexpr int kSize = 4096;
  std::vector<double> weight, ideal;
  DcgTable() : weight(kSize + 1, 0.0), ideal(kSize + 1, 0.0) {
    for (int rank = 1; rank <= kSize; ++rank) {
      weight[static_cast<std::size_t>(rank)] = rank <= 1 ? 1.0 : 1.0 / std::log2(static_cast<double>(rank));
      ideal[static_cast<std::size_t>(rank)] =
          ideal[static_cast<std::size_t>(rank) - 1] + weight[static_cast<std::size_t>(rank)];
    }
  }
};
const DcgTable& Dcg() {
  static const DcgTable table;
  return table;
}

}  // namespace

const char* MetricName(DistinctionMetric m) {
  for (const Named& n : kNames) {
    if (n.metric == m) return n.name;
  }
  return "?";
}

Result<DistinctionMetric> ParseMetric(std::string_view name) {
  for (const Named& n : kNames) {
    if (name == n.name) return n.metric;
  }
  return Status::InvalidArgument("unknown distinction metric '" + std::string(name) +
                                 "' (nn, nn3, top10, tier1, tier2, e, dcg, dcg-x1, dcg-x2, dcg-x4, dcg-x8, dcg-x16)");
}

double DcgWeight(DistinctionMetric metric, int rank) {
  if (rank <= 1) return metric == DistinctionMetric::kDcg || PowerOf(metric) > 0 ? 1.0 : 0.0;
  if (metric == DistinctionMetric::kDcg) {
    if (rank <= DcgTable::kSize) return Dcg().weight[static_cast<std::size_t>(rank)];
    return 1.0 / std::log2(static_cast<double>(rank));
  }
  const int p = PowerOf(metric);
  return p > 0 ? std::pow(static_cast<double>(rank), -p) : 0.0;
}

bool ScoreIsGainOverIdeal(DistinctionMetric metric) {
  switch (metric) {
    case DistinctionMetric::kFirstTier:
    case DistinctionMetric::kSecondTier:
    case DistinctionMetric::kEMeasure: return false;
    default: return true;
  }
}

double RankGain(DistinctionMetric metric, const std::vector<int>& relevant_ranks, int truncation) {
  const int limit = truncation > 0 ? truncation : std::numeric_limits<int>::max();
  switch (metric) {
    case DistinctionMetric::kNn: return !relevant_ranks.empty() && relevant_ranks.front() == 1 && limit >= 1 ? 1.0 : 0.0;
    case DistinctionMetric::kNn3: {
      double got = 0;
      for (int rank : relevant_ranks) {
        if (rank <= 3 && rank <= limit) got += 1.0 / rank;
      }
      return got;
    }
    case DistinctionMetric::kTopTen: {
      int h = 0;
      for (int rank : relevant_ranks) {
        if (rank <= 10 && rank <= limit) ++h;
      }
      return static_cast<double>(h);
    }
    case DistinctionMetric::kFirstTier:
    case DistinctionMetric::kSecondTier:
    case DistinctionMetric::kEMeasure: return std::nan("");  // not a gain over an ideal
    default: break;
  }
  // The DCG family: the sum of weights at relevant ranks.
  double got = 0;
  for (int rank : relevant_ranks) {
    if (rank <= limit) got += DcgWeight(metric, rank);
  }
  return got;
}

double IdealGain(DistinctionMetric metric, int class_size) {
  const int r = class_size - 1;  // relevant meshes in the database
  if (r <= 0) return 0.0;
  switch (metric) {
    case DistinctionMetric::kNn: return 1.0;
    case DistinctionMetric::kNn3: {
      double ideal = 0;
      for (int i = 1; i <= 3; ++i) {
        if (i <= r) ideal += 1.0 / i;
      }
      return ideal;
    }
    case DistinctionMetric::kTopTen: return static_cast<double>(std::min(10, r));
    case DistinctionMetric::kFirstTier:
    case DistinctionMetric::kSecondTier:
    case DistinctionMetric::kEMeasure: return std::nan("");
    default: break;
  }
  // The DCG family: the weights of the first C - 1 ranks.
  if (metric == DistinctionMetric::kDcg && r <= DcgTable::kSize) return Dcg().ideal[static_cast<std::size_t>(r)];
  double ideal = 0;
  for (int j = 1; j <= r; ++j) ideal += DcgWeight(metric, j);
  return ideal;
}

double NormalizeGain(DistinctionMetric metric, double gain, int class_size) {
  const double ideal = IdealGain(metric, class_size);
  return ideal > 0 ? gain / ideal : 0.0;
}

double ScoreRanks(DistinctionMetric metric, const std::vector<int>& relevant_ranks, int class_size, int truncation) {
  const int r = class_size - 1;  // relevant meshes in the database
  if (r <= 0) return 0.0;
  if (ScoreIsGainOverIdeal(metric)) {
    return NormalizeGain(metric, RankGain(metric, relevant_ranks, truncation), class_size);
  }
  const int limit = truncation > 0 ? truncation : std::numeric_limits<int>::max();
  const auto hits_within = [&](int n) {
    int h = 0;
    for (int rank : relevant_ranks) {
      if (rank <= n && rank <= limit) ++h;
    }
    return h;
  };
  switch (metric) {
    case DistinctionMetric::kFirstTier: return static_cast<double>(hits_within(r)) / r;
    case DistinctionMetric::kSecondTier: return static_cast<double>(hits_within(2 * r)) / r;
    default: {  // the E-measure
      const int h = hits_within(32);
      if (h == 0) return 0.0;
      const double p = h / 32.0, rec = static_cast<double>(h) / r;
      return 2.0 / (1.0 / p + 1.0 / rec);
    }
  }
}

}  // namespace shapedb::engine
