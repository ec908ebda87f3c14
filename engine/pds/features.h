// The shape features one object brings to priority-driven search at one scale (§5.1): for each
// feature its position, normal, compressed descriptor and rank-to-difference mapping, plus
// what the geometric cost terms need from the object (RAVG, centre, mean chord length).
#pragma once

#include <vector>

#include "engine/descriptors/spherical_harmonics.h"
#include "engine/distinction/rtd.h"
#include "shapedb/descriptors.h"

namespace shapedb::engine {

// Another descriptor of the same features, combined with the first per correspondence
// (PdsFeatures::combined).
struct CombinedDescriptor {
  RowMatrixXf descriptors;            // #F by its d (PCA coordinates)
  std::vector<RankToDifference> rtd;  // #F mappings, from that descriptor's own retrieval lists
  double weight = 1;                  // of its rank sum in the mean (the first descriptor's is 1), > 0
};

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
  // More descriptors of the same features, or none (the default). When query and target carry
  // as many, a correspondence's C_rank is the weighted mean of every descriptor's rank sum (the
  // first descriptor's and each of these, each ranked by its own mappings, so the sums compare), and
  // max_rank thresholds that mean: issue 20's descriptors combined per correspondence. The
  // L2 ablation's shape term, candidates and selections stay the first descriptor's.
  std::vector<CombinedDescriptor> combined;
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

// The features of rows `rows` of an object's full set (positions, normals, descriptors, RTDs,
// scores and combined descriptors).
[[nodiscard]] PdsFeatures SubsetFeatures(const PdsFeatures& all, const std::vector<int>& rows);

}  // namespace shapedb::engine
