#include "engine/pds/descriptor_distance.h"

#include <cmath>

namespace shapedb::engine {

double DescriptorDistance(const float* a, const float* b, int d) {
  float squared = 0;
  (void)SquaredDistanceWithin(a, b, d, std::numeric_limits<double>::infinity(), &squared);
  return std::sqrt(static_cast<double>(squared));
}

}  // namespace shapedb::engine
