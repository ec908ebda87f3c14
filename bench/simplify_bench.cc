// Simplification side by side (dissertation §8.1): OpenMesh's plain quadrics (ModQuadricT),
// meshoptimizer's meshopt_simplify and distinction-weighted quadrics, at shares of each mesh's
// faces, over the meshes of a built database. For each: the faces reached, the time, and the
// symmetric Hausdorff and mean surface distances to the original (bench/surface_distance.h), in
// units of the mesh radius R, measured separately over the distinctive region (vertices in the
// top 35% of distinction at the scale) and the rest.
//
//   build/bench/bench_simplify --db .data/psb.db [--every K | --ids 5,97] [--budgets 0.02,0.05,0.1]
//       [--scale 0.25] [--csv FILE] [--export DIR --cla FILE] [--figure PNG --figure-ids 5,9,12]
//
// --export writes every simplified mesh as DIR/<method>-<budget>/db/<id/100>/m<id>/m<id>.off
// (the benchmark's layout, named by the mesh's model id) with a copy of the .cla, for
// bench/run_simplify.sh to rebuild and evaluate; --figure renders the chosen meshes (rows) as
// original | quadrics | meshoptimizer | distinction at the middle budget, coloured by
// distinction.
#include <meshoptimizer.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <map>
#include <mutex>
#include <sstream>
#include <string>
#include <vector>

#include <tbb/parallel_for.h>

#include "bench/surface_distance.h"
#include "engine/distinction/vertex_distinction.h"
#include "engine/eval/image.h"
#include "engine/eval/render.h"
#include "engine/simplify/half_edge_mesh.h"
#include "shapedb/shapedb.h"

namespace {

using namespace shapedb;
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

const char* const kMethods[] = {"quadrics", "meshopt", "distinction"};
constexpr int kMethodCount = 3;

double Since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

std::vector<double> ParseList(const std::string& s) {
  std::vector<double> out;
  std::stringstream in(s);
  std::string item;
  while (std::getline(in, item, ',')) out.push_back(std::stod(item));
  return out;
}

// meshopt_simplify on the mesh welded by position (it needs shared vertices), target_error 1
// (no error bound: the face budget decides), then the unused vertices dropped.
Mesh MeshoptSimplify(const Mesh& mesh, std::size_t target_faces) {
  const Mesh w = engine::WeldByPosition(mesh);
  std::vector<float> positions;
  for (Eigen::Index i = 0; i < w.V.rows(); ++i) {
    for (int k = 0; k < 3; ++k) positions.push_back(static_cast<float>(w.V(i, k)));
  }
  std::vector<unsigned int> indices;
  for (Eigen::Index f = 0; f < w.F.rows(); ++f) {
    for (int k = 0; k < 3; ++k) indices.push_back(static_cast<unsigned int>(w.F(f, k)));
  }
  std::vector<unsigned int> out(indices.size());
  float error = 0;
  const std::size_t n = meshopt_simplify(out.data(), indices.data(), indices.size(), positions.data(),
                                         static_cast<std::size_t>(w.V.rows()), 3 * sizeof(float), target_faces * 3,
                                         1.0f, 0, &error);
  Mesh s;
  std::vector<int> remap(static_cast<std::size_t>(w.V.rows()), -1);
  std::vector<int> kept;
  for (std::size_t i = 0; i < n; ++i) {
    int& r = remap[out[i]];
    if (r < 0) {
      r = static_cast<int>(kept.size());
      kept.push_back(static_cast<int>(out[i]));
    }
  }
  s.V.resize(static_cast<Eigen::Index>(kept.size()), 3);
  for (std::size_t i = 0; i < kept.size(); ++i) s.V.row(static_cast<Eigen::Index>(i)) = w.V.row(kept[i]);
  s.F.resize(static_cast<Eigen::Index>(n / 3), 3);
  for (std::size_t i = 0; i < n; ++i) s.F(static_cast<Eigen::Index>(i / 3), static_cast<int>(i % 3)) = remap[out[i]];
  return s;
}

struct Cell {
  // Sums over meshes (means printed), and the time.
  double faces_share = 0, over_budget = 0;
  double h_distinct = 0, h_rest = 0, m_distinct = 0, m_rest = 0, h_all = 0, m_all = 0;
  std::vector<double> seconds;
  int meshes = 0;
};

double Median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

std::string BudgetName(double b) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", 100 * b);
  return buf;
}

