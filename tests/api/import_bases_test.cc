// An import into an empty database fits the PCA bases on its own files (ImportOptions::
// fit_bases_from, api/descriptor_build.h FitImportBases): each mesh is described once, and the
// bases and compressed descriptors are those a build would have fitted on the same meshes.
#include <filesystem>
#include <fstream>
#include <random>
#include <set>

#include <gtest/gtest.h>

#include "api/descriptor_build.h"
#include "engine/descriptors/region_descriptors.h"
#include "tests/test_util.h"

namespace shapedb {
namespace {

namespace fs = std::filesystem;

// `count` procedural meshes of several classes, as f00.off, f01.off, ... (in import order).
void WriteFolder(const fs::path& folder, int count) {
  fs::create_directories(folder);
  const std::vector<std::string> classes = ProceduralClasses(4);
  for (int i = 0; i < count; ++i) {
    char name[16];
    std::snprintf(name, sizeof name, "f%02d.off", i);
    ASSERT_OK(WriteMeshFile((folder / name).string(), GenerateShape(classes[i % classes.size()], i).value()));
  }
}

ImportFolderOptions FitFrom(int files) {
  ImportFolderOptions o;
  o.import.fit_bases_from = files;
  return o;
}

void ExpectSameBases(const PcaInfo& a, const PcaInfo& b) {
  ASSERT_EQ(a.bases.size(), b.bases.size());
  for (std::size_t i = 0; i < a.bases.size(); ++i) {
    EXPECT_EQ(a.bases[i].type, b.bases[i].type);
    EXPECT_EQ(a.bases[i].scale, b.bases[i].scale);
    EXPECT_EQ(a.bases[i].output_dim, b.bases[i].output_dim);
    EXPECT_EQ(a.bases[i].fitted_rows, b.bases[i].fitted_rows);
    EXPECT_EQ(a.bases[i].fitted_meshes, b.bases[i].fitted_meshes);
    EXPECT_EQ(a.bases[i].explained_variance, b.bases[i].explained_variance);
  }
}

TEST(ImportBasesTest, AnImportIntoAnEmptyDatabaseFitsTheBuildsBasesAndItsBuildDescribesNothingAgain) {
  testing::TempDir dir;
  constexpr int kFiles = 12;
  WriteFolder(dir.path() / "in", kFiles);
  auto fitted = Database::Open(dir.File("fitted"), testing::FastOptions()).value();
  auto built = Database::Open(dir.File("built"), testing::FastOptions()).value();
  const Result<ImportReport> a = fitted->ImportFolder(dir.File("in"), FitFrom(8));
  const Result<ImportReport> b = built->ImportFolder(dir.File("in"), FitFrom(0));
  ASSERT_TRUE(a.ok() && b.ok()) << a.status().ToString() << b.status().ToString();
  EXPECT_EQ(a->inserted, static_cast<std::uint64_t>(kFiles));
  EXPECT_EQ(a->bases_fitted_on, static_cast<std::uint64_t>(kFiles));  // few files: a build fits on all
  EXPECT_EQ(b->bases_fitted_on, 0u);
  // The import's bases are complete from its first mesh: every mesh is compressed at insert.
  const PcaInfo imported = fitted->GetPcaInfo().value();
  EXPECT_EQ(imported.generation, 1u);
  EXPECT_TRUE(imported.complete);
  EXPECT_EQ(built->GetPcaInfo()->generation, 0u);
  for (const MeshInfo& m : fitted->List().value()) {
    const StoredDescriptors d = fitted->GetDescriptors(m.id).value();
    EXPECT_EQ(d.pca_generation, 1u) << m.name;
  }
  EXPECT_OK(fitted->Check());
  BuildOptions build;
  const Result<BuildReport> ra = fitted->Build(build);
  const Result<BuildReport> rb = built->Build(build);
  ASSERT_TRUE(ra.ok() && rb.ok()) << ra.status().ToString() << rb.status().ToString();
  EXPECT_EQ(ra->meshes_compressed, 0u);  // nothing described again
  EXPECT_EQ(ra->pca_generation, 1u);     // nor refitted
  EXPECT_EQ(rb->meshes_compressed, static_cast<std::uint64_t>(kFiles));
  // The same bases, and every mesh's compressed descriptors bit for bit, as the build's fit.
  ExpectSameBases(fitted->GetPcaInfo().value(), built->GetPcaInfo().value());
  const std::vector<MeshInfo> meshes = fitted->List().value();
  ASSERT_EQ(meshes.size(), built->List()->size());
  for (const MeshInfo& m : meshes) {
    const StoredDescriptors x = fitted->GetDescriptors(m.id).value();
    const StoredDescriptors y = built->GetDescriptors(built->FindByName(m.name).value()).value();
    for (int t = 0; t < kDescriptorTypeCount; ++t) {
      ASSERT_EQ(x.compressed[t].size(), y.compressed[t].size());
      for (std::size_t k = 0; k < x.compressed[t].size(); ++k) {
        EXPECT_TRUE(x.compressed[t][k] == y.compressed[t][k]) << m.name << " type " << t << " scale " << k;
      }
    }
  }
  EXPECT_OK(fitted->CheckDeep());
}

TEST(ImportBasesTest, ASmallImportOrOneIntoADatabaseWithMeshesLeavesTheFitToTheBuild) {
  testing::TempDir dir;
  WriteFolder(dir.path() / "few", 3);
  WriteFolder(dir.path() / "more", 10);
  auto db = Database::Open(dir.File("db"), testing::FastOptions()).value();
  const Result<ImportReport> few = db->ImportFolder(dir.File("few"), FitFrom(8));
  ASSERT_TRUE(few.ok());
  EXPECT_EQ(few->bases_fitted_on, 0u);
  // Bases fitted on the next import's files alone would not represent the meshes stored.
  testing::TempDir other;
  auto db2 = Database::Open(other.File("db"), testing::FastOptions()).value();
  ASSERT_OK(db2->Insert(GenerateShape("chair", 99).value(), InsertOptions{}).status());
  const Result<ImportReport> more = db2->ImportFolder(dir.File("more"), FitFrom(8));
  ASSERT_TRUE(more.ok());
  EXPECT_EQ(more->inserted, 10u);
  EXPECT_EQ(more->bases_fitted_on, 0u);
  EXPECT_EQ(db2->GetPcaInfo()->generation, 0u);
  const Result<BuildReport> r = db2->Build();
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->meshes_compressed, 11u);  // the build fits and compresses them all
  EXPECT_OK(db2->Check());
}

TEST(ImportBasesTest, AFileThatFailsIsLeftOutOfTheFitAndACancelledImportResumesWithTheBases) {
  testing::TempDir dir;
  constexpr int kFiles = 20;  // more than one commit group (16)
  WriteFolder(dir.path() / "in", kFiles);
  std::ofstream(dir.path() / "in" / "f00.off") << "OFF\n3 1 0\n0 0 0\n1 0 0\n";  // truncated
  auto db = Database::Open(dir.File("db"), testing::FastOptions()).value();
  ImportFolderOptions o = FitFrom(8);
  // Cancelled after the first group: the bases and whole meshes are stored.
  o.import.progress = [](std::uint64_t done, std::uint64_t) { return done == 0; };
  EXPECT_TRUE(db->ImportFolder(dir.File("in"), o).status().IsCancelled());
  const PcaInfo pca = db->GetPcaInfo().value();
  EXPECT_TRUE(pca.complete);
  for (const PcaBasisInfo& b : pca.bases) EXPECT_EQ(b.fitted_meshes, kFiles - 1u);  // f00 is not among them
  const std::size_t stored = db->List()->size();
  EXPECT_GT(stored, 0u);
  EXPECT_LT(stored, kFiles - 1u);
  EXPECT_OK(db->Check());
  // Reopened and run again: the rest is compressed with the same bases at insert.
  db.reset();
  db = Database::Open(dir.File("db")).value();
  const Result<ImportReport> rest = db->ImportFolder(dir.File("in"), FitFrom(8));
  ASSERT_TRUE(rest.ok());
  EXPECT_EQ(rest->bases_fitted_on, 0u);
  ASSERT_EQ(rest->failures.size(), 1u);
  EXPECT_EQ(db->List()->size(), kFiles - 1u);
  for (const MeshInfo& m : db->List().value()) EXPECT_EQ(db->GetDescriptors(m.id)->pca_generation, 1u);
  const Result<BuildReport> r = db->Build();
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->meshes_compressed, 0u);
}

