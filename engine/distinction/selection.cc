#include "engine/distinction/selection.h"

#include <algorithm>
#include <numeric>

#include "engine/common/random.h"

namespace shapedb::engine {

std::vector<int> SelectSpread(const PointMatrix& positions, const std::vector<double>& priority, double minlength,
                              int max_count) {
  const auto n = static_cast<int>(priority.size());
  std::vector<int> order(static_cast<std::size_t>(n));
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
    return priority[static_cast<std::size_t>(a)] > priority[static_cast<std::size_t>(b)];
  });
  std::vector<int> kept;
  const double min2 = minlength * minlength;
  for (int i : order) {
    if (max_count > 0 && static_cast<int>(kept.size()) >= max_count) break;
    bool far = true;
    for (int k : kept) {
      if ((positions.row(i) - positions.row(k)).squaredNorm() < min2) {
        far = false;
        break;
      }
    }
    if (far) kept.push_back(i);
  }
  return kept;
}

std::vector<double> RandomPriorities(int n, std::uint64_t seed) {
  Rng rng(seed);
  std::vector<double> p(static_cast<std::size_t>(n));
  for (double& v : p) v = rng.Uniform();
  return p;
}

}  // namespace shapedb::engine
