#include "engine/pds/features.h"

#include <cmath>

namespace shapedb::engine {

void PdsFeatures::Finish() {
  if (source_index.size() != static_cast<std::size_t>(size())) {
    source_index.resize(static_cast<std::size_t>(size()));
    for (int i = 0; i < size(); ++i) source_index[static_cast<std::size_t>(i)] = i;
  }
  radius_ratio.resize(static_cast<std::size_t>(size()));
  radial_normal.resize(static_cast<std::size_t>(size()));
  for (int i = 0; i < size(); ++i) {
    const Eigen::Vector3d r = positions.row(i).transpose() - center;
    const double len = r.norm();
    radius_ratio[static_cast<std::size_t>(i)] = ravg > 0 ? len / ravg : 0.0;
    radial_normal[static_cast<std::size_t>(i)] = len > 0 ? std::abs(r.dot(normals.row(i).transpose())) / len : 0.0;
  }
}

double MeanChordLength(const PointMatrix& points) {
  const Eigen::Index n = points.rows();
  if (n < 2) return 1.0;
  double sum = 0;
  for (Eigen::Index i = 0; i < n; ++i) {
    for (Eigen::Index j = i + 1; j < n; ++j) sum += (points.row(i) - points.row(j)).norm();
  }
  return sum / (0.5 * static_cast<double>(n) * static_cast<double>(n - 1));
}

PdsFeatures SubsetFeatures(const PdsFeatures& all, const std::vector<int>& rows) {
  PdsFeatures out;
  const auto n = static_cast<Eigen::Index>(rows.size());
  out.positions.resize(n, 3);
  out.normals.resize(n, 3);
  out.descriptors.resize(n, all.descriptors.cols());
  for (Eigen::Index i = 0; i < n; ++i) {
    const int r = rows[static_cast<std::size_t>(i)];
    out.positions.row(i) = all.positions.row(r);
    out.normals.row(i) = all.normals.row(r);
    out.descriptors.row(i) = all.descriptors.row(r);
    if (!all.rtd.empty()) out.rtd.push_back(all.rtd[static_cast<std::size_t>(r)]);
    if (!all.distinction.empty()) out.distinction.push_back(all.distinction[static_cast<std::size_t>(r)]);
    out.source_index.push_back(all.source_index.empty() ? r : all.source_index[static_cast<std::size_t>(r)]);
  }
  out.ravg = all.ravg;
  out.mean_chord = all.mean_chord;
  out.center = all.center;
  out.Finish();
  return out;
}

}  // namespace shapedb::engine
