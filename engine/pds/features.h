// The shape features one object brings to priority-driven search at one scale (§5.1): for each
// feature its position, normal, compressed descriptor and rank-to-difference mapping, plus
// what the geometric cost terms need from the object (RAVG, centre, mean chord length).
#pragma once

#include <vector>

#include "engine/descriptors/spherical_harmonics.h"
#include "engine/distinction/rtd.h"
#include "shapedb/descriptors.h"

namespace shapedb::engine {

struct PdsFeatures {
  PointMatrix positions;              // #F by 3
  PointMatrix normals;                // #F by 3, unit (sign arbitrary)
  RowMatrixXf descriptors;            // #F by d (PCA coordinates)
  std::vector<RankToDifference> rtd;  // #F mappings (may be empty when rank costs are off)
  std::vector<int> source_index;      // #F: index of each feature among the object's sample points
                                      // (Finish() numbers them 0.. when left empty)
  std::vector<double> distinction;    // #F distinction scores in [0, 1] (predicted where the object
                                      // is unclassified), or empty: what the distinction weight of a
                                      // target's correspondence costs reads (PdsSettings)
  double ravg = 1;                    // mean distance of the object's sample points to its centre
  double mean_chord = 1;              // mean distance between pairs of its sample points
  Eigen::Vector3d center = Eigen::Vector3d::Zero();

  // Derived per feature by Finish(): R / RAVG and |r_hat . n|.
  std::vector<double> radius_ratio;
  std::vector<double> radial_normal;

  [[nodiscard]] int size() const { return static_cast<int>(positions.rows()); }
  // Computes the derived per-feature terms; call after filling the fields.
  void Finish();
};

// The mean distance between all pairs of points (#P by 3), the L-bar of C_length.
[[nodiscard]] double MeanChordLength(const PointMatrix& points);

// The features of rows `rows` of an object's full set (positions, normals, descriptors, RTDs
// and scores).
[[nodiscard]] PdsFeatures SubsetFeatures(const PdsFeatures& all, const std::vector<int>& rows);

}  // namespace shapedb::engine
