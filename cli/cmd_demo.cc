// shapedb demo: generates the procedural set into a fresh database and shows what was stored.
#include <cstdio>
#include <filesystem>
#include <fstream>

#include "cli/commands.h"
#include "cli/flags.h"
#include "cli/progress.h"

namespace shapedb::cli {
namespace {

namespace fs = std::filesystem;

constexpr const char* kMarker = ".shapedb-demo";

class DemoCommand : public Command {
 public:
  CLI::App* Register(CLI::App& app) override {
    CLI::App* c =
        app.add_subcommand("demo", "Generate a classified procedural collection into a fresh database and show it");
    c->add_option("--out", out_, "Demo folder (models/ and db/ inside; recreated on every run)");
    c->add_option("--per-class", per_class_, "Models per class")->check(CLI::Range(1, 1000));
    c->add_option("--seed", seed_, "Random seed");
    // How the demo's meshes are described (its --seed is the generator's).
    AddFlags(c, &descriptors_, {"seed"});
    return c;
  }

  int Run(const Context&) override {
    std::error_code ec;
    const fs::path out(out_);
    if (fs::exists(out, ec)) {
      // Only a folder an earlier demo made is ever deleted.
      if (!fs::exists(out / kMarker, ec) && !fs::is_empty(out, ec)) {
        return Fail(
            Status::FailedPrecondition(out_ + " exists and was not made by 'shapedb demo'; choose another --out"));
      }
      fs::remove_all(out, ec);
      if (ec) return Fail(Status::IOError(out_ + ": cannot remove: " + ec.message()));
    }
    fs::create_directories(out, ec);
    if (ec) return Fail(Status::IOError(out_ + ": cannot create: " + ec.message()));
    std::ofstream(out / kMarker) << "made by shapedb demo\n";

    ProceduralOptions po;
    po.seed = seed_;
    po.models_per_class = per_class_;
    const std::string models = (out / "models").string();
    std::printf("1. generating %d models per class of %zu procedural classes into %s\n", per_class_,
                ProceduralClasses().size(), models.c_str());
    Result<Classification> cla = WriteProceduralSet(models, po);
    if (!cla.ok()) return Fail(cla.status());

    const std::string db_path = (out / "db").string();
    Options o;
    o.error_if_exists = true;
    o.descriptors = descriptors_;
    Result<std::unique_ptr<Database>> db = Database::Open(db_path, o);
    if (!db.ok()) return Fail(db.status());
    std::printf("2. importing them into a fresh database in %s\n", db_path.c_str());
    ProgressBar bar("importing");
    ImportOptions io;
    io.progress = [&](std::uint64_t done, std::uint64_t total) {
      bar.Update(done, total);
      return true;
    };
    Result<ImportReport> report = (*db)->ImportCollection(models + "/procedural.cla", models, io);
    bar.Finish();
    if (!report.ok()) return Fail(report.status());
    if (!report->failures.empty())
      return Fail(report->failures[0].error.WithContext("procedural model " + report->failures[0].source));

    std::printf("3. stored classification:\n");
    Result<std::vector<ClassInfo>> classes = (*db)->Classes();
    if (!classes.ok()) return Fail(classes.status());
    std::printf("   %-12s %-12s %s\n", "class", "parent", "meshes");
    for (const ClassInfo& c : *classes) {
      std::printf("   %-12s %-12s %llu\n", c.name.c_str(), c.parent.empty() ? "-" : c.parent.c_str(),
                  static_cast<unsigned long long>(c.member_count));
    }
    Result<std::vector<MeshInfo>> meshes = (*db)->List();
    if (!meshes.ok()) return Fail(meshes.status());
    std::printf("4. %zu meshes stored; the first of each class:\n", meshes->size());
    std::printf("   %4s %-6s %-9s %8s %9s %9s %8s\n", "id", "name", "class", "vertices", "triangles", "area", "radius");
    std::string last;
    std::uint64_t triangles = 0;
    for (const MeshInfo& m : *meshes) {
      triangles += m.triangle_count;
      if (m.class_name == last) continue;
      last = m.class_name;
      std::printf("   %4llu %-6s %-9s %8llu %9llu %9.3f %8.3f\n", static_cast<unsigned long long>(m.id), m.name.c_str(),
                  m.class_name.c_str(), static_cast<unsigned long long>(m.vertex_count),
                  static_cast<unsigned long long>(m.triangle_count), m.stats.area, m.stats.radius);
    }
    std::printf("5. building the PCA bases (%d points x %zu scales per mesh) and compressing every mesh\n",
                (*db)->descriptor_config().points, (*db)->descriptor_config().scales.size());
    ProgressBar build_bar("building");
    BuildOptions bo;
    bo.progress = [&](std::uint64_t done, std::uint64_t total) {
      build_bar.Update(done, total);
      return true;
    };
    Result<BuildReport> built = (*db)->Build(bo);
    build_bar.Finish();
    if (!built.ok()) return Fail(built.status());
    Result<PcaInfo> pca = (*db)->GetPcaInfo();
    if (!pca.ok()) return Fail(pca.status());
    for (const PcaBasisInfo& b : pca->bases) {
      if (b.scale != 1.0) continue;
      std::printf("   %s at scale 1: %d -> %d dimensions, %.1f%% of the variance kept\n", DescriptorTypeName(b.type),
                  b.input_dim, b.output_dim, 100 * b.explained_variance);
    }
    Result<std::vector<StorageItem>> storage = (*db)->MeshStorage(meshes->front().id);
    if (!storage.ok()) return Fail(storage.status());
    std::uint64_t bytes = 0;
    for (const StorageItem& item : *storage) bytes += item.bytes;
    std::printf("   storage of %s: %.0f KB (geometry, samples, raw HSD, compressed SD/HSD/FSD, globals)\n",
                meshes->front().name.c_str(), static_cast<double>(bytes) / 1024.0);
    Result<DistinctionInfo> dinfo = (*db)->GetDistinctionInfo();
    if (!dinfo.ok()) return Fail(dinfo.status());
    std::printf("   distinction of %llu classified meshes (%s, %s) in %.1f s\n",
                static_cast<unsigned long long>(dinfo->classified_meshes), dinfo->metric.c_str(),
                dinfo->maintained ? ("maintained, R = " + std::to_string(dinfo->truncation)).c_str() : "exact",
                dinfo->seconds);

    // A new shape, never stored: query the database with it and classify it.
    const std::vector<std::string> kinds = ProceduralClasses();
    const std::string truth = kinds[seed_ % kinds.size()];
    Result<Mesh> fresh = GenerateShape(truth, seed_ * 7919 + 1);
    if (!fresh.ok()) return Fail(fresh.status());
    const std::string fresh_path = (out / "query.off").string();
    if (Status s = WriteMeshFile(fresh_path, *fresh); !s.ok()) return Fail(s);
    QueryOptions qo;
    qo.top = 8;
    Result<QueryResult> q = (*db)->QueryFile(fresh_path, qo);
    if (!q.ok()) return Fail(q.status());
    std::printf("6. query with a new %s (%s): %llu targets searched in %.3f s (describing it %.3f s)\n", truth.c_str(),
                fresh_path.c_str(), static_cast<unsigned long long>(q->targets), q->seconds, q->describe_seconds);
    for (std::size_t i = 0; i < q->matches.size(); ++i) {
      const QueryMatch& m = q->matches[i];
      std::printf("   %zu. %-5s %-9s %2d correspondences, complete at %d scales, cost %10.4f%s\n", i + 1,
                  m.name.c_str(), m.class_name.c_str(), m.matched, m.complete_scales, m.cost,
                  m.class_name == truth ? "" : "   (other class)");
    }
    Result<ClassifyResult> c = (*db)->Classify(*fresh, qo);
    if (!c.ok()) return Fail(c.status());
    std::printf("7. classified as %s (score %.2f; truth: %s)\n", c->class_name.c_str(), c->score, truth.c_str());
    const std::string page = (out / "results").string();
    if (Status s = WriteQueryPage(page, *fresh, "shapedb demo: a new " + truth, *q, **db, truth); !s.ok())
      return Fail(s);
    std::printf("   results page: %s/index.html\n", page.c_str());

    CheckReport check;
    if (Status s = (*db)->Check(&check); !s.ok()) return Fail(s);
    std::printf("8. check: ok (%llu meshes, %llu triangles, %llu records verified)\n",
                static_cast<unsigned long long>(check.meshes), static_cast<unsigned long long>(triangles),
                static_cast<unsigned long long>(check.records));
    std::printf(
        "\nTry: shapedb --db %s list\n     shapedb --db %s query %s\n     shapedb --db %s export m1 heat.ply "
        "--heatmap\n",
        db_path.c_str(), db_path.c_str(), fresh_path.c_str(), db_path.c_str());
    return 0;
  }

 private:
  std::string out_ = "shapedb-demo";
  int per_class_ = 8;
  std::uint64_t seed_ = 42;
  DescriptorOptions descriptors_;
};

}  // namespace

std::unique_ptr<Command> MakeDemoCommand() { return std::make_unique<DemoCommand>(); }

}  // namespace shapedb::cli
