#include "engine/distinction/rtd.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace shapedb::engine {

std::vector<int> RtdRanks(int n) {
  std::vector<int> ranks;
  for (int r = 1; r < n; r *= 2) ranks.push_back(r);
  if (n >= 1) ranks.push_back(n);
  return ranks;
}

RankToDifference RankToDifference::FromSorted(const float* sorted, int n) {
  RankToDifference out;
  out.ranks_ = RtdRanks(n);
  out.distances_.reserve(out.ranks_.size());
  for (int r : out.ranks_) out.distances_.push_back(sorted[r - 1]);
  return out;
}

RankToDifference RankToDifference::FromWeighted(const float* sorted, const float* weights, int count, int n) {
  RankToDifference out;
  out.ranks_ = RtdRanks(n);
  out.distances_.reserve(out.ranks_.size());
  std::vector<double> placed(static_cast<std::size_t>(count));
  double before = 0;
  for (int i = 0; i < count; ++i) {
    const double w = weights[i];
    placed[static_cast<std::size_t>(i)] = before + (w + 1) / 2;
    before += w;
  }
  int j = 0;  // the first placed at or beyond the rank: ranks ascend, so j only moves on
  for (int r : out.ranks_) {
    while (j < count && placed[static_cast<std::size_t>(j)] < r) ++j;
    float d = 0;
    if (count == 0) {
      d = 0;
    } else if (j == count) {
      d = sorted[count - 1];
    } else if (placed[static_cast<std::size_t>(j)] == r) {
      d = sorted[j];  // exactly: with unit weights every rank is one of these
    } else if (j == 0) {
      d = static_cast<float>(sorted[0] * (r / placed[0]));
    } else {
      const double r0 = placed[static_cast<std::size_t>(j - 1)], r1 = placed[static_cast<std::size_t>(j)];
      const double t = (r - r0) / (r1 - r0);
      d = static_cast<float>(sorted[j - 1] + t * (static_cast<double>(sorted[j]) - sorted[j - 1]));
    }
    // Rounding must not let the mapping decrease.
    if (!out.distances_.empty()) d = std::max(d, out.distances_.back());
    out.distances_.push_back(d);
  }
  return out;
}

namespace {

// Least-squares slope of ln(rank) over ln(distance) through the stored points whose rank is
// at least `from` (0 when the points do not determine one).
double PowerLawSlope(const std::vector<int>& ranks, const std::vector<float>& distances, int from) {
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  int n = 0;
  for (std::size_t i = 0; i < ranks.size(); ++i) {
    if (ranks[i] < from || !(distances[i] > 0)) continue;
    const double x = std::log(static_cast<double>(distances[i])), y = std::log(static_cast<double>(ranks[i]));
    sx += x, sy += y, sxx += x * x, sxy += x * y, ++n;
  }
  const double den = n * sxx - sx * sx;
  if (n < 2 || !(den > 0)) return 0;
  return (n * sxy - sx * sy) / den;
}

}  // namespace

RankToDifference::RankToDifference(std::vector<int> ranks, std::vector<float> distances, int others)
    : ranks_(std::move(ranks)), distances_(std::move(distances)) {
  if (ranks_.empty() || distances_.size() != ranks_.size() || others <= ranks_.back()) return;
  tail_limit_ = others;
  // Fitted through the last two stored ranks, L/2 and L: on the PSB training set that
  // predicts the ranks 2L .. n best (bench/rtd_tail_bench.cc: median error a factor 1.2 at
  // L = 128, against 1.3 for a fit over ranks >= L/8 and 4 for no tail). Without a usable
  // fit (all distances equal, or a prefix of one rank) the tail is a step to `others`, as
  // steep as the data allow.
  const double slope = PowerLawSlope(ranks_, distances_, std::max(1, ranks_.back() / 2));
  tail_exponent_ = slope > 0 ? std::min(slope, kMaxTailExponent) : kMaxTailExponent;
}

double RankToDifference::Rank(double d) const {
  if (distances_.empty()) return 0.0;
  if (d <= 0) return 0.0;
  // First stored distance at or beyond d, compared in double so that the segment found
  // always brackets d.
  const auto it = std::lower_bound(distances_.begin(), distances_.end(), d,
                                   [](float stored, double value) { return static_cast<double>(stored) < value; });
  if (it == distances_.end()) {
    const double last_r = ranks_.back(), last_d = distances_.back();
    if (tail_exponent_ <= 0) return last_r;
    if (!(last_d > 0)) return tail_limit_;
    return std::min(tail_limit_, last_r * std::pow(d / last_d, tail_exponent_));
  }
  const auto i = static_cast<std::size_t>(it - distances_.begin());
  const double hi_d = distances_[i], hi_r = ranks_[i];
  const double lo_d = i == 0 ? 0.0 : distances_[i - 1], lo_r = i == 0 ? 0.0 : ranks_[i - 1];
  if (hi_d <= lo_d) return hi_r;
  return std::clamp(lo_r + (hi_r - lo_r) * (d - lo_d) / (hi_d - lo_d), lo_r, hi_r);
}

double RankToDifference::ReachWithin(double rank) const {
  constexpr double kInf = std::numeric_limits<double>::infinity();
  if (distances_.empty()) return kInf;
  // Beyond the first stored distance whose rank exceeds `rank`, Rank is at least that rank
  // (it is non-decreasing, and the tail starts at the last stored rank).
  const auto first = std::upper_bound(ranks_.begin(), ranks_.end(), rank,
                                      [](double value, int stored) { return value < static_cast<double>(stored); });
  if (first != ranks_.end()) return distances_[static_cast<std::size_t>(first - ranks_.begin())];
  const double last_r = ranks_.back(), last_d = distances_.back();
  if (tail_exponent_ <= 0 || tail_limit_ <= rank) return kInf;
  if (!(last_d > 0)) return last_d;
  // Where the tail reaches `rank`, widened far beyond pow's rounding.
  return last_d * std::pow(rank / last_r, 1.0 / tail_exponent_) * (1 + 1e-9);
}

}  // namespace shapedb::engine
