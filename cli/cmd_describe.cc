// shapedb describe (descriptors of a mesh file, nothing stored) and shapedb build.
#include <cstdio>
#include <set>

#include "cli/commands.h"
#include "cli/flags.h"
#include "cli/progress.h"

namespace shapedb::cli {
namespace {

// "0.25", "0.5", "1.0", "2.0": the shortest form, with at least one decimal.
std::string ScaleName(double s) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", s);
  std::string out = buf;
  if (out.find_first_of(".e") == std::string::npos) out += ".0";
  return out;
}

nlohmann::json Rows(const DescriptorMatrix& m) {
  nlohmann::json rows = nlohmann::json::array();
  for (Eigen::Index r = 0; r < m.rows(); ++r) {
    rows.push_back(std::vector<float>(m.row(r).data(), m.row(r).data() + m.cols()));
  }
  return rows;
}

class DescribeCommand : public Command {
 public:
  CLI::App* Register(CLI::App& app) override {
    CLI::App* c = app.add_subcommand("describe", "Compute the descriptors of a mesh file (nothing is stored)");
    c->add_option("file", file_, "Mesh file")->required();
    // The types are --type, which names the global descriptors too.
    AddFlags(c, &options_, {"sd", "hsd", "fsd"});
    c->add_option("--type", types_, "sd, hsd, fsd, ghsd, d2 or shells (repeatable; default sd hsd fsd)")
        ->check(CLI::IsMember({"sd", "hsd", "fsd", "ghsd", "d2", "shells"}));
    AddJsonFlag(c, "Print JSON: a summary, or with --type the points and the full uncompressed descriptors of those types");
    return c;
  }

  int Run(const Context&) override {
    Result<ImportedMesh> mesh = ReadMeshFile(file_);
    if (!mesh.ok()) return Fail(mesh.status());
    std::set<std::string> types(types_.begin(), types_.end());
    if (types.empty()) types = {"sd", "hsd", "fsd"};
    DescriptorOptions o = options_;
    o.sd = types.contains("sd");
    o.hsd = types.contains("hsd");
    o.fsd = types.contains("fsd");
    const bool local = o.sd || o.hsd || o.fsd;
    const bool global = types.contains("ghsd") || types.contains("d2") || types.contains("shells");
    Result<ShapeDescription> d = local ? Describe(mesh->mesh, o) : Result<ShapeDescription>(ShapeDescription{});
    if (!d.ok()) return Fail(d.status());
    Result<GlobalDescriptors> g =
        global ? DescribeGlobal(mesh->mesh, {.seed = o.seed}) : Result<GlobalDescriptors>(GlobalDescriptors{});
    if (!g.ok()) return Fail(g.status());

    // Without --type, a summary: the full descriptors of a 128-point mesh are tens of MB.
    if (JsonMode() && types_.empty()) {
      nlohmann::json descriptors = nlohmann::json::object();
      for (DescriptorType t : {DescriptorType::kSd, DescriptorType::kHsd, DescriptorType::kFsd}) {
        if (!types.contains(DescriptorTypeName(t))) continue;
        nlohmann::json per_scale = nlohmann::json::object();
        for (std::size_t k = 0; k < d->scales.size(); ++k) {
          const DescriptorMatrix& m = d->Get(t, k);
          per_scale[ScaleName(d->scales[k])] = {{"rows", m.rows()}, {"dim", m.cols()},
                                                {"mean_norm", m.rowwise().norm().mean()}};
        }
        descriptors[DescriptorTypeName(t)] = per_scale;
      }
      PrintJson({{"file", file_},
                 {"vertices", mesh->mesh.V.rows()},
                 {"triangles", mesh->mesh.F.rows()},
                 {"points", d->positions.rows()},
                 {"radius", d->radius},
                 {"mean_distance", d->mean_distance},
                 {"descriptors", descriptors},
                 {"seconds", d->timing.total},
                 {"note", "a summary; --type sd|hsd|fsd|ghsd|d2|shells prints those descriptors in full"}});
      return 0;
    }
    if (JsonMode()) {
      nlohmann::json points = nlohmann::json::array();
      for (Eigen::Index i = 0; i < d->positions.rows(); ++i) {
        points.push_back({{"position", {d->positions(i, 0), d->positions(i, 1), d->positions(i, 2)}},
                          {"normal", {d->normals(i, 0), d->normals(i, 1), d->normals(i, 2)}}});
      }
      nlohmann::json descriptors = nlohmann::json::object();
      for (DescriptorType t : {DescriptorType::kSd, DescriptorType::kHsd, DescriptorType::kFsd}) {
        if (!types.contains(DescriptorTypeName(t))) continue;
        nlohmann::json per_scale = nlohmann::json::object();
        for (std::size_t k = 0; k < d->scales.size(); ++k) per_scale[ScaleName(d->scales[k])] = Rows(d->Get(t, k));
        descriptors[DescriptorTypeName(t)] = per_scale;
      }
      const auto vec = [](const Eigen::VectorXf& v) { return std::vector<float>(v.data(), v.data() + v.size()); };
      if (types.contains("ghsd")) descriptors["ghsd"] = vec(g->ghsd);
      if (types.contains("d2")) descriptors["d2"] = vec(g->d2);
      if (types.contains("shells")) descriptors["shells"] = vec(g->shells);
      nlohmann::json out = {{"file", file_}, {"points", points}, {"descriptors", descriptors}};
      if (local) {
        out["radius"] = d->radius;
        out["mean_distance"] = d->mean_distance;
      }
      PrintJson(out);
      return 0;
    }
    std::printf("%s: %lld vertices, %lld triangles\n", file_.c_str(), static_cast<long long>(mesh->mesh.V.rows()),
                static_cast<long long>(mesh->mesh.F.rows()));
    if (local) {
      std::printf("%lld points, R %.6g, RAVG %.6g\n", static_cast<long long>(d->positions.rows()), d->radius,
                  d->mean_distance);
      std::printf("%-6s %-6s %6s %12s\n", "type", "scale", "dim", "mean norm");
      for (DescriptorType t : {DescriptorType::kSd, DescriptorType::kHsd, DescriptorType::kFsd}) {
        if (!types.contains(DescriptorTypeName(t))) continue;
        for (std::size_t k = 0; k < d->scales.size(); ++k) {
          const DescriptorMatrix& m = d->Get(t, k);
          std::printf("%-6s %-6s %6lld %12.4f\n", DescriptorTypeName(t), ScaleName(d->scales[k]).c_str(),
                      static_cast<long long>(m.cols()), m.rowwise().norm().mean());
        }
      }
      const DescribeTiming& tm = d->timing;
      std::printf("time %.3f s (rasterize %.3f, EDT %.3f, Gaussian %.3f, sampling %.3f cpu, transform %.3f cpu)\n",
                  tm.total, tm.rasterize, tm.edt, tm.gaussian, tm.sampling, tm.transform);
    }
    if (global) {
      std::printf("global descriptors (GHSD %td, D2 %td, Shells %td) in %.3f s\n", g->ghsd.size(), g->d2.size(),
                  g->shells.size(), g->seconds);
    }
    return 0;
  }

