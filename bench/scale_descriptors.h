// One scale's compressed descriptors of a built database, mesh by mesh, and perturbed copies of
// them: the benches' stand-in for a larger collection of real descriptors (bench_ann_lists,
// bench_query_rtd).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include "engine/common/random.h"
#include "shapedb/shapedb.h"

namespace shapedb::bench {

struct ScaleDescriptors {
  int d = 0;
  std::vector<std::uint64_t> mesh_ids;   // per mesh
  std::vector<std::vector<float>> rows;  // per mesh, #P by d, row-major
};

// The database's compressed descriptors at `scale` (of the type its distinction was built on,
// FSD without one). Fails when the scale is not the database's or a mesh is not compressed.
inline Result<ScaleDescriptors> LoadScaleDescriptors(const Database& db, double scale) {
  const std::vector<double> scales = db.descriptor_config().scales;
  const auto k = static_cast<std::size_t>(std::find(scales.begin(), scales.end(), scale) - scales.begin());
  if (k == scales.size()) return Status::InvalidArgument("the database has no scale " + std::to_string(scale));
  const Result<DistinctionInfo> info = db.GetDistinctionInfo();
  const DescriptorType type = info.ok() ? info->descriptor : DescriptorType::kFsd;
  ScaleDescriptors c;
  SHAPEDB_ASSIGN_OR_RETURN(const std::vector<MeshInfo> meshes, db.List());
  for (const MeshInfo& m : meshes) {
    SHAPEDB_ASSIGN_OR_RETURN(const StoredDescriptors s, db.GetDescriptors(m.id));
    const DescriptorMatrix& x = s.compressed[static_cast<int>(type)][k];
    if (x.size() == 0) return Status::FailedPrecondition("mesh " + m.name + " is not compressed (run shapedb build)");
    c.d = static_cast<int>(x.cols());
    std::vector<float> rows;
    for (Eigen::Index p = 0; p < x.rows(); ++p)
      for (Eigen::Index j = 0; j < x.cols(); ++j) rows.push_back(static_cast<float>(x(p, j)));
    c.mesh_ids.push_back(m.id);
    c.rows.push_back(std::move(rows));
  }
  return c;
}

// Every coordinate's standard deviation over all of c's rows.
inline std::vector<double> CoordinateDeviations(const ScaleDescriptors& c) {
  const auto d = static_cast<std::size_t>(c.d);
  std::vector<double> mean(d, 0.0), sd(d, 0.0);
  std::size_t n = 0;
  for (const auto& rows : c.rows)
    for (std::size_t i = 0; i < rows.size(); ++i) mean[i % d] += rows[i], n += (i % d == 0);
  for (auto& v : mean) v /= static_cast<double>(n);
  for (const auto& rows : c.rows)
    for (std::size_t i = 0; i < rows.size(); ++i) sd[i % d] += std::pow(rows[i] - mean[i % d], 2);
  for (auto& v : sd) v = std::sqrt(v / static_cast<double>(n));
  return sd;
}

// One perturbed copy of rows: Gaussian noise of `noise` times each coordinate's deviation.
inline std::vector<float> PerturbedCopy(std::vector<float> rows, const std::vector<double>& sd, double noise,
                                        engine::Rng* rng) {
  for (std::size_t i = 0; i < rows.size(); ++i) rows[i] += static_cast<float>(noise * sd[i % sd.size()] * rng->Normal());
  return rows;
}

// Adds `copies` perturbed copies of every mesh of c (ids above every stored one), drawing the
// noise from rng.
inline void AddPerturbedCopies(ScaleDescriptors* c, int copies, double noise, engine::Rng* rng) {
  if (copies <= 0 || c->rows.empty()) return;
  const std::vector<double> sd = CoordinateDeviations(*c);
  const std::size_t originals = c->rows.size();
  std::uint64_t next_id = *std::max_element(c->mesh_ids.begin(), c->mesh_ids.end()) + 1;
  for (int copy = 0; copy < copies; ++copy) {
    for (std::size_t m = 0; m < originals; ++m) {
      c->rows.push_back(PerturbedCopy(c->rows[m], sd, noise, rng));
      c->mesh_ids.push_back(next_id++);
    }
  }
}

}  // namespace shapedb::bench
