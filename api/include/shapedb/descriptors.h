// Local and global shape descriptors of a mesh, computed in memory (nothing is stored).
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "shapedb/export.h"
#include "shapedb/mesh.h"
#include "shapedb/status.h"

SHAPEDB_API_BEGIN
namespace shapedb {

// Local descriptor types (SPEC 1.4): per region and shell, SD keeps the degree-0 amplitude
// (32 values), HSD the norm of each degree (32 x 16 = 512), FSD each |a_lm|, m <= l
// (32 x 136 = 4352). Uncompressed, SD distance <= HSD distance <= FSD distance.
enum class DescriptorType : unsigned char { kSd = 0, kHsd = 1, kFsd = 2 };
inline constexpr int kDescriptorTypeCount = 3;

// "sd", "hsd" or "fsd".
[[nodiscard]] const char* DescriptorTypeName(DescriptorType type);
// Dimension of an uncompressed descriptor of type: 32, 512 or 4352.
[[nodiscard]] int DescriptorDimension(DescriptorType type);

// #rows by #cols float matrix, one descriptor per row.
using DescriptorMatrix = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
// #P by 3 matrix of points (or unit normals).
using PointMatrix = Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>;

// The axes of every region's spherical grids. SD and HSD do not depend on them (up to
// sampling); the FSD is invariant only to rotations about the grid's pole.
enum class DescriptorFrame : std::uint8_t {
  kGrid = 0,           // the mesh's own x, y, z (pole = z), as the mesh file gives them
  kPrincipalAxes = 1,  // the mesh's principal axes, the pole along the first (largest variance),
                       // so every mesh's FSDs share a reference direction
};

// "grid" or "principal-axes", the names the descriptor config and the command line use.
[[nodiscard]] const char* DescriptorFrameName(DescriptorFrame frame);
// The frame a name denotes, or nullopt for an unknown name.
[[nodiscard]] std::optional<DescriptorFrame> ParseDescriptorFrame(std::string_view name);

struct DescriptorOptions {
  // Sample points (region centres) per mesh, 16 to 4096.
  int points = 128;
  // Region radii as multiples of the mesh radius R, each in (0, 8].
  std::vector<double> scales = {0.25, 0.5, 1.0, 2.0};
  // Combined with a hash of the geometry, so one mesh always gets the same samples.
  std::uint64_t seed = 0;
  // Gaussian width of the GEDT in voxels; a voxel is the shell spacing of the scale.
  double sigma_voxels = 2.8284271247461903;  // sqrt(8)
  // Axes of the spherical grids. Databases created before this option read back as kGrid.
  DescriptorFrame frame = DescriptorFrame::kPrincipalAxes;
  // Which types to compute.
  bool sd = true;
  bool hsd = true;
  bool fsd = true;
};

// Seconds spent per stage. Rasterize, EDT and Gaussian are wall-clock; sampling and transform
// are summed over the threads that ran them.
struct DescribeTiming {
  double normalize = 0;
  double rasterize = 0;
  double edt = 0;
  double gaussian = 0;
  double sampling = 0;
  double transform = 0;
  double total = 0;  // wall-clock of the whole call
};

struct ShapeDescription {
  PointMatrix positions;     // #P by 3 sample points on the surface
  PointMatrix normals;       // #P by 3 unit normals of the points' triangles (sign arbitrary)
  double radius = 0;         // R of the mesh
  double mean_distance = 0;  // RAVG: mean distance of the points to the centre of mass
  Eigen::Vector3d center = Eigen::Vector3d::Zero();
  std::vector<double> scales;
  // Per scale (same order as `scales`): #P by dimension; empty for types not computed.
  std::vector<DescriptorMatrix> sd, hsd, fsd;
  DescribeTiming timing;

  // The matrix of type at scale index k.
  [[nodiscard]] const DescriptorMatrix& Get(DescriptorType type, std::size_t k) const;
};

// Checks points and scales; InvalidArgument naming the bad field otherwise.
[[nodiscard]] Status ValidateDescriptorOptions(const DescriptorOptions& options);

// Samples mesh and computes its local descriptors at every scale, in parallel on all cores.
// The mesh must be valid (see ValidateMesh).
[[nodiscard]] Result<ShapeDescription> Describe(const Mesh& mesh, const DescriptorOptions& options = {});

// Describes regions centred at given surface points instead of sampled ones (positions and
// normals #P by 3; options.points is ignored). Describe is SampleSurface followed by this.
[[nodiscard]] Result<ShapeDescription> DescribeAt(const Mesh& mesh, const PointMatrix& positions,
                                                  const PointMatrix& normals, const DescriptorOptions& options = {});

// Global descriptors for baselines (§9.7.1), each of unit L2 norm, computed on the mesh
// normalized to its centre of mass and, for D2 and Shells, scaled to a mean surface
// distance of 0.5 from the centre.
struct GlobalDescriptors {
  Eigen::VectorXf ghsd;    // 512: one HSD centred at the centre of mass, radius R
  Eigen::VectorXf d2;      // 64 bins of point-pair distances over [0, 2]
  Eigen::VectorXf shells;  // 64 bins of distances from the centre over [0, 2]
  double seconds = 0;
};

struct GlobalDescriptorOptions {
  std::uint64_t seed = 0;                    // combined with the geometry hash
  int surface_samples = 32768;               // points for D2 and Shells
  int d2_pairs = 1 << 20;                    // random point pairs for D2
  double sigma_voxels = 2.8284271247461903;  // GEDT width for GHSD
};

[[nodiscard]] Result<GlobalDescriptors> DescribeGlobal(const Mesh& mesh, const GlobalDescriptorOptions& options = {});

}  // namespace shapedb
SHAPEDB_API_END
