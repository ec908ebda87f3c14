// A tour of the shapedb library: open a database, import a folder of classified meshes, build,
// query with a mesh file, classify it and export a distinction heat map.
//
//   tour [--quick] DIR
//
// Everything is written under DIR: models/ (a procedural collection of 8 classes, generated so
// that the tour needs no data: mesh files and a classification file), db/ (the database),
// query.off and heatmap.ply. --quick makes a
// small collection with few sample points, so the whole tour takes seconds (the install test
// runs it so); without it the tour uses the default descriptors, as an application would.
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <string>

#include <shapedb/shapedb.h>

namespace {

int Fail(const char* step, const shapedb::Status& status) {
  std::fprintf(stderr, "tour: %s: %s\n", step, status.ToString().c_str());
  return 1;
}

}  // namespace

int main(int argc, char** argv) {
  bool quick = false;
  std::string dir;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--quick") == 0) {
      quick = true;
    } else if (dir.empty() && argv[i][0] != '-') {
      dir = argv[i];
    } else {
      dir.clear();
      break;
    }
  }
  if (dir.empty()) {
    std::fprintf(stderr, "usage: tour [--quick] DIR\n");
    return 2;
  }
  namespace fs = std::filesystem;
  const std::string models = dir + "/models", db_path = dir + "/db";
  std::error_code ec;
  fs::remove_all(models, ec);
  fs::remove_all(db_path, ec);  // the tour starts from an empty database every time

  // 1. A folder of meshes to import: 8 classes (chair, table, lamp, ...) in the benchmark's
  //    layout, with their classification.
  shapedb::ProceduralOptions po;
  po.models_per_class = quick ? 3 : 8;
  shapedb::Result<shapedb::Classification> written = shapedb::WriteProceduralSet(models, po);
  if (!written.ok()) return Fail("generating the meshes", written.status());
  std::printf("1. wrote %d meshes of %zu classes into %s\n", po.models_per_class * 8,
              shapedb::ProceduralClasses().size(), models.c_str());

  // 2. Open (create) the database. The descriptor configuration is fixed when it is created.
  shapedb::Options options;
  if (quick) {
    options.descriptors.emplace();
    options.descriptors->points = 16;          // default 128 sample points per mesh
    options.descriptors->scales = {1.0, 2.0};  // default 0.25, 0.5, 1, 2: the small scales cost most
  }
  shapedb::Result<std::unique_ptr<shapedb::Database>> opened = shapedb::Database::Open(db_path, options);
  if (!opened.ok()) return Fail("opening the database", opened.status());
  shapedb::Database& db = **opened;
  std::printf("2. opened %s (%d points x %zu scales per mesh)\n", db.path().c_str(), db.descriptor_config().points,
              db.descriptor_config().scales.size());

  // 3. Import every mesh file under the folder: each is read, checked, described and stored,
  //    named after its file (m1.off -> m1). Then give them their classes from the folder's
  //    classification file (procedural.cla, the Princeton Shape Benchmark's .cla format, whose
  //    model 1 names the mesh m1). ImportCollection(cla, folder) does both in one call.
  shapedb::Result<shapedb::ImportReport> imported = db.ImportFolder(models);
  if (!imported.ok()) return Fail("importing", imported.status());
  std::printf("3. imported %llu meshes (%zu failed)\n", static_cast<unsigned long long>(imported->inserted),
              imported->failures.size());
  shapedb::Result<shapedb::Classification> cla = shapedb::ReadClassificationFile(models + "/procedural.cla");
  if (!cla.ok()) return Fail("reading the classification", cla.status());
  shapedb::Result<shapedb::ClassificationReport> classified = db.ImportClassification(*cla);
  if (!classified.ok()) return Fail("classifying the meshes", classified.status());
  std::printf("   gave %llu of them their classes\n", static_cast<unsigned long long>(classified->classified));

  // 4. Build: PCA bases, compressed descriptors and the distinction of every feature. Queries
  //    need a build; afterwards every insert keeps the database up to date by itself.
  shapedb::Result<shapedb::BuildReport> built = db.Build();
  if (!built.ok()) return Fail("building", built.status());
  std::printf("4. built: %llu classified meshes, distinction %s, %.2f s\n",
              static_cast<unsigned long long>(built->classified_meshes), built->maintained ? "maintained" : "exact",
              built->fit_seconds + built->compress_seconds + built->distinction_seconds + built->model_seconds +
                  built->write_seconds);

  // 5. Query with a mesh file the database has never seen: a new mug.
  shapedb::Result<shapedb::Mesh> mug = shapedb::GenerateShape("mug", 2024);
  if (!mug.ok()) return Fail("generating the query", mug.status());
  const std::string query_path = dir + "/query.off";
  if (shapedb::Status s = shapedb::WriteMeshFile(query_path, *mug); !s.ok()) return Fail("writing the query", s);
  shapedb::QueryOptions qo;
  qo.top = 5;
  shapedb::Result<shapedb::QueryResult> found = db.QueryFile(query_path, qo);
  if (!found.ok()) return Fail("querying", found.status());
  std::printf("5. best matches of %s (%.3f s):\n", query_path.c_str(), found->seconds + found->describe_seconds);
  std::printf("   %4s  %-8s %-10s %7s %12s\n", "rank", "name", "class", "matched", "cost");
  for (std::size_t i = 0; i < found->matches.size(); ++i) {
    const shapedb::QueryMatch& m = found->matches[i];
    std::printf("   %4zu  %-8s %-10s %7d %12.2f\n", i + 1, m.name.c_str(), m.class_name.c_str(), m.matched, m.cost);
  }
  if (found->matches.empty()) return Fail("querying", shapedb::Status::Internal("no match"));

  // 6. Classify the same file: votes of its best matches.
  shapedb::Result<shapedb::ImportedMesh> read = shapedb::ReadMeshFile(query_path);
  if (!read.ok()) return Fail("reading the query", read.status());
  shapedb::Result<shapedb::ClassifyResult> cls = db.Classify(read->mesh);
  if (!cls.ok()) return Fail("classifying", cls.status());
  std::printf("6. classified as %s (%.0f%% of the votes)\n", cls->class_name.c_str(), 100 * cls->score);

  // 7. A heat map of the best match's distinction at the smallest scale: a PLY with vertex
  //    colours, red where the surface is most distinctive for its class, blue where least.
  const shapedb::QueryMatch& best = found->matches.front();
  const std::string heatmap = dir + "/heatmap.ply";
  if (shapedb::Status s = db.ExportHeatmap(best.id, db.descriptor_config().scales.front(), heatmap); !s.ok()) return Fail("exporting the heat map", s);
  std::printf("7. wrote the distinction of %s at scale %.2g to %s\n", best.name.c_str(),
              db.descriptor_config().scales.front(), heatmap.c_str());
  return 0;
}
