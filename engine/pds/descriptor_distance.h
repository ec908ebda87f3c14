// The descriptor distance of priority-driven search, defined to the bit so that a vectorized
// loop, an early exit and a test oracle all agree: squared component differences summed in
// float in four lanes, lane l taking the components k = l (mod 4) in increasing order, the
// lanes then added as (l0 + l1) + (l2 + l3). Every file that computes it (the engine's and the
// tests') is compiled with -ffp-contract=off, so no -march contracts the sums into fused
// multiply-adds.
#pragma once

#include <cstring>
#include <limits>

namespace shapedb::engine {

namespace detail {

using FloatLanes = float __attribute__((vector_size(16)));

inline FloatLanes LoadLanes(const float* p) {
  FloatLanes v;
  std::memcpy(&v, p, sizeof v);
  return v;
}

inline float AddLanes(FloatLanes s) { return (s[0] + s[1]) + (s[2] + s[3]); }

}  // namespace detail

// The squared distance of the d-vectors a and b into *out, or false as soon as a prefix of
// the components already exceeds `limit` (a squared distance; +infinity never stops). A
// prefix's sum is at most the whole sum (each lane only grows and the additions round
// monotonically), so false means the whole squared distance exceeds `limit` too.
inline bool SquaredDistanceWithin(const float* a, const float* b, int d, double limit, float* out) {
  detail::FloatLanes s = {0, 0, 0, 0};
  int k = 0;
  while (k + 16 <= d) {
    for (int m = 0; m < 4; ++m, k += 4) {
      const detail::FloatLanes e = detail::LoadLanes(a + k) - detail::LoadLanes(b + k);
      s += e * e;
    }
    if (static_cast<double>(detail::AddLanes(s)) > limit) return false;
  }
  for (; k + 4 <= d; k += 4) {
    const detail::FloatLanes e = detail::LoadLanes(a + k) - detail::LoadLanes(b + k);
    s += e * e;
  }
  for (; k < d; ++k) {
    const float e = a[k] - b[k];
    s[k & 3] += e * e;
  }
  *out = detail::AddLanes(s);
  return true;
}

// The L2 distance of the d-vectors a and b as priority-driven search measures it.
[[nodiscard]] double DescriptorDistance(const float* a, const float* b, int d);

}  // namespace shapedb::engine
