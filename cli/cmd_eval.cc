// shapedb eval: leave-one-out retrieval tables, matrices, plots, images and best-match pages
// for one or more matching methods, scored exactly as the Princeton Shape Benchmark does.
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include "cli/commands.h"
#include "cli/progress.h"

namespace shapedb::cli {
namespace {

namespace fs = std::filesystem;

// OUT for a single method; OUT with "-<method>" before its extension for several.
std::string PerMethod(const std::string& path, const std::string& method, bool several) {
  if (!several) return path;
  const fs::path p(path);
  std::string safe = method;
  for (char& c : safe) {
    if (c == '@' || c == '/') c = '_';
  }
  return (p.parent_path() / (p.stem().string() + "-" + safe + p.extension().string())).string();
}

bool IsLocal(const std::string& method) {
  return method.rfind("ghsd", 0) != 0 && method.rfind("d2", 0) != 0 && method.rfind("shells", 0) != 0;
}

Status WriteTextFile(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << text;
  return out ? Status::OK() : Status::IOError(path + ": cannot write");
}

class EvalCommand : public Command {
 public:
  CLI::App* Register(CLI::App& app) override {
    CLI::App* c = app.add_subcommand("eval", "Leave-one-out evaluation of matching methods on a classified collection");
    c->add_option("--cla", cla_, "Classification (.cla) of the evaluated models, in matrix order")
        ->required()
        ;
    c->add_option("--models", models_, "Import the models from this folder first (skipping those already stored)")
        ;
    c->add_option("--method", methods_,
                  "Matching method, repeatable (default ghsd): ghsd, d2, shells; local-l2, local-l2-distinct, "
                  "local-l2-random, local-l2-likely, at @SCALE (default 1.0); pds (priority-driven search) with any of "
                  "-nodistinct (all target points), -l2 (L2 instead of the rank cost), -scale1 (scale 1.0 only), "
                  "-fast[N] (N query features, default " +
                      std::to_string(QueryOptions{}.fast_features) +
                      "), -f<N> (targets reselected with at most N features), -maxrank<R> (rank threshold, default " +
                      std::to_string(static_cast<int>(QueryOptions{}.max_rank)) +
                      "), e.g. pds-fast64 or pds-l2-scale1");
    c->add_option("--matrix", matrix_, "Write each method's distance matrix (.matrix)");
    c->add_option("--plot", plot_, "Write the precision-recall curves as an SVG plot");
    c->add_option("--pr-csv", pr_csv_, "Write the precision-recall curves as CSV");
    c->add_option("--tier-image", tier_, "Write each method's tier image (PNG)");
    c->add_option("--distance-image", distance_, "Write each method's distance image (PNG)");
    c->add_option("--html", html_, "Write best-match pages of the first method into this folder");
    c->add_flag("--icons", icons_,
                "On the best-match pages, show each model's most distinctive region (an icon) instead of the whole "
                "model");
    c->add_option("--icon-scale", icon_scale_, "The scale of the icons' regions (default 0.25)");
    AddJsonFlag(c, "Print the table as JSON");
    return c;
  }

