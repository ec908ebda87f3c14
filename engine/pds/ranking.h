// How one target's per-scale matches place it in a query's ranked list (SPEC 2: targets with a
// complete match first by cost, then the others), summed over the scales searched.
//
// Most targets have no complete match: on the PSB training set a query finds a complete
// k-match at all four scales for ~4 of 903 targets, and at ~80 % of (target, scale) pairs no
// correspondence passes the thresholds at all. The order of those targets is most of the list,
// so it must not depend on partial costs of different sizes, which are incomparable (a
// two-correspondence partial costs more than a one-correspondence one, and "nothing found"
// would cost 0). A target therefore ranks first by the feature correspondences its best
// matches hold over all scales (k for each complete scale, the size of the deepest partial
// match otherwise), and only then by their summed cost.
#pragma once

#include <cstddef>
#include <vector>

#include "engine/pds/search.h"

namespace shapedb::engine {

struct TargetTally {
  int matched = 0;   // correspondences of the best match at each scale, summed over scales
  int complete = 0;  // scales with a complete k-feature match
  double cost = 0;   // costs of those matches, summed over scales
};

// Adds one scale's best match of the target to its tally.
void AddToTally(const TargetMatch& match, TargetTally* tally);

// True when a ranks strictly before b: more correspondences matched, then lower summed cost.
// Targets for which neither holds tie, and callers break ties by their own order.
[[nodiscard]] bool RanksBefore(const TargetTally& a, const TargetTally& b);

// Positions 0.. of `tallies` in ranked order, ties by position.
[[nodiscard]] std::vector<std::size_t> RankTargets(const std::vector<TargetTally>& tallies);

}  // namespace shapedb::engine
