// Rank-to-difference mappings (§5.1.2): for one descriptor, the distances at which the meshes
// of its retrieval list appear at ranks 1, 2, 4, 8, ... and at the last rank n, so that any
// distance can be turned back into an (interpolated) rank position: 1 is the best match,
// n (the number of other meshes) the worst.
#pragma once

#include <vector>

namespace shapedb::engine {

// The ranks kept for a list of n other meshes: 1, 2, 4, ..., the largest power of two below
// n, then n itself (n >= 1).
[[nodiscard]] std::vector<int> RtdRanks(int n);

class RankToDifference {
 public:
  // The steepest tail: at d = 1.1 d_L it already passes 400 L.
  static constexpr double kMaxTailExponent = 64;

  RankToDifference() = default;
  // From the n distances of a retrieval list sorted ascending.
  static RankToDifference FromSorted(const float* sorted, int n);
  // From a stratified sample of a list of n distances: `count` distances sorted ascending, the
  // i-th standing for weights[i] of the list's (1 where measured for its own mesh, more for one
  // drawn to stand for others), the weights summing to about n. Each sampled distance is placed
  // at its mid-rank (the weight before it, plus (w + 1) / 2), and the distance at each rank of
  // RtdRanks(n) is interpolated between the placed ones (from 0 below the first, the last one
  // beyond the last). With every weight 1 it is exactly FromSorted.
  static RankToDifference FromWeighted(const float* sorted, const float* weights, int count, int n);
  // From stored values: ranks as RtdRanks(L), one non-decreasing distance per rank. When the
  // list ranks `others` > L meshes (a maintained, R-truncated prefix), distances beyond the
  // L-th are extrapolated (see Rank); otherwise the mapping is the whole list.
  RankToDifference(std::vector<int> ranks, std::vector<float> distances, int others = 0);

  // Where distance d falls: 0 at d = 0, linear up to rank 1 at the best match's distance,
  // linear between stored ranks, and the last rank for anything beyond the worst match - or,
  // for a prefix of a longer list, L (d / d_L)^m capped at `others`, where m is the power-law
  // exponent fitted to the prefix (the number of meshes within distance d of a descriptor
  // grows like d^m): without that tail every distance beyond the prefix maps to L, C_rank
  // saturates and the rank threshold of priority-driven search rejects nothing.
  [[nodiscard]] double Rank(double d) const;

  // A distance beyond which Rank exceeds `rank` (+infinity when it never does): a cheap
  // necessary test for a rank threshold, which priority-driven search applies to millions of
  // feature pairs per query before computing any rank.
  [[nodiscard]] double ReachWithin(double rank) const;

  [[nodiscard]] const std::vector<int>& ranks() const { return ranks_; }
  [[nodiscard]] const std::vector<float>& distances() const { return distances_; }
  [[nodiscard]] bool empty() const { return distances_.empty(); }
  // The exponent of the extrapolated tail (0: the mapping is the whole list).
  [[nodiscard]] double tail_exponent() const { return tail_exponent_; }
  // The `others` it was made with when it is a prefix of a longer list, else 0: with ranks()
  // and distances(), what makes the same mapping again.
  [[nodiscard]] int others() const { return static_cast<int>(tail_limit_); }

 private:
  std::vector<int> ranks_;
  std::vector<float> distances_;
  double tail_exponent_ = 0;  // > 0 only for a prefix of a longer list
  double tail_limit_ = 0;     // the number of meshes the whole list ranks
};

}  // namespace shapedb::engine
