// Feature selection (§5.1.2): greedily keep the highest-priority descriptors whose positions
// are at least minlength from every one already kept. Priority is distinction for the
// distinctive selection, a random number or the negated likelihood for the comparisons.
#pragma once

#include <cstdint>
#include <vector>

#include "shapedb/descriptors.h"

namespace shapedb::engine {

// Indices of the kept points in the order chosen. Ties in priority go to the lower index;
// max_count 0 keeps every point the distance rule allows.
[[nodiscard]] std::vector<int> SelectSpread(const PointMatrix& positions, const std::vector<double>& priority,
                                            double minlength, int max_count = 0);

// Uniform random priorities for n points, deterministic by seed.
[[nodiscard]] std::vector<double> RandomPriorities(int n, std::uint64_t seed);

}  // namespace shapedb::engine
