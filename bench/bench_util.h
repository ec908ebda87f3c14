// Small helpers every bench uses: wall time, quantiles (median, p90) and error exit.
#pragma once

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <vector>

#include "shapedb/status.h"

namespace shapedb::bench {

using Clock = std::chrono::steady_clock;
// Seconds since t.
inline double Since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

// The value at quantile q of v (the element at floor(q n), so 0.5 is the upper median); 0 when empty.
inline double Quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(q * static_cast<double>(v.size())))];
}

// Prints the status to stderr; returns the exit code for main.
inline int Fail(const Status& s) {
  std::fprintf(stderr, "%s\n", s.ToString().c_str());
  return 1;
}

}  // namespace shapedb::bench
