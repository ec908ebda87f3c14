// Priority-driven search (§5.1, Figure 5.2): the optimal k-feature match between a query and
// every target, found best-first through one priority queue over all targets.
//
// A match is a set of k feature correspondences; its cost is the sum of its correspondence
// costs (alpha_rank C_rank^gamma_rank + alpha_radius C_radius^2 + alpha_normal C_normal^2) and
// of the chord costs of its k(k-1)/2 pairs (alpha_length C_length^2 + alpha_orient C_orient^2).
// Every term is non-negative, so a partial match's cost bounds all its extensions from below.
// Correspondences of a target are sorted by cost and matches are enumerated as increasing
// index sets through lazy "generator" entries (prefix, next index) keyed by the prefix's cost
// plus that correspondence's cost — a lower bound on everything they can produce. The first
// complete match popped for a target is therefore its optimum; the search stops after c.
#pragma once

#include <cstdint>
#include <vector>

#include "engine/pds/features.h"
#include "engine/pds/settings.h"

namespace shapedb::engine {

struct Correspondence {
  int query = 0;   // feature index in the query's set
  int target = 0;  // feature index in the target's set
  double cost = 0;
};

struct TargetMatch {
  bool complete = false;  // a k-feature match satisfying every threshold was found
  double cost = 0;        // of the complete match, or of the best partial one
  int size = 0;           // correspondences in that match
  std::vector<Correspondence> pairs;
};

struct PdsStats {
  std::int64_t correspondences = 0;  // plausible pairwise correspondences created
  std::int64_t pushes = 0;
  std::int64_t pops = 0;
};

// The cost of one pairwise correspondence, or a negative value when a threshold rejects it
// (cheapest terms are tested first). `distance` is the L2 distance of the descriptors.
[[nodiscard]] double CorrespondenceCost(const PdsFeatures& q, int qi, const PdsFeatures& t, int ti, double distance,
                                        const PdsSettings& p);

// The chord cost between correspondences a and b of one match, or negative when rejected
// (lengths or orientations inconsistent, or features closer than min_length).
[[nodiscard]] double ChordCost(const PdsFeatures& q, const PdsFeatures& t, const Correspondence& a,
                               const Correspondence& b, const PdsSettings& p);

// All plausible correspondences between query and target, sorted by cost (ties by indices),
// at the distances DescriptorDistance gives (engine/pds/descriptor_distance.h).
[[nodiscard]] std::vector<Correspondence> PlausibleCorrespondences(const PdsFeatures& query, const PdsFeatures& target,
                                                                   const PdsSettings& params);
// Each feature's rank reach under params.max_rank (RankToDifference::ReachWithin; +infinity
// without a threshold or RTDs), and the same search given the query's (one per query
// feature), computed once per query.
[[nodiscard]] std::vector<double> RankReach(const PdsFeatures& features, const PdsSettings& params);
[[nodiscard]] std::vector<Correspondence> PlausibleCorrespondences(const PdsFeatures& query, const PdsFeatures& target,
                                                                   const PdsSettings& params,
                                                                   const std::vector<double>& query_reach);

// Bounds on the best match between query and target, from their plausible correspondences
// alone (no search): `size`, the most correspondences any match can hold, min(k, the query
// features with at least one plausible correspondence; a match pairs distinct query
// features); and `cost`, the sum of the `size` cheapest of those features' cheapest
// correspondences, a lower bound on the cost of any match of that size (chords cost >= 0);
// and `penalized`, a lower bound on cost - params.missing_cost x size over matches of every
// size up to `size` (0 when missing_cost is 0): a match of m correspondences costs at least the
// m cheapest, so the least is the sum of min(c - missing_cost, 0) over the `size` cheapest c.
struct MatchBound {
  int size = 0;
  double cost = 0;
  double penalized = 0;
};
// `query_reach` is RankReach(query, params).
[[nodiscard]] MatchBound BoundMatch(const PdsFeatures& query, const PdsFeatures& target, const PdsSettings& params,
                                    const std::vector<double>& query_reach);

// Priority-driven search of the query against every target; result[i] is target i's best match.
// The search stops once `complete_matches` distinct targets have their optimal complete match;
// with complete_matches >= #targets every target gets its optimal complete match when one
// exists, and every other its deepest, cheapest partial match.
[[nodiscard]] std::vector<TargetMatch> PriorityDrivenSearch(const PdsFeatures& query,
                                                            const std::vector<const PdsFeatures*>& targets,
                                                            const PdsSettings& params, int complete_matches,
                                                            PdsStats* stats = nullptr);

// What PriorityDrivenSearch gives a target, by exhaustive enumeration of every subset of
// plausible correspondences, for tests: the optimal complete match when one exists, else the
// deepest partial match, the cheapest of that depth (size 0, cost 0 when there is none).
[[nodiscard]] TargetMatch ExhaustiveBestMatch(const PdsFeatures& query, const PdsFeatures& target,
                                              const PdsSettings& params);

}  // namespace shapedb::engine
