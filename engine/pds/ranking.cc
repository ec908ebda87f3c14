#include "engine/pds/ranking.h"

#include <algorithm>
#include <numeric>

namespace shapedb::engine {

void AddToTally(const TargetMatch& match, TargetTally* tally) {
  tally->matched += match.size;
  tally->complete += match.complete ? 1 : 0;
  tally->cost += match.cost;
}

bool RanksBefore(const TargetTally& a, const TargetTally& b) {
  if (a.matched != b.matched) return a.matched > b.matched;
  return a.cost < b.cost;
}

std::vector<std::size_t> RankTargets(const std::vector<TargetTally>& tallies) {
  std::vector<std::size_t> order(tallies.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return RanksBefore(tallies[a], tallies[b]); });
  return order;
}

}  // namespace shapedb::engine