// FitImportBases on its own, with descriptions of random values: the files it describes are
// those a build would fit on, spread over the import, each described once.
TEST(ImportBasesTest, TheSampleIsSpreadOverTheImportAndEachFileIsDescribedOnce) {
  storage::DescriptorConfig config;
  config.options.points = 1024;  // a default build then fits FSD on 8 meshes and SD/HSD on 32
  config.options.scales = {1.0};
  constexpr std::size_t kFiles = 100;
  std::multiset<std::size_t> asked;
  std::mt19937 rng(7);
  std::normal_distribution<float> noise;
  const auto random = [&](int rows, int cols) {
    DescriptorMatrix m(rows, cols);
    for (Eigen::Index i = 0; i < m.size(); ++i) m.data()[i] = noise(rng);
    return m;
  };
  const PrepareFiles prepare = [&](const std::vector<std::size_t>& at) {
    std::vector<Result<PreparedMesh>> out;
    for (std::size_t a : at) {
      asked.insert(a);
      if (a == 3) {
        out.push_back(Status::InvalidArgument("file 3 does not parse"));
        continue;
      }
      PreparedMesh p;
      p.description.scales = {1.0};
      p.description.hsd.push_back(random(1024, engine::kHsdDim));
      p.description.fsd.push_back(random(1024, engine::kFsdDim));
      out.push_back(std::move(p));
    }
    return out;
  };
  const Result<ImportBases> fit = FitImportBases(config, 5, kFiles, prepare);
  ASSERT_TRUE(fit.ok()) << fit.status().ToString();
  ASSERT_NE(fit->bases, nullptr);
  std::vector<MeshId> positions(kFiles);
  for (std::size_t i = 0; i < kFiles; ++i) positions[i] = i;
  const std::vector<MeshId> hsd = PickFitMeshes(positions, 1024, BuildOptions{}.max_fit_rows);
  const std::vector<MeshId> fsd = PickFitMeshes(positions, 1024, BuildOptions{}.max_fsd_fit_rows);
  ASSERT_EQ(hsd.size(), 32u);
  ASSERT_EQ(fsd.size(), 8u);
  std::set<std::size_t> want(hsd.begin(), hsd.end());
  want.insert(fsd.begin(), fsd.end());
  EXPECT_EQ(std::set<std::size_t>(asked.begin(), asked.end()), want);
  EXPECT_EQ(asked.size(), want.size());  // none twice
  EXPECT_EQ(fit->prepared.size(), want.size());
  const bool three_sampled = want.count(3) > 0;
  EXPECT_EQ(fit->fitted_on, want.size() - (three_sampled ? 1 : 0));
  EXPECT_EQ(fit->bases->state.generation, 5u);
  EXPECT_EQ(fit->bases->bases.size(), 3u);
  EXPECT_EQ(fit->bases->Find(DescriptorType::kFsd, 0)->fitted_meshes, fsd.size() - (fsd[0] == 3 ? 1 : 0));
  for (const auto& [at, p] : fit->prepared) {
    if (!p.ok()) continue;
    EXPECT_TRUE(p->description.fsd.empty()) << at;  // raw FSDs are not held
    EXPECT_EQ(p->compressed_generation, 5u);
    EXPECT_EQ(p->compressed.size(), 3u);
    EXPECT_EQ(p->compressed.at({static_cast<int>(DescriptorType::kFsd), 0}).cols(), 51);
  }
}

}  // namespace
}  // namespace shapedb
