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
  RankToDifference() = default;
  // From the n distances of a retrieval list sorted ascending.
  static RankToDifference FromSorted(const float* sorted, int n);
  // From stored values: ranks as RtdRanks(n), one non-decreasing distance per rank.
  RankToDifference(std::vector<int> ranks, std::vector<float> distances)
      : ranks_(std::move(ranks)), distances_(std::move(distances)) {}

  // Where distance d falls: 0 at d = 0, linear up to rank 1 at the best match's distance,
  // linear between stored ranks, and n for anything beyond the worst match.
  [[nodiscard]] double Rank(double d) const;

  [[nodiscard]] const std::vector<int>& ranks() const { return ranks_; }
  [[nodiscard]] const std::vector<float>& distances() const { return distances_; }
  [[nodiscard]] bool empty() const { return distances_.empty(); }

 private:
  std::vector<int> ranks_;
  std::vector<float> distances_;
};

}  // namespace shapedb::engine
