// Dimensions of the global descriptors (DescribeGlobal, shapedb/descriptors.h): GHSD is one
// HSD (region_descriptors.h's kHsdDim); D2 and Shells are histograms of this many bins.
#pragma once

namespace shapedb::engine {

inline constexpr int kGlobalHistogramBins = 64;

}  // namespace shapedb::engine
