// Random feature sets for the priority-driven search tests.
#pragma once

#include <vector>

#include "engine/common/random.h"
#include "engine/pds/features.h"

namespace shapedb::engine::testing {

// A random object: n features on a unit-ish blob, random descriptors and RTDs.
inline PdsFeatures RandomObject(Rng& rng, int n, int dim) {
  PdsFeatures f;
  f.positions.resize(n, 3);
  f.normals.resize(n, 3);
  f.descriptors.resize(n, dim);
  for (int i = 0; i < n; ++i) {
    Eigen::Vector3d p(rng.Normal(), rng.Normal(), rng.Normal()), nn(rng.Normal(), rng.Normal(), rng.Normal());
    f.positions.row(i) = p.transpose();
    f.normals.row(i) = nn.normalized().transpose();
    for (int d = 0; d < dim; ++d) f.descriptors(i, d) = static_cast<float>(rng.Normal() * 0.3);
    std::vector<float> sorted(12);
    double acc = 0;
    for (float& v : sorted) {
      acc += rng.Uniform(0.05, 0.3);
      v = static_cast<float>(acc);
    }
    f.rtd.push_back(RankToDifference::FromSorted(sorted.data(), 12));
  }
  f.ravg = 1.2;
  f.mean_chord = MeanChordLength(f.positions);
  f.Finish();
  return f;
}

}  // namespace shapedb::engine::testing