  int Run(const Context& ctx) override {
    Result<Classification> cla = ReadClassificationFile(cla_);
    if (!cla.ok()) return Fail(cla.status());
    if (methods_.empty()) methods_ = {"ghsd"};
    Options o;
    // With --models the collection is imported first (a writer); otherwise eval only reads.
    o.create_if_missing = !models_.empty();
    o.read_only = models_.empty();
    o.lock_wait_seconds = ctx.wait_seconds;
    Result<std::unique_ptr<Database>> opened = Database::Open(ctx.db, o);
    if (!opened.ok())
      return Fail(opened.status().IsNotFound() ? Status::NotFound(opened.status().message() + " (or pass --models DIR)")
                                               : opened.status());
    Database& db = **opened;
    if (!models_.empty()) {
      ProgressBar bar("importing");
      ImportOptions io;
      io.progress = [&](std::uint64_t d, std::uint64_t t) {
        bar.Update(d, t);
        return true;
      };
      Result<ImportReport> r = db.ImportCollection(cla_, models_, io);
      bar.Finish();
      if (!r.ok()) return Fail(r.status());
      if (!r->failures.empty())
        return Fail(Status::InvalidArgument("model " + r->failures[0].first + ": " + r->failures[0].second));
    }
    Result<Classification> stored = db.GetClassification();
    if (!stored.ok()) return Fail(stored.status());
    if (FormatClassification(*stored) != FormatClassification(*cla)) {
      Result<ClassificationReport> r = db.ImportClassification(*cla);
      if (!r.ok()) return Fail(r.status());
      if (!r->missing_models.empty())
        return Fail(Status::NotFound("model " + r->missing_models[0] + " of " + cla_ + " is not stored"));
    }
    std::vector<MeshId> ids;
    for (const std::string& model : cla->ModelOrder()) {
      Result<MeshId> id = db.FindByName(model);
      if (!id.ok()) id = db.FindByName("m" + model);
      if (!id.ok()) return Fail(Status::NotFound("model " + model + " of " + cla_ + " is not stored"));
      ids.push_back(*id);
    }
    const bool local = std::any_of(methods_.begin(), methods_.end(), IsLocal);
    if (local) {
      Result<PcaInfo> pca = db.GetPcaInfo();
      Result<DistinctionInfo> dist = db.GetDistinctionInfo();
      if (!pca.ok()) return Fail(pca.status());
      if (!dist.ok()) return Fail(dist.status());
      if (!pca->complete || !dist->complete) {
        std::fprintf(stderr, "shapedb: building (PCA bases, distinction) before evaluating local methods\n");
        ProgressBar bar("building");
        BuildOptions bo;
        bo.progress = [&](std::uint64_t d, std::uint64_t t) {
          bar.Update(d, t);
          return true;
        };
        Result<BuildReport> b = db.Build(bo);
        bar.Finish();
        if (!b.ok()) return Fail(b.status());
      }
    }

    struct Row {
      std::string method;
      BenchmarkResult result;
      double seconds = 0;
      std::vector<float> matrix;
    };
    std::vector<Row> rows;
    for (const std::string& method : methods_) {
      const auto start = std::chrono::steady_clock::now();
      Result<std::vector<float>> m = db.DistanceMatrix(ids, method);
      if (!m.ok()) return Fail(m.status());
      const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      Result<BenchmarkResult> r = EvaluateDistanceMatrix(*m, *cla);
      if (!r.ok()) return Fail(r.status());
      rows.push_back(Row{method, std::move(r).value(), seconds, std::move(m).value()});
    }
    double mean_dcg = 0;
    for (const Row& r : rows) mean_dcg += r.result.micro.dcg;
    mean_dcg /= static_cast<double>(rows.size());

    const bool several = rows.size() > 1;
    std::vector<PrCurve> curves;
    for (const Row& r : rows) {
      if (!matrix_.empty()) {
        if (Status s = WriteDistanceMatrix(PerMethod(matrix_, r.method, several), r.matrix); !s.ok()) return Fail(s);
      }
      if (!tier_.empty()) {
        if (Status s = WriteTierImage(PerMethod(tier_, r.method, several), r.matrix, *cla); !s.ok()) return Fail(s);
      }
      if (!distance_.empty()) {
        if (Status s = WriteDistanceImage(PerMethod(distance_, r.method, several), r.matrix, *cla); !s.ok())
          return Fail(s);
      }
      if (!plot_.empty() || !pr_csv_.empty()) {
        Result<PrCurve> c = PrecisionRecall(r.matrix, *cla, r.method);
        if (!c.ok()) return Fail(c.status());
        curves.push_back(std::move(c).value());
      }
    }
    if (!plot_.empty()) {
      if (Status s =
              WriteTextFile(plot_, PrCurvesSvg(curves, "Precision-recall, " + fs::path(cla_).filename().string()));
          !s.ok())
        return Fail(s);
    }
    if (!pr_csv_.empty()) {
      if (Status s = WriteTextFile(pr_csv_, PrCurvesCsv(curves)); !s.ok()) return Fail(s);
    }
    if (!html_.empty()) {
      std::error_code ec;
      fs::create_directories(fs::path(html_) / "thumbs", ec);
      std::vector<std::string> thumbs;
      const std::vector<std::string> order = cla->ModelOrder();
      for (std::size_t i = 0; i < ids.size(); ++i) {
        Result<Mesh> mesh = db.GetGeometry(ids[i]);
        if (!mesh.ok()) return Fail(mesh.status());
        const std::string rel = "thumbs/" + order[i] + ".png";
        const std::string path = (fs::path(html_) / rel).string();
        if (Status s = icons_ ? WriteIcon(db, ids[i], path, {.size = 128, .scale = icon_scale_})
                              : WriteThumbnail(path, *mesh);
            !s.ok())
          return Fail(s);
        thumbs.push_back(rel);
      }
      if (Status s = WriteBestMatchPages(html_, rows.front().method, rows.front().matrix, *cla, thumbs); !s.ok())
        return Fail(s);
    }

    if (JsonMode()) {
      nlohmann::json out = nlohmann::json::array();
      for (const Row& r : rows) {
        const auto& s = r.result.micro;
        out.push_back({{"method", r.method},
                       {"nn", s.nearest_neighbor},
                       {"first_tier", s.first_tier},
                       {"second_tier", s.second_tier},
                       {"e_measure", s.e_measure},
                       {"dcg", s.dcg},
                       {"macro_dcg", r.result.macro.dcg},
                       {"normalized_dcg", s.dcg / mean_dcg - 1},
                       {"queries", r.result.per_model.size()},
                       {"seconds", r.seconds}});
      }
      PrintJson(out);
      return 0;
    }
    std::printf("%zu models, %zu queries (leave-one-out; micro-averaged %%)\n", ids.size(),
                rows.front().result.per_model.size());
    std::printf("%-22s %6s %7s %7s %6s %6s %8s %9s %8s\n", "method", "NN", "1-Tier", "2-Tier", "E", "DCG", "macroDCG",
                "normDCG", "seconds");
    for (const Row& r : rows) {
      const auto& s = r.result.micro;
      std::printf("%-22s %6.1f %7.1f %7.1f %6.1f %6.1f %8.1f %+9.3f %8.1f\n", r.method.c_str(),
                  100 * s.nearest_neighbor, 100 * s.first_tier, 100 * s.second_tier, 100 * s.e_measure, 100 * s.dcg,
                  100 * r.result.macro.dcg, s.dcg / mean_dcg - 1, r.seconds);
    }
    return 0;
  }

 private:
  std::string cla_, models_, matrix_, plot_, pr_csv_, tier_, distance_, html_;
  bool icons_ = false;
  double icon_scale_ = IconOptions{}.scale;
  std::vector<std::string> methods_;
};

}  // namespace

std::unique_ptr<Command> MakeEvalCommand() { return std::make_unique<EvalCommand>(); }

}  // namespace shapedb::cli
