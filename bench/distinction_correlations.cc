// The table of §4.2.3: correlation of distinction with other would-be importance measures —
// distance from the centre of mass, surface area inside the region, descriptor likelihood —
// per scale, over every descriptor of every classified mesh of a built database. As in the
// dissertation, each mesh's mean distinction (and mean measure) is subtracted first.
//
//   build/bench/bench_distinction_correlations --db .data/psb.db
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "shapedb/shapedb.h"

namespace {

struct Acc {
  double sxy = 0, sxx = 0, syy = 0;
  void Add(const std::vector<double>& x, const std::vector<double>& y) {
    double mx = 0, my = 0;
    for (std::size_t i = 0; i < x.size(); ++i) {
      mx += x[i];
      my += y[i];
    }
    mx /= static_cast<double>(x.size());
    my /= static_cast<double>(y.size());
    for (std::size_t i = 0; i < x.size(); ++i) {
      sxy += (x[i] - mx) * (y[i] - my);
      sxx += (x[i] - mx) * (x[i] - mx);
      syy += (y[i] - my) * (y[i] - my);
    }
  }
  [[nodiscard]] double r() const { return sxx > 0 && syy > 0 ? sxy / std::sqrt(sxx * syy) : 0; }
};

}  // namespace

int main(int argc, char** argv) {
  std::string path = ".data/psb.db";
  for (int i = 1; i + 1 < argc; i += 2) {
    if (std::string(argv[i]) == "--db") path = argv[i + 1];
  }
  shapedb::Options o;
  o.create_if_missing = false;
  auto db = shapedb::Database::Open(path, o);
  if (!db.ok()) {
    std::fprintf(stderr, "%s\n", db.status().ToString().c_str());
    return 1;
  }
  const std::vector<double> scales = (*db)->descriptor_config().scales;
  std::vector<Acc> distance(scales.size()), area(scales.size()), likelihood(scales.size());
  std::vector<double> area_fraction(scales.size(), 0.0);  // mean share of the surface inside a region
  std::size_t regions = 0;
  std::size_t meshes = 0;
  for (const shapedb::MeshInfo& m : (*db)->List().value()) {
    if (m.class_name.empty()) continue;
    auto dist = (*db)->GetDistinction(m.id);
    if (!dist.ok()) {
      std::fprintf(stderr, "mesh %s: %s (run shapedb build)\n", m.name.c_str(), dist.status().ToString().c_str());
      return 1;
    }
    const shapedb::StoredDescriptors d = (*db)->GetDescriptors(m.id).value();
    const shapedb::Mesh geometry = (*db)->GetGeometry(m.id).value();
    // Dense area samples: a region's surface area is the total area times the fraction of
    // samples inside its sphere.
    shapedb::DescriptorOptions dense;
    dense.points = 4096;
    dense.scales = {1.0};
    dense.sd = dense.hsd = dense.fsd = false;
    const shapedb::ShapeDescription s = shapedb::Describe(geometry, dense).value();
    ++meshes;
    for (std::size_t k = 0; k < scales.size(); ++k) {
      const auto& sc = dist->scales[k];
      std::vector<double> score, dx, ax, lx;
      const double r2 = std::pow(scales[k] * d.radius, 2);
      for (Eigen::Index p = 0; p < d.positions.rows(); ++p) {
        score.push_back(sc.scores[static_cast<std::size_t>(p)]);
        dx.push_back((d.positions.row(p).transpose() - m.stats.center).norm());
        std::size_t inside = 0;
        for (Eigen::Index q = 0; q < s.positions.rows(); ++q)
          inside += (s.positions.row(q) - d.positions.row(p)).squaredNorm() <= r2;
        ax.push_back(m.stats.area * static_cast<double>(inside) / static_cast<double>(s.positions.rows()));
        area_fraction[k] += static_cast<double>(inside) / static_cast<double>(s.positions.rows());
        if (k == 0) ++regions;
        lx.push_back(sc.likelihood[static_cast<std::size_t>(p)]);
      }
      distance[k].Add(dx, score);
      area[k].Add(ax, score);
      likelihood[k].Add(lx, score);
    }
  }
  std::printf("correlation r of distinction with other measures (%zu classified meshes, per-mesh means removed)\n",
              meshes);
  std::printf("%-8s %10s %12s %12s %16s\n", "scale", "distance", "surface area", "likelihood", "area inside (%)");
  for (std::size_t k = 0; k < scales.size(); ++k) {
    std::printf("%-8.2f %10.3f %12.3f %12.3f %16.1f\n", scales[k], distance[k].r(), area[k].r(), likelihood[k].r(),
                100.0 * area_fraction[k] / static_cast<double>(std::max<std::size_t>(regions, 1)));
  }
  std::printf("(dissertation, PSB, scale 1.0: distance -0.04, surface area 0.07, likelihood 0.04)\n");
  return 0;
}
