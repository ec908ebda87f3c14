// Retrieval metrics that turn a descriptor's ranked list of meshes into a distinction score
// in [0, 1] (§4.1.3, §6.1.1). A list is described by the 1-based ranks at which meshes of the
// query's class appear; with truncation R only ranks <= R are known, and every metric is
// normalized by its full ideal value, so truncated scores approach the full ones from below.
#pragma once

#include <cstddef>
#include <string_view>
#include <vector>

#include "shapedb/status.h"

namespace shapedb::engine {

enum class DistinctionMetric : unsigned char {
  kNn = 0,      // 1 if the best match is relevant
  kNn3,         // first three results weighted 1, 1/2, 1/3, over the ideal
  kTopTen,      // relevant among the first ten, over min(10, C - 1)
  kFirstTier,   // relevant among the first C - 1, over C - 1
  kSecondTier,  // relevant among the first 2(C - 1), over C - 1
  kEMeasure,    // 2PR / (P + R) over the first 32
  kDcg,         // weights 1, 1/log2(i) (the benchmark's DCG)
  kDcgX1,       // weights 1/i
  kDcgX2,       // 1/i^2
  kDcgX4,
  kDcgX8,
  kDcgX16,
};
inline constexpr int kDistinctionMetricCount = 12;

// "nn", "nn3", "top10", "tier1", "tier2", "e", "dcg", "dcg-x1", ..., "dcg-x16".
[[nodiscard]] const char* MetricName(DistinctionMetric m);
[[nodiscard]] Result<DistinctionMetric> ParseMetric(std::string_view name);

// Score of a list whose relevant results sit at `relevant_ranks` (1-based, ascending), for a
// query whose class has `class_size` members (so C - 1 relevant meshes exist). Only ranks
// <= truncation count (0: no truncation); normalization always uses the full ideal.
[[nodiscard]] double ScoreRanks(DistinctionMetric metric, const std::vector<int>& relevant_ranks, int class_size,
                                int truncation = 0);

// The 1-based ranks at which a list of `n` entries, entry i of class class_at(i), holds
// meshes of class `own`, as ScoreRanks takes them. Entries of no class (< 0: unclassified
// meshes ranked in the lists) are neither hits nor misses: ranks count the classified entries
// only, so a list scores as the same list without them would. The one rule of every list's
// score (exact, maintained and their oracles).
template <class ClassAt>
void RelevantRanks(std::size_t n, int own, const ClassAt& class_at, std::vector<int>* ranks) {
  ranks->clear();
  int rank = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const int c = class_at(i);
    if (c < 0) continue;
    ++rank;
    if (c == own) ranks->push_back(rank);
  }
}

// Whether a metric's score is a gain that does not depend on the class's size, divided by an
// ideal that depends on nothing else (NN, NN3, top 10 and the DCG family; not the tiers, whose
// cutoff is the class's size, nor the E-measure, whose recall is over it). Such a score can be
// kept as its gain and normalized when it is read, so that a class changing size changes no
// kept score: a maintained insert then rescores only the lists it enters (issue 37).
[[nodiscard]] bool ScoreIsGainOverIdeal(DistinctionMetric metric);
// For those metrics: the gain of a list (what ScoreRanks divides; relevant ranks and
// truncation as ScoreRanks takes them), and the ideal of a class of class_size members (0 when
// it has no other member). ScoreRanks returns exactly NormalizeGain(RankGain(...), ...).
[[nodiscard]] double RankGain(DistinctionMetric metric, const std::vector<int>& relevant_ranks, int truncation = 0);
[[nodiscard]] double IdealGain(DistinctionMetric metric, int class_size);
// gain / IdealGain(metric, class_size), 0 where the ideal is 0 (a class of one).
[[nodiscard]] double NormalizeGain(DistinctionMetric metric, double gain, int class_size);

// Gain weight of rank i (1-based) for the DCG family; 0 for the others.
[[nodiscard]] double DcgWeight(DistinctionMetric metric, int rank);

}  // namespace shapedb::engine
