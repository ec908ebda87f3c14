// SD, HSD and FSD of spherical regions of a GEDT grid, from one spherical-harmonic
// transform per shell (SPEC 1.4): 32 shells at radii (j + 0.5) voxels, so a region spans 32
// voxels of radius and the grid's voxel is the shell spacing.
#pragma once

#include <vector>

#include "engine/descriptors/gedt.h"
#include "engine/descriptors/spherical_harmonics.h"

namespace shapedb::engine {

inline constexpr int kShellCount = 32;
inline constexpr int kBandwidth = 16;  // degrees 0..15, a 32 x 32 angular grid per shell
inline constexpr int kSdDim = kShellCount;
inline constexpr int kHsdDim = kShellCount * kBandwidth;
inline constexpr int kFsdDim = kShellCount * kBandwidth * (kBandwidth + 1) / 2;

struct DescriptorKinds {
  bool sd = true;
  bool hsd = true;
  bool fsd = true;
};

// #regions by dimension matrices; a kind not asked for stays empty. Every region's three
// descriptors are divided by the same scalar, the L2 norm of its HSD (equal to that of its
// FSD), so that uncompressed ||SD|| distances <= ||HSD|| distances <= ||FSD|| distances.
struct RegionDescriptors {
  RowMatrixXf sd, hsd, fsd;
};

struct RegionTiming {
  double sampling = 0;   // trilinear sampling of the spherical grids
  double transform = 0;  // spherical-harmonic transforms and amplitudes
};

// The shared transform for bandwidth kBandwidth, built once (thread-safe static).
[[nodiscard]] const SphericalHarmonicTransform& DefaultTransform();

// Describes the regions centred at `centers` (voxel coordinates of grid), in parallel. `axes`
// is a 3 by 3 rotation whose columns are the grid's x, y and z (the pole) in grid coordinates.
void DescribeRegions(const GedtGrid& grid, const std::vector<Eigen::Vector3d>& centers, DescriptorKinds kinds,
                     RegionDescriptors* out, RegionTiming* timing = nullptr,
                     const Eigen::Matrix3d& axes = Eigen::Matrix3d::Identity());

}  // namespace shapedb::engine
