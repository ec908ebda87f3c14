#include "engine/pds/ranking.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <sstream>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "engine/distinction/selection.h"

namespace shapedb::engine {

void AddToTally(const TargetMatch& match, TargetTally* tally, double weight) {
  tally->matched += match.size;
  tally->complete += match.complete ? 1 : 0;
  tally->cost += weight * match.cost;
  tally->credit += weight * match.size;
}

double RankingScore(const TargetTally& tally, double missing_cost, double full_credit) {
  return tally.cost + missing_cost * (full_credit - tally.credit);
}

double PenalizedCost(const TargetTally& tally, double missing_cost) { return tally.cost - missing_cost * tally.credit; }

bool RanksBefore(const TargetTally& a, const TargetTally& b, double missing_cost) {
  if (missing_cost > 0) return PenalizedCost(a, missing_cost) < PenalizedCost(b, missing_cost);
  if (a.credit != b.credit) return a.credit > b.credit;
  return a.cost < b.cost;
}

std::vector<std::size_t> OrderByTally(const std::vector<TargetTally>& tallies, double missing_cost) {
  std::vector<std::size_t> order(tallies.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::sort(order.begin(), order.end(),
            [&](std::size_t a, std::size_t b) { return OrderedBefore(tallies[a], a, tallies[b], b, missing_cost); });
  return order;
}

RankedTargets SearchAndRank(const std::vector<ScaleSearch>& scales, const PdsSettings& settings, std::size_t exclude) {
  const std::size_t n = scales.empty() ? 0 : scales.front().targets.size();
  RankedTargets out;
  out.tallies.resize(n);
  out.matches.assign(scales.size(), std::vector<TargetMatch>(n));
  std::vector<std::size_t> searched;  // every target but the excluded one, in order
  for (std::size_t t = 0; t < n; ++t) {
    if (t != exclude) searched.push_back(t);
  }
  tbb::parallel_for(std::size_t{0}, scales.size(), [&](std::size_t s) {
    const ScaleSearch& scale = scales[s];
    const PdsFeatures* query = scale.query;
    PdsFeatures fast;
    std::vector<int> rows;  // fast mode: the query's features searched
    if (settings.fast) {
      rows = SelectSpread(query->positions, *scale.query_priority, settings.min_length * query->ravg,
                          settings.fast_features);
      fast = SubsetFeatures(*query, rows);
      query = &fast;
    }
    std::vector<const PdsFeatures*> targets;
    targets.reserve(searched.size());
    for (std::size_t t : searched) targets.push_back(scale.targets[t]);
    std::vector<TargetMatch> found = PriorityDrivenSearch(*query, targets, settings, static_cast<int>(targets.size()));
    for (std::size_t i = 0; i < found.size(); ++i) {
      if (settings.fast) {
        for (Correspondence& c : found[i].pairs) c.query = rows[static_cast<std::size_t>(c.query)];
      }
      out.matches[s][searched[i]] = std::move(found[i]);
    }
  });
  // Summed in the order of the scales, so that costs do not depend on scheduling.
  std::vector<TargetTally> ranked(searched.size());
  for (std::size_t s = 0; s < scales.size(); ++s) {
    for (std::size_t i = 0; i < searched.size(); ++i) {
      AddToTally(out.matches[s][searched[i]], &ranked[i], scales[s].weight);
    }
  }
  for (std::size_t i = 0; i < searched.size(); ++i) out.tallies[searched[i]] = ranked[i];
  for (std::size_t i : OrderByTally(ranked, settings.missing_cost)) out.order.push_back(searched[i]);
  return out;
}

RankedTargets SearchTop(const std::vector<ScaleSearch>& scales, const PdsSettings& settings, std::size_t top,
                        std::size_t* searched) {
  const std::size_t n = scales.empty() ? 0 : scales.front().targets.size();
  RankedTargets out;
  out.tallies.resize(n);
  out.matches.assign(scales.size(), std::vector<TargetMatch>(n));
  // The query's features searched at each scale (fast mode: its most distinctive ones), and
  // what every search of them shares.
  std::vector<PdsFeatures> fast(scales.size());
  std::vector<std::vector<int>> rows(scales.size());
  std::vector<const PdsFeatures*> query(scales.size());
  std::vector<std::vector<double>> reach(scales.size());
  for (std::size_t s = 0; s < scales.size(); ++s) {
    query[s] = scales[s].query;
    if (settings.fast) {
      rows[s] = SelectSpread(query[s]->positions, *scales[s].query_priority, settings.min_length * query[s]->ravg,
                             settings.fast_features);
      fast[s] = SubsetFeatures(*query[s], rows[s]);
      query[s] = &fast[s];
    }
    reach[s] = RankReach(*query[s], settings);
  }
  // Every target's bounds, each scale's x its weight, summed over the scales in their order:
  // the most (weighted) correspondences, their least cost, and the least penalized cost.
  struct TallyBound {
    double credit = 0, cost = 0, penalized = 0;
  };
  std::vector<TallyBound> bound(n);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 4), [&](const tbb::blocked_range<std::size_t>& range) {
    for (std::size_t t = range.begin(); t != range.end(); ++t) {
      for (std::size_t s = 0; s < scales.size(); ++s) {
        const MatchBound b = BoundMatch(*query[s], *scales[s].targets[t], settings, reach[s]);
        const double w = scales[s].weight;
        bound[t].credit += w * b.size;
        bound[t].cost += w * b.cost;
        bound[t].penalized += w * b.penalized;
      }
    }
  });
  const double miss = settings.missing_cost;
  std::vector<std::size_t> order(n);
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    if (miss > 0) {
      if (bound[a].penalized != bound[b].penalized) return bound[a].penalized < bound[b].penalized;
    } else {
      if (bound[a].credit != bound[b].credit) return bound[a].credit > bound[b].credit;
      if (bound[a].cost != bound[b].cost) return bound[a].cost < bound[b].cost;
    }
    return a < b;
  });
  // The targets found so far, ranked as OrderByTally ranks them (ties by position).
  const auto before = [&](std::size_t a, std::size_t b) {
    return OrderedBefore(out.tallies[a], a, out.tallies[b], b, miss);
  };
  std::vector<std::size_t> best;
  std::size_t count = 0;
  for (std::size_t t : order) {
    if (top == 0) break;
    if (best.size() >= top) {
      // A target beats the top-th only with more correspondences, or as many (then each scale
      // of weight > 0 holds its bound, so its cost is at least the cost bound) at a lower or
      // equal cost (correspondences and costs weighted by their scales' weights, all >= 0).
      // With a missing cost, it beats it only with a penalized cost at most the top-th's, and
      // its bound is a least penalized cost.
      const TargetTally& last = out.tallies[best[top - 1]];
      // (The slack covers sums of the same terms in another order.)
      if (miss > 0) {
        const double score = PenalizedCost(last, miss);
        if (bound[t].penalized > score + 1e-9 * (1 + std::abs(score))) break;
      } else if (bound[t].credit < last.credit ||
                 (bound[t].credit == last.credit && bound[t].cost > last.cost + 1e-9 * (1 + std::abs(last.cost)))) {
        break;
      }
    }
    tbb::parallel_for(std::size_t{0}, scales.size(), [&](std::size_t s) {
      std::vector<TargetMatch> found = PriorityDrivenSearch(*query[s], {scales[s].targets[t]}, settings, 1);
      if (settings.fast) {
        for (Correspondence& c : found[0].pairs) c.query = rows[s][static_cast<std::size_t>(c.query)];
      }
      out.matches[s][t] = std::move(found[0]);
    });
    for (std::size_t s = 0; s < scales.size(); ++s) AddToTally(out.matches[s][t], &out.tallies[t], scales[s].weight);
    ++count;
    best.insert(std::upper_bound(best.begin(), best.end(), t, before), t);
    if (best.size() > top) best.pop_back();
  }
  out.order = std::move(best);
  if (searched != nullptr) *searched = count;
  return out;
}

Result<std::vector<std::size_t>> ScalesToSearch(const std::vector<double>& scales, const PdsSettings& settings) {
  if (!settings.scale_weights.empty() && settings.scale_weights.size() != scales.size()) {
    return Status::InvalidArgument("query scale_weights: " + std::to_string(settings.scale_weights.size()) +
                                   " weights given for the database's " + std::to_string(scales.size()) +
                                   " scales (one per scale, in their order)");
  }
  std::vector<std::size_t> out;
  for (std::size_t k = 0; k < scales.size(); ++k) {
    if (settings.scales.empty() ||
        std::find(settings.scales.begin(), settings.scales.end(), scales[k]) != settings.scales.end()) {
      out.push_back(k);
    }
  }
  if (out.empty()) {
    std::ostringstream have;
    for (std::size_t k = 0; k < scales.size(); ++k) have << (k ? ", " : "") << scales[k];
    return Status::InvalidArgument("none of the requested scales is one of the database's (" + have.str() + ")");
  }
  return out;
}

double ScaleWeight(const PdsSettings& settings, std::size_t scale) {
  return settings.scale_weights.empty() ? 1.0 : settings.scale_weights[scale];
}

}  // namespace shapedb::engine