std::string ModelId(const std::string& name) {
  return name.size() > 1 && name[0] == 'm' ? name.substr(1) : name;
}

}  // namespace

int main(int argc, char** argv) {
  std::string path, csv, export_dir, cla, figure;
  std::vector<double> budgets = {0.02, 0.05, 0.10};
  std::vector<double> figure_ids, ids;
  double scale = 0.25;
  int every = 1;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i];
    if (a == "--db") path = argv[i + 1];
    else if (a == "--every") every = std::stoi(argv[i + 1]);
    else if (a == "--budgets") budgets = ParseList(argv[i + 1]);
    else if (a == "--scale") scale = std::stod(argv[i + 1]);
    else if (a == "--csv") csv = argv[i + 1];
    else if (a == "--export") export_dir = argv[i + 1];
    else if (a == "--cla") cla = argv[i + 1];
    else if (a == "--figure") figure = argv[i + 1];
    else if (a == "--figure-ids") figure_ids = ParseList(argv[i + 1]);
    else if (a == "--ids") ids = ParseList(argv[i + 1]);
    else {
      std::fprintf(stderr, "unknown option %s\n", a.c_str());
      return 2;
    }
  }
  if (path.empty()) {
    std::fprintf(stderr, "usage: bench_simplify --db DB [--every K] [--budgets LIST] [--scale S] [--csv FILE] "
                         "[--export DIR --cla FILE] [--figure PNG --figure-ids LIST]\n");
    return 2;
  }
  Options o;
  o.create_if_missing = false;
  o.read_only = true;
  Result<std::unique_ptr<Database>> opened = Database::Open(path, o);
  if (!opened.ok()) {
    std::fprintf(stderr, "%s\n", opened.status().ToString().c_str());
    return 1;
  }
  const Database& db = **opened;
  std::vector<MeshInfo> meshes = db.List().value();
  std::vector<MeshInfo> chosen;
  for (std::size_t i = 0; i < meshes.size(); i += static_cast<std::size_t>(every)) {
    if (ids.empty() || std::find(ids.begin(), ids.end(), static_cast<double>(meshes[i].id)) != ids.end()) {
      chosen.push_back(meshes[i]);
    }
  }
  if (!export_dir.empty()) {
    for (int m = 0; m < kMethodCount; ++m) {
      for (double b : budgets) {
        const fs::path dir = fs::path(export_dir) / (std::string(kMethods[m]) + "-" + BudgetName(b));
        fs::create_directories(dir);
        if (!cla.empty()) fs::copy_file(cla, dir / fs::path(cla).filename(), fs::copy_options::overwrite_existing);
      }
    }
  }
  std::vector<std::vector<Cell>> cells(static_cast<std::size_t>(kMethodCount), std::vector<Cell>(budgets.size()));
  std::mutex mu;
  std::FILE* csv_file = csv.empty() ? nullptr : std::fopen(csv.c_str(), "w");
  if (csv_file) {
    std::fprintf(csv_file, "id,name,faces,method,budget,target,reached,seconds,hausdorff_distinctive,hausdorff_rest,"
                           "mean_distinctive,mean_rest\n");
  }
  struct FigureRow {
    MeshId id;
    std::vector<engine::RgbImage> images;
  };
  std::vector<FigureRow> figure_rows;
  const double figure_budget = budgets[budgets.size() / 2];
  const auto start = Clock::now();
  std::size_t skipped = 0;
  tbb::parallel_for(std::size_t{0}, chosen.size(), [&](std::size_t i) {
    const MeshInfo& info = chosen[i];
    Result<Mesh> geometry = db.GetGeometry(info.id);
    Result<SurfaceDistinction> d = db.GetSurfaceDistinction(info.id, scale);
    if (!geometry.ok() || !d.ok()) {
      std::lock_guard<std::mutex> lock(mu);
      ++skipped;
      return;
    }
    Mesh mesh = *geometry;
    (void)ValidateMesh(mesh, info.name);
    const std::vector<double>& vd = d->vertex_scores;
    // The distinctive region: the top 35% of vertices by distinction.
    std::vector<double> sorted = vd;
    std::sort(sorted.begin(), sorted.end());
    const double threshold = sorted[static_cast<std::size_t>(0.65 * static_cast<double>(sorted.size() - 1))];
    std::vector<char> distinctive(vd.size());
    for (std::size_t v = 0; v < vd.size(); ++v) distinctive[v] = vd[v] >= threshold;
    const double R = d->radius;
    const auto faces = static_cast<std::size_t>(mesh.F.rows());
    const bool in_figure = std::find(figure_ids.begin(), figure_ids.end(), static_cast<double>(info.id)) !=
                           figure_ids.end();
    FigureRow row{info.id, {}};
    const engine::View view = engine::FitView(mesh);
    const bench::SurfaceComparer comparer(mesh, distinctive);
    const auto heat_of = [&](const Mesh& s) {
      // Each vertex of a simplification keeps a position of the original: its distinction.
      std::map<std::array<double, 3>, double> at;
      for (Eigen::Index v = 0; v < mesh.V.rows(); ++v) at[{mesh.V(v, 0), mesh.V(v, 1), mesh.V(v, 2)}] = vd[static_cast<std::size_t>(v)];
      std::vector<double> out;
      for (Eigen::Index v = 0; v < s.V.rows(); ++v) {
        const auto it = at.find({s.V(v, 0), s.V(v, 1), s.V(v, 2)});
        out.push_back(it == at.end() ? sorted.front() : it->second);
      }
      out.push_back(sorted.front());  // the original's range, so the colours compare
      out.push_back(sorted.back());
      std::vector<std::array<std::uint8_t, 3>> c = engine::HeatColors(out);
      c.resize(static_cast<std::size_t>(s.V.rows()));
      return c;
    };
    if (in_figure) {
      const auto c = heat_of(mesh);
      row.images.push_back(engine::RenderView(mesh, view, 200, &c));
    }
    for (std::size_t b = 0; b < budgets.size(); ++b) {
      const std::size_t target = std::max<std::size_t>(4, static_cast<std::size_t>(budgets[b] * static_cast<double>(faces)));
      if (target >= faces) continue;
      for (int m = 0; m < kMethodCount; ++m) {
        const auto t = Clock::now();
        Mesh s;
        if (m == 1) {
          s = MeshoptSimplify(mesh, target);
        } else {
          Result<SimplifyResult> r = SimplifyMesh(
              mesh, vd,
              {.faces = target, .weighting = m == 0 ? SimplifyWeighting::kNone : SimplifyWeighting::kDistinction});
          if (!r.ok()) continue;
          s = std::move(r->mesh);
        }
        const double seconds = Since(t);
        if (s.F.rows() == 0) continue;
        const bench::SurfaceComparison c = comparer.Compare(s);
        if (in_figure && budgets[b] == figure_budget) {
          const auto colors = heat_of(s);
          row.images.push_back(engine::RenderView(s, view, 200, &colors));
        }
        if (!export_dir.empty()) {
          const std::string id = ModelId(info.name);
          const fs::path dir = fs::path(export_dir) / (std::string(kMethods[m]) + "-" + BudgetName(budgets[b])) / "db" /
                               std::to_string(std::atoll(id.c_str()) / 100) / ("m" + id);
          fs::create_directories(dir);
          (void)WriteMeshFile((dir / ("m" + id + ".off")).string(), s);
        }
        std::lock_guard<std::mutex> lock(mu);
        Cell& cell = cells[static_cast<std::size_t>(m)][b];
        const double reached = static_cast<double>(s.F.rows());
        cell.faces_share += reached / static_cast<double>(target);
        cell.over_budget += reached > static_cast<double>(target);
        cell.h_distinct += c.distinctive.hausdorff / R;
        cell.h_rest += c.rest.hausdorff / R;
        cell.m_distinct += c.distinctive.mean / R;
        cell.m_rest += c.rest.mean / R;
        cell.h_all += c.all.hausdorff / R;
        cell.m_all += c.all.mean / R;
        cell.seconds.push_back(seconds);
        ++cell.meshes;
        if (csv_file) {
          std::fprintf(csv_file, "%llu,%s,%zu,%s,%g,%zu,%lld,%.4f,%.6g,%.6g,%.6g,%.6g\n",
                       static_cast<unsigned long long>(info.id), info.name.c_str(), faces, kMethods[m], budgets[b],
                       target, static_cast<long long>(s.F.rows()), seconds, c.distinctive.hausdorff / R,
                       c.rest.hausdorff / R, c.distinctive.mean / R, c.rest.mean / R);
        }
      }
    }
    if (in_figure) {
      std::lock_guard<std::mutex> lock(mu);
      figure_rows.push_back(std::move(row));
    }
  });
  if (csv_file) std::fclose(csv_file);
  std::printf("%zu meshes (every %d of %zu), %zu without distinction skipped, scale %g, %.0f s\n\n", chosen.size(),
              every, meshes.size(), skipped, scale, Since(start));
  std::printf("distances in %% of the mesh radius R, means over meshes; distinctive = top 35%% of vertices\n\n");
  std::printf("| budget | method | meshes | faces / target | over target | Hausdorff distinctive | Hausdorff rest | "
              "mean distinctive | mean rest | mean all | median s |\n|---|---|---|---|---|---|---|---|---|---|---|\n");
  for (std::size_t b = 0; b < budgets.size(); ++b) {
    for (int m = 0; m < kMethodCount; ++m) {
      const Cell& c = cells[static_cast<std::size_t>(m)][b];
      const double n = std::max(1, c.meshes);
      std::printf("| %s%% | %s | %d | %.3f | %.1f%% | %.3f | %.3f | %.4f | %.4f | %.4f | %.4f |\n",
                  BudgetName(budgets[b]).c_str(), kMethods[m], c.meshes, c.faces_share / n, 100 * c.over_budget / n,
                  100 * c.h_distinct / n, 100 * c.h_rest / n, 100 * c.m_distinct / n, 100 * c.m_rest / n,
                  100 * c.m_all / n, Median(c.seconds));
    }
  }
  if (!figure.empty() && !figure_rows.empty()) {
    std::sort(figure_rows.begin(), figure_rows.end(), [](const FigureRow& a, const FigureRow& b) { return a.id < b.id; });
    const int cols = 1 + kMethodCount, tile = 200;
    engine::RgbImage out(cols * tile, static_cast<int>(figure_rows.size()) * tile);
    for (std::size_t r = 0; r < figure_rows.size(); ++r) {
      for (std::size_t c = 0; c < figure_rows[r].images.size() && c < static_cast<std::size_t>(cols); ++c) {
        const engine::RgbImage& img = figure_rows[r].images[c];
        for (int y = 0; y < tile; ++y) {
          for (int x = 0; x < tile; ++x) {
            const std::uint8_t* p = &img.rgb[(static_cast<std::size_t>(y) * tile + x) * 3];
            out.Set(static_cast<int>(c) * tile + x, static_cast<int>(r) * tile + y, p[0], p[1], p[2]);
          }
        }
      }
    }
    if (Status s = engine::WritePng(figure, out); !s.ok()) std::fprintf(stderr, "%s\n", s.ToString().c_str());
    std::printf("\nfigure: %s (rows: meshes; columns: original, quadrics, meshopt, distinction at %s%%)\n",
                figure.c_str(), BudgetName(figure_budget).c_str());
  }
  return 0;
}
