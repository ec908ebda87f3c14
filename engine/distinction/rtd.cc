#include "engine/distinction/rtd.h"

#include <algorithm>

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

double RankToDifference::Rank(double d) const {
  if (distances_.empty()) return 0.0;
  if (d <= 0) return 0.0;
  // First stored distance at or beyond d, compared in double so that the segment found
  // always brackets d.
  const auto it = std::lower_bound(distances_.begin(), distances_.end(), d,
                                   [](float stored, double value) { return static_cast<double>(stored) < value; });
  if (it == distances_.end()) return ranks_.back();
  const auto i = static_cast<std::size_t>(it - distances_.begin());
  const double hi_d = distances_[i], hi_r = ranks_[i];
  const double lo_d = i == 0 ? 0.0 : distances_[i - 1], lo_r = i == 0 ? 0.0 : ranks_[i - 1];
  if (hi_d <= lo_d) return hi_r;
  return std::clamp(lo_r + (hi_r - lo_r) * (d - lo_d) / (hi_d - lo_d), lo_r, hi_r);
}

}  // namespace shapedb::engine
