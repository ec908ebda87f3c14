#include "engine/pds/search.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <queue>

#include "engine/pds/descriptor_distance.h"

namespace shapedb::engine {
namespace {

double Power(double x, double gamma) {
  if (gamma == 2) return x * x;
  if (gamma == 1) return x;
  if (gamma == 4) {
    const double x2 = x * x;
    return x2 * x2;
  }
  return std::pow(x, gamma);
}

// One correspondence added to a prefix: a node of the match tree.
struct Record {
  int parent;  // record index of the prefix, -1 for the root
  int index;   // correspondence index in the target's sorted list
  int size;
  double cost;
};

struct Entry {
  double key;
  int target;
  int record;  // the match (real entry) or the prefix (generator); -1 for the root prefix
  int next;    // generator: the correspondence index to try; -1 for a real match
  bool operator>(const Entry& o) const {
    if (key != o.key) return key > o.key;
    if (target != o.target) return target > o.target;  // deterministic order on ties
    if (record != o.record) return record > o.record;
    return next > o.next;
  }
};

}  // namespace

double CorrespondenceCost(const PdsFeatures& q, int qi, const PdsFeatures& t, int ti, double distance,
                          const PdsSettings& p) {
  const double c_radius =
      std::abs(q.radius_ratio[static_cast<std::size_t>(qi)] - t.radius_ratio[static_cast<std::size_t>(ti)]);
  if (c_radius > p.max_radius) return -1;
  const double c_normal =
      std::abs(q.radial_normal[static_cast<std::size_t>(qi)] - t.radial_normal[static_cast<std::size_t>(ti)]);
  if (c_normal > p.max_normal) return -1;
  double shape = 0;
  // A mesh with no retrieval lists of its own (an unclassified one) has no mapping: its side of
  // C_rank is the other side's, the rank the other feature's list gives the same distance. So
  // such a mesh is neither favoured nor penalized against classified ones, and the rank
  // threshold still holds each side's rank within it.
  const RankToDifference* q_map = q.rtd.empty() ? nullptr : &q.rtd[static_cast<std::size_t>(qi)];
  const RankToDifference* t_map = t.rtd.empty() ? nullptr : &t.rtd[static_cast<std::size_t>(ti)];
  if ((q_map != nullptr || t_map != nullptr) && (p.use_rank || p.max_rank > 0)) {
    // The rank threshold is a plausibility test for L2 costs too, so that the ablation only
    // changes the cost, not which pairs are considered.
    const double q_rank = q_map != nullptr ? q_map->Rank(distance) : t_map->Rank(distance);
    const double t_rank = t_map != nullptr ? t_map->Rank(distance) : q_rank;
    const double c_rank = q_rank + t_rank;
    if (p.max_rank > 0 && c_rank > p.max_rank) return -1;
    shape = p.use_rank ? p.alpha_rank * Power(c_rank, p.gamma_rank) : p.alpha_l2 * Power(distance, p.gamma_l2);
  } else {
    shape = p.alpha_l2 * Power(distance, p.gamma_l2);
  }
  const double cost =
      shape + p.alpha_radius * Power(c_radius, p.gamma_radius) + p.alpha_normal * Power(c_normal, p.gamma_normal);
  if (p.distinction_weight <= 0 || t.distinction.empty()) return cost;
  // Scores are DCG values in [0, 1]; the clamp keeps the factor in [1 - beta, 1], so costs stay
  // non-negative and the search's lower bounds hold.
  const double d = std::clamp(t.distinction[static_cast<std::size_t>(ti)], 0.0, 1.0);
  return cost * (1 - p.distinction_weight * (std::isnan(d) ? 0.0 : d));
}

double ChordCost(const PdsFeatures& q, const PdsFeatures& t, const Correspondence& a, const Correspondence& b,
                 const PdsSettings& p) {
  if (a.query == b.query || a.target == b.target) return -1;
  const Eigen::Vector3d qa = q.positions.row(a.query), qb = q.positions.row(b.query);
  const Eigen::Vector3d ta = t.positions.row(a.target), tb = t.positions.row(b.target);
  const double lq = (qa - qb).norm(), lt = (ta - tb).norm();
  if (lq < p.min_length * q.ravg || lt < p.min_length * t.ravg) return -1;
  const double nq = lq / q.mean_chord, nt = lt / t.mean_chord;
  const double c_length = std::abs(nq - nt) / std::max(nq, nt);
  if (c_length > p.max_length) return -1;
  const Eigen::Vector3d vq = (qb - qa) / lq, vt = (tb - ta) / lt;
  const Eigen::Vector3d nqa = q.normals.row(a.query), nqb = q.normals.row(b.query);
  const Eigen::Vector3d nta = t.normals.row(a.target), ntb = t.normals.row(b.target);
  const double c_orient = std::abs(std::abs(nqa.dot(nqb)) - std::abs(nta.dot(ntb))) +
                          std::abs(std::abs(vq.dot(nqa)) - std::abs(vt.dot(nta))) +
                          std::abs(std::abs(vq.dot(nqb)) - std::abs(vt.dot(ntb)));
  if (c_orient > p.max_orientation) return -1;
  return p.alpha_length * Power(c_length, p.gamma_length) + p.alpha_orient * Power(c_orient, p.gamma_orient);
}

std::vector<double> RankReach(const PdsFeatures& features, const PdsSettings& params) {
  std::vector<double> reach(static_cast<std::size_t>(features.size()), std::numeric_limits<double>::infinity());
  if (params.max_rank <= 0 || features.rtd.empty()) return reach;
  for (int i = 0; i < features.size(); ++i)
    reach[static_cast<std::size_t>(i)] = features.rtd[static_cast<std::size_t>(i)].ReachWithin(params.max_rank);
  return reach;
}

std::vector<Correspondence> PlausibleCorrespondences(const PdsFeatures& query, const PdsFeatures& target,
                                                     const PdsSettings& params) {
  return PlausibleCorrespondences(query, target, params, RankReach(query, params));
}

namespace {

// What a search computes once per query rather than once per target.
struct QueryTerms {
  const PdsFeatures* features = nullptr;
  const std::vector<double>* reach = nullptr;  // RankReach of the query
  // The query's features with a finite radius ratio, ascending by it (ties by index), and
  // those ratios: for a target feature, the features that pass the radius test then form one
  // contiguous run. The rest (non-finite ratios) are tested one by one.
  std::vector<int> by_radius;
  std::vector<double> sorted_radius;
  std::vector<int> irregular;
};

QueryTerms TermsOf(const PdsFeatures& query, const std::vector<double>& reach) {
  QueryTerms q;
  q.features = &query;
  q.reach = &reach;
  for (int i = 0; i < query.size(); ++i) {
    (std::isfinite(query.radius_ratio[static_cast<std::size_t>(i)]) ? q.by_radius : q.irregular).push_back(i);
  }
  std::sort(q.by_radius.begin(), q.by_radius.end(), [&](int a, int b) {
    const double ra = query.radius_ratio[static_cast<std::size_t>(a)],
                 rb = query.radius_ratio[static_cast<std::size_t>(b)];
    return ra != rb ? ra < rb : a < b;
  });
  for (int i : q.by_radius) q.sorted_radius.push_back(query.radius_ratio[static_cast<std::size_t>(i)]);
  return q;
}

// Appends the plausible correspondences of q and `target` to `out`, unsorted. Pairs are
// tested in the order of their cost's terms, cheapest first, and each test is the one
// CorrespondenceCost makes, so the result is exactly the pairs it accepts:
// - The radius test |r_q - r_t| > max_radius: q - r_t rounds monotonically in q, so the
//   query features that pass it are one run of the radius-sorted order, found by bisection.
// - The normal test, per feature of that run.
// - The rank reach: a pair whose distance is beyond either feature's reach (where its RTD
//   alone passes the rank threshold) cannot be plausible. The distance stops early once a
//   prefix of its components is beyond the nearer reach.
// - CorrespondenceCost decides the rest.
void AppendPlausible(const QueryTerms& q, const PdsFeatures& target, const PdsSettings& params,
                     std::vector<Correspondence>& out) {
  const PdsFeatures& query = *q.features;
  const int nt = target.size();
  const auto d = static_cast<int>(query.descriptors.cols());
  if (query.size() == 0 || nt == 0 || target.descriptors.cols() != d) return;
  constexpr double kInf = std::numeric_limits<double>::infinity();
  // Each side's reach is a necessary test wherever C_rank includes that side's rank (both
  // sides, or one side twice when the other has no mapping: see CorrespondenceCost).
  const bool q_threshold = params.max_rank > 0 && !query.rtd.empty();
  const bool t_threshold = params.max_rank > 0 && !target.rtd.empty();
  const double max_radius = params.max_radius, max_normal = params.max_normal;
  const auto try_pair = [&](int i, int j, double t_normal, double t_reach) {
    if (std::abs(query.radial_normal[static_cast<std::size_t>(i)] - t_normal) > max_normal) return;
    const double q_reach = q_threshold ? (*q.reach)[static_cast<std::size_t>(i)] : kInf;
    const double nearer = std::min(q_reach, t_reach);
    // Stop only where the distance is certainly beyond: a margin far above sqrt's rounding.
    const double limit = nearer * nearer * (1 + 1e-12);
    float squared = 0;
    if (!SquaredDistanceWithin(query.descriptors.row(i).data(), target.descriptors.row(j).data(), d, limit, &squared))
      return;
    const double distance = std::sqrt(static_cast<double>(squared));
    if (distance > q_reach || distance > t_reach) return;
    const double cost = CorrespondenceCost(query, i, target, j, distance, params);
    if (cost >= 0) out.push_back(Correspondence{i, j, cost});
  };
  for (int j = 0; j < nt; ++j) {
    const double t_radius = target.radius_ratio[static_cast<std::size_t>(j)];
    const double t_normal = target.radial_normal[static_cast<std::size_t>(j)];
    const double t_reach = t_threshold ? target.rtd[static_cast<std::size_t>(j)].ReachWithin(params.max_rank) : kInf;
    if (!std::isfinite(t_radius) || std::isnan(max_radius)) {
      for (int i = 0; i < query.size(); ++i) {
        if (!(std::abs(query.radius_ratio[static_cast<std::size_t>(i)] - t_radius) > max_radius))
          try_pair(i, j, t_normal, t_reach);
      }
      continue;
    }
    const auto first = std::partition_point(q.sorted_radius.begin(), q.sorted_radius.end(),
                                            [&](double r) { return r - t_radius < -max_radius; });
    const auto last =
        std::partition_point(first, q.sorted_radius.end(), [&](double r) { return r - t_radius <= max_radius; });
    for (auto it = first; it != last; ++it)
      try_pair(q.by_radius[static_cast<std::size_t>(it - q.sorted_radius.begin())], j, t_normal, t_reach);
    for (int i : q.irregular) {
      if (!(std::abs(query.radius_ratio[static_cast<std::size_t>(i)] - t_radius) > max_radius))
        try_pair(i, j, t_normal, t_reach);
    }
  }
}

void SortByCost(std::vector<Correspondence>& list) {
  std::sort(list.begin(), list.end(), [](const Correspondence& a, const Correspondence& b) {
    if (a.cost != b.cost) return a.cost < b.cost;
    if (a.query != b.query) return a.query < b.query;
    return a.target < b.target;
  });
}

}  // namespace

std::vector<Correspondence> PlausibleCorrespondences(const PdsFeatures& query, const PdsFeatures& target,
                                                     const PdsSettings& params,
                                                     const std::vector<double>& query_reach) {
  const QueryTerms q = TermsOf(query, query_reach);
  std::vector<Correspondence> out;
  AppendPlausible(q, target, params, out);
  SortByCost(out);
  return out;
}

MatchBound BoundMatch(const PdsFeatures& query, const PdsFeatures& target, const PdsSettings& params,
                      const std::vector<double>& query_reach) {
  const QueryTerms q = TermsOf(query, query_reach);
  std::vector<Correspondence> plausible;
  AppendPlausible(q, target, params, plausible);
  // Each query feature's cheapest correspondence, then the k cheapest of those.
  std::vector<double> cheapest(static_cast<std::size_t>(query.size()), std::numeric_limits<double>::infinity());
  for (const Correspondence& c : plausible) {
    double& v = cheapest[static_cast<std::size_t>(c.query)];
    v = std::min(v, c.cost);
  }
  std::vector<double> costs;
  for (double v : cheapest) {
    if (std::isfinite(v)) costs.push_back(v);
  }
  MatchBound b;
  b.size = std::min(params.k, static_cast<int>(costs.size()));
  std::partial_sort(costs.begin(), costs.begin() + b.size, costs.end());
  for (int i = 0; i < b.size; ++i) {
    b.cost += costs[static_cast<std::size_t>(i)];
    b.penalized += std::min(costs[static_cast<std::size_t>(i)] - params.missing_cost, 0.0);
  }
  return b;
}

std::vector<TargetMatch> PriorityDrivenSearch(const PdsFeatures& query, const std::vector<const PdsFeatures*>& targets,
                                              const PdsSettings& params, int complete_matches, PdsStats* stats) {
  const int n = static_cast<int>(targets.size());
  complete_matches = std::max(1, complete_matches);
  std::vector<TargetMatch> result(static_cast<std::size_t>(n));
  std::vector<std::vector<Correspondence>> corr(static_cast<std::size_t>(n));
  PdsStats local;
  PdsStats& st = stats ? *stats : local;
  std::priority_queue<Entry, std::vector<Entry>, std::greater<Entry>> queue;
  const std::vector<double> query_reach = RankReach(query, params);
  const QueryTerms terms = TermsOf(query, query_reach);
  for (int t = 0; t < n; ++t) {
    AppendPlausible(terms, *targets[static_cast<std::size_t>(t)], params, corr[static_cast<std::size_t>(t)]);
    SortByCost(corr[static_cast<std::size_t>(t)]);
    st.correspondences += static_cast<std::int64_t>(corr[static_cast<std::size_t>(t)].size());
    if (!corr[static_cast<std::size_t>(t)].empty())
      queue.push(Entry{corr[static_cast<std::size_t>(t)][0].cost, t, -1, 0});
  }
  std::vector<Record> records;
  std::vector<char> done(static_cast<std::size_t>(n), 0);
  std::vector<int> best_partial(static_cast<std::size_t>(n), -1);  // deepest, then cheapest, record per target
  // Upper bound: once c distinct targets have complete matches in the queue, the c-th smallest
  // of their best complete costs bounds every match that can still enter the best c.
  std::vector<double> complete_cost(static_cast<std::size_t>(n), std::numeric_limits<double>::infinity());
  int with_complete = 0;
  double upper = std::numeric_limits<double>::infinity();
  const auto bound = [&] { return upper; };
  const auto offer_complete = [&](int t, double cost) {
    double& known = complete_cost[static_cast<std::size_t>(t)];
    if (cost >= known) return;
    if (std::isinf(known)) ++with_complete;
    known = cost;
    if (with_complete < complete_matches) return;
    std::vector<double> finite;
    finite.reserve(static_cast<std::size_t>(with_complete));
    for (double v : complete_cost) {
      if (!std::isinf(v)) finite.push_back(v);
    }
    std::nth_element(finite.begin(), finite.begin() + (complete_matches - 1), finite.end());
    upper = finite[static_cast<std::size_t>(complete_matches - 1)];
  };
  // Bounds from complete matches are compared with a little slack: the same match summed in
  // another order may differ in the last bit, and must not be pruned against itself.
  const auto above = [](double key, double limit) { return key > limit + 1e-9 * (1.0 + std::abs(limit)); };
  // A quick greedy complete match per target bounds that target's search from the start: no
  // entry costlier than a complete match the target is known to have can lead to its optimum,
  // so the best-first search only explores what could beat it.
  for (int t = 0; t < n; ++t) {
    const std::vector<Correspondence>& list = corr[static_cast<std::size_t>(t)];
    constexpr int kSeeds = 8;
    for (int seed = 0; seed < std::min<int>(kSeeds, static_cast<int>(list.size())); ++seed) {
      std::vector<int> chosen = {seed};
      double cost = list[static_cast<std::size_t>(seed)].cost;
      for (int j = seed + 1; j < static_cast<int>(list.size()) && static_cast<int>(chosen.size()) < params.k; ++j) {
        double add = list[static_cast<std::size_t>(j)].cost;
        bool ok = true;
        for (int i : chosen) {
          const double chord = ChordCost(query, *targets[static_cast<std::size_t>(t)],
                                         list[static_cast<std::size_t>(i)], list[static_cast<std::size_t>(j)], params);
          if (chord < 0) {
            ok = false;
            break;
          }
          add += chord;
        }
        if (!ok) continue;
        chosen.push_back(j);
        cost += add;
      }
      if (static_cast<int>(chosen.size()) == params.k) offer_complete(t, cost);
    }
  }
  const auto pairs_of = [&](int record, int t) {
    std::vector<Correspondence> out;
    for (int r = record; r >= 0; r = records[static_cast<std::size_t>(r)].parent) {
      out.push_back(
          corr[static_cast<std::size_t>(t)][static_cast<std::size_t>(records[static_cast<std::size_t>(r)].index)]);
    }
    std::reverse(out.begin(), out.end());
    return out;
  };
  int completes = 0;
  while (!queue.empty() && completes < complete_matches) {
    if (static_cast<std::int64_t>(queue.size()) > params.max_queue) break;
    const Entry e = queue.top();
    queue.pop();
    ++st.pops;
    const auto t = static_cast<std::size_t>(e.target);
    if (done[t]) continue;
    if (above(e.key, bound())) break;              // nothing left can enter the best c
    if (above(e.key, complete_cost[t])) continue;  // cannot beat a complete match this target has
    const std::vector<Correspondence>& list = corr[t];
    if (e.next < 0) {
      const Record& m = records[static_cast<std::size_t>(e.record)];
      if (m.size == params.k) {
        done[t] = 1;
        ++completes;
        result[t] = TargetMatch{true, m.cost, m.size, pairs_of(e.record, e.target)};
        continue;
      }
      if (m.index + 1 < static_cast<int>(list.size())) {
        const double key = m.cost + list[static_cast<std::size_t>(m.index + 1)].cost;
        if (!above(key, complete_cost[t])) {
          queue.push(Entry{key, e.target, e.record, m.index + 1});
          ++st.pushes;
        }
      }
      continue;
    }
    // A generator: try list[next] on the prefix, and queue the generator of the next index.
    const double prefix_cost = e.record < 0 ? 0.0 : records[static_cast<std::size_t>(e.record)].cost;
    const int prefix_size = e.record < 0 ? 0 : records[static_cast<std::size_t>(e.record)].size;
    if (e.next + 1 < static_cast<int>(list.size())) {
      const double key = prefix_cost + list[static_cast<std::size_t>(e.next + 1)].cost;
      if (!above(key, complete_cost[t])) {
        queue.push(Entry{key, e.target, e.record, e.next + 1});
        ++st.pushes;
      }
    }
    const Correspondence& add = list[static_cast<std::size_t>(e.next)];
    double cost = prefix_cost + add.cost;
    bool ok = true;
    for (int r = e.record; r >= 0 && ok; r = records[static_cast<std::size_t>(r)].parent) {
      const double chord = ChordCost(
          query, *targets[t], list[static_cast<std::size_t>(records[static_cast<std::size_t>(r)].index)], add, params);
      if (chord < 0)
        ok = false;
      else
        cost += chord;
    }
    if (!ok || above(cost, bound()) || above(cost, complete_cost[t])) continue;
    records.push_back(Record{e.record, e.next, prefix_size + 1, cost});
    const int id = static_cast<int>(records.size()) - 1;
    const int best = best_partial[t];
    if (best < 0 || records.back().size > records[static_cast<std::size_t>(best)].size ||
        (records.back().size == records[static_cast<std::size_t>(best)].size &&
         cost < records[static_cast<std::size_t>(best)].cost)) {
      best_partial[t] = id;
    }
    if (records.back().size == params.k) offer_complete(e.target, cost);
    queue.push(Entry{cost, e.target, id, -1});
    ++st.pushes;
  }
  for (int t = 0; t < n; ++t) {
    TargetMatch& r = result[static_cast<std::size_t>(t)];
    if (r.complete || best_partial[static_cast<std::size_t>(t)] < 0) continue;
    const Record& b = records[static_cast<std::size_t>(best_partial[static_cast<std::size_t>(t)])];
    r = TargetMatch{false, b.cost, b.size, pairs_of(best_partial[static_cast<std::size_t>(t)], t)};
  }
  return result;
}

TargetMatch ExhaustiveBestMatch(const PdsFeatures& query, const PdsFeatures& target, const PdsSettings& params) {
  const std::vector<Correspondence> list = PlausibleCorrespondences(query, target, params);
  TargetMatch best;
  std::vector<int> chosen;
  // The deepest match, the cheapest of that depth: a complete one when any exists.
  std::function<void(int, double)> recurse = [&](int from, double cost) {
    const int size = static_cast<int>(chosen.size());
    if (size > 0 && (size > best.size || (size == best.size && cost < best.cost))) {
      best.complete = size == params.k;
      best.cost = cost;
      best.size = size;
      best.pairs.clear();
      for (int i : chosen) best.pairs.push_back(list[static_cast<std::size_t>(i)]);
    }
    if (size == params.k) return;
    for (int j = from; j < static_cast<int>(list.size()); ++j) {
      double c = cost + list[static_cast<std::size_t>(j)].cost;
      bool ok = true;
      for (int i : chosen) {
        const double chord =
            ChordCost(query, target, list[static_cast<std::size_t>(i)], list[static_cast<std::size_t>(j)], params);
        if (chord < 0) {
          ok = false;
          break;
        }
        c += chord;
      }
      if (!ok) continue;
      chosen.push_back(j);
      recurse(j + 1, c);
      chosen.pop_back();
    }
  };
  recurse(0, 0.0);
  return best;
}

}  // namespace shapedb::engine