 private:
  std::string file_;
  DescriptorOptions options_;
  std::vector<std::string> types_;
};

class BuildCommand : public Command {
 public:
  CLI::App* Register(CLI::App& app) override {
    CLI::App* c = app.add_subcommand(
        "build",
        "Fit the PCA bases (kept unless --refit) and compress every mesh's descriptors, then compute distinction, "
        "RTDs, likelihood models and selected features (resumable)");
    AddFlags(c, &options_);
    AddJsonFlag(c, "Print the report as JSON");
    return c;
  }
  int Run(const Context& ctx) override {
    Result<std::unique_ptr<Database>> db = OpenExisting(ctx);
    if (!db.ok()) return Fail(db.status());
    ProgressBar bar("compressing");
    BuildOptions o = options_;
    o.progress = [&](std::uint64_t done, std::uint64_t total) {
      bar.Update(done, total);
      return true;
    };
    Result<BuildReport> r = (*db)->Build(o);
    bar.Finish();
    if (!r.ok()) return Fail(r.status());
    Result<PcaInfo> info = (*db)->GetPcaInfo();
    if (!info.ok()) return Fail(info.status());
    if (JsonMode()) {
      nlohmann::json j = frontend::ToJson(*r);
      j["pca"] = frontend::ToJson(*info);
      PrintJson(j);
      return 0;
    }
    std::printf("PCA generation %llu%s: fitted in %.1f s, %llu meshes compressed in %.1f s\n",
                static_cast<unsigned long long>(r->pca_generation), r->resumed ? " (resumed)" : "", r->fit_seconds,
                static_cast<unsigned long long>(r->meshes_compressed), r->compress_seconds);
    if (r->distinction_generation > 0 && r->unsupervised) {
      std::printf(
          "distinction generation %llu (%s on %s, %s%s) without labels (%llu classified meshes): measured against %llu "
          "pseudo-classes of global shape; lists and scores %.1f s, likelihood, prediction and selection %.1f s, "
          "written in %.1f s. Classify meshes (set-class, import-classification) and build again to measure it "
          "against their classes\n",
          static_cast<unsigned long long>(r->distinction_generation), o.distinction_metric.c_str(),
          DescriptorTypeName(r->descriptor),
          r->truncation > 0 ? ("first " + std::to_string(r->truncation) + " meshes").c_str() : "exact",
          r->maintained ? ", maintained" : "", static_cast<unsigned long long>(r->classified_meshes),
          static_cast<unsigned long long>(r->pseudo_classes), r->distinction_seconds, r->model_seconds,
          r->write_seconds);
    } else if (r->distinction_generation > 0) {
      std::printf(
          "distinction generation %llu (%s on %s, %s%s) of %llu classified meshes%s: lists and scores %.1f s, "
          "likelihood, "
          "prediction and selection %.1f s, written in %.1f s\n",
          static_cast<unsigned long long>(r->distinction_generation), o.distinction_metric.c_str(), DescriptorTypeName(r->descriptor),
          r->truncation > 0 ? ("first " + std::to_string(r->truncation) + " meshes").c_str() : "exact",
          r->maintained ? ", maintained" : "", static_cast<unsigned long long>(r->classified_meshes),
          r->predicted_classes > 0
              ? (" and " + std::to_string(r->predicted_classes) +
                 " unclassified ones measured against the class their lists predict")
                    .c_str()
              : "",
          r->distinction_seconds, r->model_seconds, r->write_seconds);
    } else {
      std::printf("no distinction: it needs two meshes or more\n");
    }
    std::printf("%-5s %-6s %6s -> %-5s %10s %8s\n", "type", "scale", "dim", "kept", "explained", "rows");
    for (const PcaBasisInfo& b : info->bases) {
      std::printf("%-5s %-6s %6d -> %-5d %9.1f%% %8llu\n", DescriptorTypeName(b.type), ScaleName(b.scale).c_str(),
                  b.input_dim, b.output_dim, 100 * b.explained_variance,
                  static_cast<unsigned long long>(b.fitted_rows));
    }
    return 0;
  }

 private:
  BuildOptions options_;
};

}  // namespace

std::unique_ptr<Command> MakeDescribeCommand() { return std::make_unique<DescribeCommand>(); }
std::unique_ptr<Command> MakeBuildCommand() { return std::make_unique<BuildCommand>(); }

}  // namespace shapedb::cli
