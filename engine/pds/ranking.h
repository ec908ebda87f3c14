// How one target's per-scale matches place it in a query's ranked list (SPEC 2: targets with a
// complete match first by cost, then the others), summed over the scales searched.
//
// Most targets have no complete match (on the PSB training set, nearly all of them at most
// scales: docs/benchmarks.md, "Ranking"). The order of those targets is most of the list,
// so it must not depend on partial costs of different sizes as they stand (a
// two-correspondence partial costs more than a one-correspondence one, and "nothing found"
// would cost 0). Each target's tally holds the feature correspondences its best matches hold
// over all scales (k for each complete scale, the size of the deepest partial match
// otherwise) and their summed cost. Targets rank by that cost plus QueryOptions::missing_cost
// for each correspondence missing (the default), or with missing_cost 0 by correspondences
// first and only then by cost (SPEC 2's order generalised to partial matches).
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "engine/pds/search.h"
#include "engine/pds/settings.h"

namespace shapedb::engine {

struct TargetTally {
  int matched = 0;   // correspondences of the best match at each scale, summed over scales
  int complete = 0;  // scales with a complete k-feature match
  double cost = 0;   // costs of those matches, each x its scale's weight, summed over scales
  // Correspondences, each x its scale's weight, summed over scales: what the ranking counts
  // (equal to `matched` when every weight is 1, QueryOptions::scale_weights).
  double credit = 0;
};

// Adds one scale's best match of the target to its tally, its cost and correspondences
// weighted by the scale's weight (QueryOptions::scale_weights).
void AddToTally(const TargetMatch& match, TargetTally* tally, double weight = 1);

// The summed cost less missing_cost for each (weighted) correspondence matched: what targets
// rank by when a missing correspondence costs missing_cost (QueryOptions::missing_cost). It
// orders targets as the summed cost plus missing_cost for each correspondence missing from k
// per scale (each x its scale's weight) does, without needing k or the number of scales.
[[nodiscard]] double PenalizedCost(const TargetTally& tally, double missing_cost);

// The number a target's place is ordered by, as results report it (QueryMatch::score): its cost
// plus missing_cost for each (weighted) correspondence missing from `full_credit` (k x the sum
// of the weights of the scales searched), so that PenalizedCost orders the same. With
// missing_cost 0 the order is by credit first and the score is the cost.
[[nodiscard]] double RankingScore(const TargetTally& tally, double missing_cost, double full_credit);

// True when a ranks strictly before b. With missing_cost 0: more (weighted) correspondences
// matched, then lower summed cost; with missing_cost > 0: lower PenalizedCost. Targets for
// which neither holds tie (OrderedBefore breaks the tie).
[[nodiscard]] bool RanksBefore(const TargetTally& a, const TargetTally& b, double missing_cost);

// The one order of targets, that of every ranking (a query's top, the evaluation's full lists,
// the merge of the shards' tops): RanksBefore, and ties by a key that follows the targets' id
// order (their position among a database's meshes, or their id).
[[nodiscard]] inline bool OrderedBefore(const TargetTally& a, std::uint64_t a_key, const TargetTally& b,
                                        std::uint64_t b_key, double missing_cost) {
  if (RanksBefore(a, b, missing_cost)) return true;
  if (RanksBefore(b, a, missing_cost)) return false;
  return a_key < b_key;
}

// Positions 0.. of `tallies` in ranked order (OrderedBefore, keyed by position).
[[nodiscard]] std::vector<std::size_t> OrderByTally(const std::vector<TargetTally>& tallies, double missing_cost);

// One scale of a ranked search: the query's features there and each target's.
struct ScaleSearch {
  // Every sample point of the query at this scale, with descriptors and RTDs.
  const PdsFeatures* query = nullptr;
  // Per query feature, its predicted distinction: what fast mode keeps the highest of. Needed
  // only in fast mode.
  const std::vector<double>* query_priority = nullptr;
  // Per target, the features it brings; the same targets, in the same order, at every scale.
  std::vector<const PdsFeatures*> targets;
  // The scale's weight in the targets' tallies (ScaleWeight).
  double weight = 1;
};

// A query's ranked list of targets.
struct RankedTargets {
  std::vector<TargetTally> tallies;  // per target, over the scales searched
  std::vector<std::size_t> order;    // the targets best first, ties by position; the excluded one left out
  // Per scale and target, the target's best match there. A correspondence's `query` is an
  // index among all the query's features (in fast mode too), its `target` an index among the
  // features the target brought.
  std::vector<std::vector<TargetMatch>> matches;
};

// No target excluded.
inline constexpr std::size_t kNoExclusion = static_cast<std::size_t>(-1);

// The one ranking path of Database::Query and of the evaluation's matrices: priority-driven
// search of the query against every target at each scale (in parallel over the scales), each
// search run to the end so that every target's place is exact; per target the best matches
// tallied over the scales in their order; the targets ranked (OrderByTally). In fast mode only
// the query's settings.fast_features features of highest predicted distinction, at least
// settings.min_length x its RAVG apart, are searched. Target `exclude` (the query itself, when
// it is one of the targets) is neither searched nor ranked.
[[nodiscard]] RankedTargets SearchAndRank(const std::vector<ScaleSearch>& scales, const PdsSettings& settings,
                                          std::size_t exclude = kNoExclusion);

// The first `top` targets of SearchAndRank's list (ties included), found by searching only as
// many targets as needed: every target's match is bounded first (BoundMatch: the most
// correspondences it can hold, and for that many a least cost; with a missing cost, a least
// penalized cost), then targets are searched one
// by one in the order of their bounds until no bound can beat the top-th target found. The
// returned tallies and matches are those of the targets searched; `searched` (if given)
// receives how many there were.
[[nodiscard]] RankedTargets SearchTop(const std::vector<ScaleSearch>& scales, const PdsSettings& settings,
                                      std::size_t top, std::size_t* searched = nullptr);

// The indices of the scales among `scales` (a database's) that settings.scales asks for (all
// of them when it is empty); InvalidArgument when it asks for none of them, or when
// settings.scale_weights is neither empty nor one weight per scale of `scales`.
[[nodiscard]] Result<std::vector<std::size_t>> ScalesToSearch(const std::vector<double>& scales,
                                                              const PdsSettings& settings);

// The weight of the database's scale `scale` (an index into its scales) in settings: its entry
// of settings.scale_weights, 1 when there are none.
[[nodiscard]] double ScaleWeight(const PdsSettings& settings, std::size_t scale);

}  // namespace shapedb::engine
