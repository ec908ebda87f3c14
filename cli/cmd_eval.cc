// shapedb eval: leave-one-out retrieval tables, matrices, plots, images and best-match pages
// for one or more matching methods, scored exactly as the Princeton Shape Benchmark does.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include "cli/commands.h"
#include "cli/flags.h"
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
    c->add_option("--cla", cla_, "Classification (.cla) of the evaluated models, in matrix order")->required();
    c->add_option("--models", models_, "Import the models from this folder first (skipping those already stored)");
    c->add_option(
        "--method", methods_,
        "Matching method, repeatable (default ghsd): ghsd, d2, shells; local-l2, local-l2-distinct, "
        "local-l2-random, local-l2-likely, at @SCALE (default 1.0); pds (priority-driven search) with any of "
        "-random, -unlikely, -midlikely or -predicted (each target's features another selection of as many: "
        "random, least likely first, nearest its median likelihood, by predicted distinction), "
        "-nodistinct (all target points), -l2 (L2 instead of the rank cost), -scale1 (scale 1.0 only), "
        "-fast[N] (N query features, default " +
            std::to_string(QueryOptions{}.fast_features) +
            "), -f<N> (targets reselected with at most N features), -k<N> (correspondences of a complete match), "
            "-maxrank<R> (rank threshold, default " +
            std::to_string(static_cast<int>(QueryOptions{}.max_rank)) +
            "), -alpha<A> and -gamma<G> (rank cost weight and exponent), -dw<B> (distinction weight of "
            "target correspondences, 0 to 1), -miss<P> (cost of a missing correspondence; ranks by cost alone), "
            "-radius<T> -normal<T> -length<T> -orient<T> (the geometric "
            "thresholds), -spacing<S> (least distance of a match's features, x RAVG), -hsd or -fsd (the descriptor "
            "searched, its distinction computed in memory; with leave-one-out pass --mode), "
            "-sw<W>:<W>:... (one weight per scale of the database, in its order), -exhaustive (every target "
            "searched), -c<N> -cn<N> -cp<N> (the candidate stage's candidates, neighbours and probes), -rtd<N> (a "
            "held-out query's RTDs always sampled: its candidates and N other meshes), e.g. pds-fast64, pds-l2-scale1, "
            "pds-hsd or pds-sw0.5:1:1:1");
    c->add_option("--matrix", matrix_, "Write each method's distance matrix (.matrix)");
    c->add_option("--plot", plot_, "Write the precision-recall curves as an SVG plot");
    c->add_option("--plot-method", plot_methods_,
                  "Plot only this method's curve (repeatable; default: every method's); the CSV keeps them all");
    c->add_option("--pr-csv", pr_csv_, "Write the precision-recall curves as CSV");
    c->add_option("--tier-image", tier_, "Write each method's tier image (PNG)");
    c->add_option("--distance-image", distance_, "Write each method's distance image (PNG)");
    c->add_option("--html", html_, "Write best-match pages of the first method into this folder");
    c->add_flag("--icons", icons_,
                "On the best-match pages, show each model's most distinctive region (an icon) instead of the whole "
                "model");
    c->add_option("--icon-scale", icon_scale_, "The scale of the icons' regions (default 0.25)");
    c->add_option("--folds", folds_,
                  "Class-stratified K-fold cross-validation: each fold's models are queries against the other folds', "
                  "with distinction, RTDs and likelihood models computed from those alone (pds and global methods)")
        ->check(AtLeast(2));
    c->add_option("--seed", seed_, "Seed of the folds' shuffle")->capture_default_str();
    c->add_option("--fold-csv", fold_csv_, "Write every method's per-fold scores as CSV");
    c->add_flag("--hide-labels", hide_labels_,
                "Every label hidden from distinction (leave-one-out, or --protocol labeled-fold): it is measured "
                "against pseudo-classes of global shape, as a database without labels builds it; the classification "
                "only scores");
    c->add_option("--protocol", protocol_,
                  "With --folds, what each fold is: held-out (new queries against the other folds), unlabeled-fold "
                  "(in the database unlabeled beside the other folds' labels, its meshes queried by id among "
                  "themselves: a labeled reference set serving unlabeled inserts), labeled-fold (the same queries "
                  "among their fold with every mesh labeled: unlabeled-fold's baseline)")
        ->capture_default_str();
    // The distinction a cross-validation, a classification other than the stored one, or any of
    // these flags computes in memory (the store is not changed).
    distinction_ = AddFlags(c, &build_, {"refit", "max_fit_rows", "max_fsd_fit_rows"},
                            "Distinction, computed in memory for --folds, for a --cla other than the stored "
                            "classification, or when one of these is given");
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
      if (!r->failures.empty()) return Fail(r->failures[0].error.WithContext("model " + r->failures[0].source));
    }
    Result<Classification> stored = db.GetClassification();
    if (!stored.ok()) return Fail(stored.status());
    // Under another classification than the stored one, distinction is computed for it in
    // memory (the database keeps its own).
    const bool foreign = FormatClassification(*stored) != FormatClassification(*cla);
    const bool recompute = folds_ > 0 || foreign || hide_labels_ || AnyGiven(distinction_);
    Result<FoldProtocol> protocol = ParseFoldProtocol(protocol_);
    if (!protocol.ok()) return UsageError(protocol.status().message());
    if (*protocol != FoldProtocol::kHeldOut && folds_ == 0) return UsageError("--protocol needs --folds");
    if (hide_labels_ && folds_ > 0 && *protocol != FoldProtocol::kLabeledFold) {
      return UsageError("--hide-labels is leave-one-out or --protocol labeled-fold");
    }
    if (folds_ > 0 && (!matrix_.empty() || !plot_.empty() || !pr_csv_.empty() || !tier_.empty() || !distance_.empty() ||
                       !html_.empty())) {
      return UsageError(
          "--folds gives ranked lists of held-out queries, not matrices: --matrix, --plot, --pr-csv, "
          "--tier-image, --distance-image and --html need leave-one-out");
    }
    if (!fold_csv_.empty() && folds_ == 0) return UsageError("--fold-csv needs --folds");
    if (!plot_methods_.empty() && plot_.empty()) return UsageError("--plot-method needs --plot");
    for (const std::string& m : plot_methods_) {
      if (std::find(methods_.begin(), methods_.end(), m) == methods_.end()) {
        return UsageError("--plot-method " + m + " is not one of the --method given");
      }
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
      std::vector<float> matrix;           // leave-one-out only
      std::vector<BenchmarkResult> folds;  // cross-validation: each fold's queries
    };
    std::vector<Row> rows;
    double distinction_seconds = 0;
    if (recompute) {
      std::vector<std::string> classes;
      const auto class_of = cla->ClassOfModel();
      for (const std::string& model : cla->ModelOrder()) classes.push_back(cla->classes[class_of.at(model)].name);
      CrossValidationOptions cv;
      cv.build = build_;
      cv.hide_labels = hide_labels_;
      cv.protocol = *protocol;
      if (folds_ > 0) {
        Result<std::vector<int>> f = StratifiedFolds(*cla, folds_, seed_);
        if (!f.ok()) return Fail(f.status());
        cv.fold_of = std::move(f).value();
      }
      ProgressBar bar(folds_ > 0 ? "folds" : "distinction");
      cv.progress = [&](std::uint64_t d, std::uint64_t t) {
        bar.Update(d, t);
        return true;
      };
      Result<CrossValidationResult> r = CrossValidate(db, ids, classes, methods_, cv);
      bar.Finish();
      if (!r.ok()) return Fail(r.status());
      distinction_seconds = r->distinction_seconds;
      for (std::size_t m = 0; m < methods_.size(); ++m) {
        Row row{methods_[m], {}, r->seconds[m], {}, {}};
        Result<BenchmarkResult> pooled = EvaluateRankings(r->ranked[m], *cla);
        if (!pooled.ok()) return Fail(pooled.status());
        row.result = std::move(pooled).value();
        for (int f = 0; f < folds_; ++f) {
          std::vector<std::vector<int>> mine(ids.size());
          for (std::size_t q = 0; q < ids.size(); ++q) {
            if (cv.fold_of[q] == f) mine[q] = r->ranked[m][q];
          }
          Result<BenchmarkResult> one = EvaluateRankings(mine, *cla);
          if (!one.ok()) return Fail(one.status());
          row.folds.push_back(std::move(one).value());
        }
        if (folds_ == 0) {
          // Every other model is ranked: the positions are a leave-one-out matrix.
          const std::size_t n = ids.size();
          row.matrix.assign(n * n, 0.0f);
          for (std::size_t q = 0; q < n; ++q) {
            const std::vector<int>& list = r->ranked[m][q];
            for (std::size_t i = 0; i < list.size(); ++i) {
              row.matrix[q * n + static_cast<std::size_t>(list[i])] = static_cast<float>(i + 1);
            }
          }
        }
        rows.push_back(std::move(row));
      }
    } else {
      for (const std::string& method : methods_) {
        const auto start = std::chrono::steady_clock::now();
        Result<std::vector<float>> m = DistanceMatrix(db, ids, method);
        if (!m.ok()) return Fail(m.status());
        const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
        Result<BenchmarkResult> r = EvaluateDistanceMatrix(*m, *cla);
        if (!r.ok()) return Fail(r.status());
        rows.push_back(Row{method, std::move(r).value(), seconds, std::move(m).value(), {}});
      }
    }
    // Spread over the folds: the sample standard deviation of each fold's micro DCG.
    const auto fold_sd = [](const Row& r) {
      if (r.folds.size() < 2) return 0.0;
      double mean = 0, sq = 0;
      for (const BenchmarkResult& f : r.folds) mean += f.micro.dcg;
      mean /= static_cast<double>(r.folds.size());
      for (const BenchmarkResult& f : r.folds) sq += (f.micro.dcg - mean) * (f.micro.dcg - mean);
      return std::sqrt(sq / static_cast<double>(r.folds.size() - 1));
    };
    if (!fold_csv_.empty()) {
      std::string csv = "method,fold,queries,nn,first_tier,second_tier,e_measure,dcg,macro_dcg\n";
      char line[512];
      for (const Row& r : rows) {
        for (std::size_t f = 0; f < r.folds.size(); ++f) {
          const RetrievalScores& s = r.folds[f].micro;
          std::snprintf(line, sizeof line, "%s,%zu,%zu,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f\n", r.method.c_str(), f,
                        r.folds[f].per_model.size(), s.nearest_neighbor, s.first_tier, s.second_tier, s.e_measure,
                        s.dcg, r.folds[f].macro.dcg);
          csv += line;
        }
      }
      if (Status s = WriteTextFile(fold_csv_, csv); !s.ok()) return Fail(s);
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
      std::vector<PrCurve> plotted;
      for (const PrCurve& c : curves) {
        if (plot_methods_.empty() ||
            std::find(plot_methods_.begin(), plot_methods_.end(), c.label) != plot_methods_.end()) {
          plotted.push_back(c);
        }
      }
      if (Status s =
              WriteTextFile(plot_, PrCurvesSvg(plotted, "Precision-recall, " + fs::path(cla_).filename().string()));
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
        if (Status s =
                icons_ ? WriteIcon(db, ids[i], path, {.size = 128, .scale = icon_scale_}) : WriteThumbnail(path, *mesh);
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
        nlohmann::json row = {{"method", r.method},
                              {"nn", s.nearest_neighbor},
                              {"first_tier", s.first_tier},
                              {"second_tier", s.second_tier},
                              {"e_measure", s.e_measure},
                              {"dcg", s.dcg},
                              {"macro_dcg", r.result.macro.dcg},
                              {"normalized_dcg", s.dcg / mean_dcg - 1},
                              {"queries", r.result.per_model.size()},
                              {"seconds", r.seconds},
                              {"distinction", hide_labels_ ? "labels hidden"
                                             : recompute ? (folds_ > 0 ? "per fold" : "recomputed")
                                                         : "stored"}};
        if (folds_ > 0) row["protocol"] = protocol_;
        if (folds_ > 0) {
          nlohmann::json folds = nlohmann::json::array();
          for (const BenchmarkResult& f : r.folds) {
            folds.push_back({{"queries", f.per_model.size()},
                             {"nn", f.micro.nearest_neighbor},
                             {"first_tier", f.micro.first_tier},
                             {"second_tier", f.micro.second_tier},
                             {"e_measure", f.micro.e_measure},
                             {"dcg", f.micro.dcg},
                             {"macro_dcg", f.macro.dcg}});
          }
          row["folds"] = std::move(folds);
          row["dcg_fold_sd"] = fold_sd(r);
        }
        out.push_back(std::move(row));
      }
      PrintJson(out);
      return 0;
    }
    if (folds_ > 0) {
      const char* what = *protocol == FoldProtocol::kHeldOut
                             ? "each fold's queries against the other folds, distinction from those alone"
                         : *protocol == FoldProtocol::kUnlabeledFold
                             ? "each fold unlabeled beside the others' labels, queried by id among itself"
                         : hide_labels_ ? "each fold queried by id among itself, every label hidden"
                                        : "each fold queried by id among itself, every mesh labeled";
      std::printf(
          "%zu models, %zu queries (%d-fold cross-validation, class-stratified, seed %llu: %s; micro-averaged %%; "
          "distinction %.1f s)\n",
          ids.size(), rows.front().result.per_model.size(), folds_, static_cast<unsigned long long>(seed_), what,
          distinction_seconds);
    } else {
      std::printf("%zu models, %zu queries (leave-one-out%s; micro-averaged %%)\n", ids.size(),
                  rows.front().result.per_model.size(),
                  hide_labels_ ? ", distinction computed with every label hidden"
                  : recompute  ? (", distinction computed for " + fs::path(cla_).filename().string()).c_str()
                               : "");
    }
    std::printf("%-22s %6s %7s %7s %6s %6s %8s %9s %8s%s\n", "method", "NN", "1-Tier", "2-Tier", "E", "DCG", "macroDCG",
                "normDCG", "seconds", folds_ > 0 ? "  DCG sd" : "");
    for (const Row& r : rows) {
      const auto& s = r.result.micro;
      std::printf("%-22s %6.1f %7.1f %7.1f %6.1f %6.1f %8.1f %+9.3f %8.1f", r.method.c_str(), 100 * s.nearest_neighbor,
                  100 * s.first_tier, 100 * s.second_tier, 100 * s.e_measure, 100 * s.dcg, 100 * r.result.macro.dcg,
                  s.dcg / mean_dcg - 1, r.seconds);
      if (folds_ > 0) std::printf("  %6.2f", 100 * fold_sd(r));
      std::printf("\n");
    }
    if (folds_ > 0) {
      std::printf("\nper fold: DCG (NN)\n%-22s", "method");
      for (int f = 0; f < folds_; ++f) std::printf("   fold %-6d", f);
      std::printf("\n");
      for (const Row& r : rows) {
        std::printf("%-22s", r.method.c_str());
        for (const BenchmarkResult& f : r.folds) {
          std::printf("  %5.1f (%4.1f)", 100 * f.micro.dcg, 100 * f.micro.nearest_neighbor);
        }
        std::printf("\n");
      }
    }
    return 0;
  }

 private:
  std::string cla_, models_, matrix_, plot_, pr_csv_, tier_, distance_, html_, fold_csv_;
  std::vector<std::string> plot_methods_;
  int folds_ = 0;
  std::uint64_t seed_ = 0;
  BuildOptions build_;
  std::vector<std::pair<std::string, CLI::Option*>> distinction_;
  bool icons_ = false;
  bool hide_labels_ = false;
  std::string protocol_ = FoldProtocolName(FoldProtocol::kHeldOut);
  double icon_scale_ = IconOptions{}.scale;
  std::vector<std::string> methods_;
};

}  // namespace

std::unique_ptr<Command> MakeEvalCommand() { return std::make_unique<EvalCommand>(); }

}  // namespace shapedb::cli
