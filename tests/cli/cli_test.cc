// The shapedb command line, run as a real process.
#include <sys/wait.h>

#include <chrono>
#include <filesystem>
#include <set>
#include <sstream>
#include <thread>

#include <nlohmann/json.hpp>

#include <fstream>

#include <gtest/gtest.h>

#include "engine/eval/image.h"
#include "tests/test_util.h"

namespace shapedb {
namespace {

struct CliRun {
  int rc = -1;
  std::string out, err;
};

class CliTest : public ::testing::Test {
 protected:
  CliRun Cli(const std::string& args, const std::string& env = "") {
    const std::string out = dir_.File("stdout"), err = dir_.File("stderr");
    const std::string cmd = "cd '" + dir_.path().string() + "' && " + env + " '" + SHAPEDB_CLI_PATH + "' " + args +
                            " > '" + out + "' 2> '" + err + "'";
    const int status = std::system(cmd.c_str());
    CliRun r;
    r.rc = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    r.out = testing::ReadFile(out);
    r.err = testing::ReadFile(err);
    return r;
  }
  testing::TempDir dir_;
};

TEST_F(CliTest, InitInsertListShowRemove) {
  ASSERT_OK(WriteMeshFile(dir_.File("m1231.off"), testing::UnitCube()));
  ASSERT_OK(WriteMeshFile(dir_.File("cone.ply"), GenerateShape("lamp", 1).value(), MeshFormat::kPlyBinary));
  CliRun r = Cli("--db db init");
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_EQ(Cli("--db db init").rc, 1) << "a second init must fail";
  r = Cli("insert m1231.off cone.ply --class thing --db db");
  EXPECT_EQ(r.rc, 1) << "an unknown class needs --create-class";
  EXPECT_NE(r.err.find("create_class"), std::string::npos) << r.err;
  r = Cli("insert m1231.off cone.ply --class thing --create-class --db db");  // --db after the subcommand
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_NE(r.out.find("inserted m1231 as id 1"), std::string::npos) << r.out;
  r = Cli("list --json", "SHAPEDB_DB=db");  // database from the environment
  ASSERT_EQ(r.rc, 0) << r.err;
  const nlohmann::json list = nlohmann::json::parse(r.out);
  ASSERT_TRUE(list.is_array());
  ASSERT_EQ(list.size(), 2u);
  EXPECT_EQ(list[0]["id"], 1);
  EXPECT_EQ(list[0]["name"], "m1231");
  EXPECT_EQ(list[0]["class"], "thing");
  EXPECT_EQ(list[1]["name"], "cone");
  EXPECT_EQ(list[1]["source_format"], "ply-binary");
  r = Cli("--db db show m1231 --json");
  ASSERT_EQ(r.rc, 0) << r.err;
  const nlohmann::json show = nlohmann::json::parse(r.out);
  EXPECT_DOUBLE_EQ(show["stats"]["area"].get<double>(), 6.0);
  EXPECT_EQ(show["triangle_count"], 12);
  r = Cli("--db db show 1");
  EXPECT_NE(r.out.find("name         m1231"), std::string::npos) << r.out;
  EXPECT_EQ(Cli("--db db export m1231 out.obj").rc, 0);
  Result<ImportedMesh> exported = ReadMeshFile(dir_.File("out.obj"));
  ASSERT_TRUE(exported.ok());
  EXPECT_EQ(exported->mesh.V, testing::UnitCube().V);
  EXPECT_EQ(Cli("--db db remove 1").rc, 0);
  r = Cli("--db db show 1");
  EXPECT_EQ(r.rc, 1);
  EXPECT_NE(r.err.find("NotFound"), std::string::npos);
  r = Cli("--db db check --json");
  ASSERT_EQ(r.rc, 0) << r.out << r.err;
  EXPECT_EQ(nlohmann::json::parse(r.out)["ok"], true);
}

TEST_F(CliTest, ExitCodesSeparateUsageErrorsFromFailures) {
  // No command prints the usage; an unknown one is named (both once said only "A subcommand
  // is required").
  CliRun usage = Cli("");
  EXPECT_EQ(usage.rc, 2);
  EXPECT_NE(usage.err.find("no command given"), std::string::npos) << usage.err;
  EXPECT_NE(usage.err.find("Subcommands:"), std::string::npos) << usage.err;
  usage = Cli("--db db frobnicate");
  EXPECT_EQ(usage.rc, 2);
  EXPECT_NE(usage.err.find("unknown command 'frobnicate'"), std::string::npos) << usage.err;
  EXPECT_NE(usage.err.find("Subcommands:"), std::string::npos) << usage.err;
  usage = Cli("frobnicate --json");
  EXPECT_EQ(usage.rc, 2);
  EXPECT_NE(usage.out.find("unknown command 'frobnicate'"), std::string::npos) << usage.out;
  // --json before the command, as --db may be; a command that prints no JSON refuses it.
  EXPECT_EQ(Cli("--json --db nowhere info").rc, 1);
  EXPECT_NE(Cli("--json --db nowhere info").out.find("\"error\""), std::string::npos);
  usage = Cli("--json --db nowhere serve");
  EXPECT_EQ(usage.rc, 2);
  EXPECT_NE(usage.out.find("serve prints no JSON"), std::string::npos) << usage.out;
  EXPECT_EQ(Cli("--db db insert").rc, 2);
  EXPECT_EQ(Cli("--db db show").rc, 2);
  EXPECT_EQ(Cli("--help").rc, 0);
  EXPECT_EQ(Cli("--version").rc, 0);
  // A database that does not exist is a failure, not a usage error.
  CliRun r = Cli("--db nowhere list");
  EXPECT_EQ(r.rc, 1);
  EXPECT_NE(r.err.find("shapedb init"), std::string::npos) << r.err;
  ASSERT_EQ(Cli("--db db init").rc, 0);
  testing::WriteFile(dir_.File("bad.off"), "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 9\n");
  r = Cli("--db db insert bad.off");
  EXPECT_EQ(r.rc, 1);
  EXPECT_NE(r.err.find("bad.off:6: vertex index 2 of face 0 is 9"), std::string::npos) << r.err;
  // A missing query file is named once (it was "x.off: x.off: no such file").
  r = Cli("--db db query nosuch.off");
  EXPECT_EQ(r.rc, 1);
  EXPECT_NE(r.err.find("nosuch.off: no such file"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find("nosuch.off: nosuch.off"), std::string::npos) << r.err;
}

TEST_F(CliTest, ImportClassesAndDemo) {
  ASSERT_TRUE(WriteProceduralSet(dir_.File("models"), {.seed = 2, .models_per_class = 2}).ok());
  ASSERT_EQ(Cli("--db db init").rc, 0);
  CliRun r = Cli("--db db import models/procedural.cla models --json");
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_EQ(nlohmann::json::parse(r.out)["inserted"], 16);
  r = Cli("--db db classes --json --cla back.cla");
  ASSERT_EQ(r.rc, 0) << r.err;
  const nlohmann::json classes = nlohmann::json::parse(r.out);
  bool found_chair = false;
  for (const auto& c : classes) found_chair |= c["name"] == "chair" && c["parent"] == "furniture" && c["member_count"] == 2;
  EXPECT_TRUE(found_chair) << r.out;
  EXPECT_EQ(testing::ReadFile(dir_.File("back.cla")), testing::ReadFile(dir_.File("models/procedural.cla")));
  r = Cli("--db db set-class m1 table");
  EXPECT_EQ(r.rc, 0) << r.err;
  r = Cli("--db db list --class table --json");
  EXPECT_EQ(nlohmann::json::parse(r.out).size(), 3u);

  r = Cli("demo --out demo --per-class 2 --points 16");
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_NE(r.out.find("check: ok"), std::string::npos) << r.out;
  // A second demo run recreates its own folder; a foreign folder is never deleted.
  EXPECT_EQ(Cli("demo --out demo --per-class 2 --points 16").rc, 0);
  std::filesystem::create_directories(dir_.File("mine"));
  testing::WriteFile(dir_.File("mine/keep.txt"), "x");
  EXPECT_EQ(Cli("demo --out mine").rc, 1);
  EXPECT_TRUE(std::filesystem::exists(dir_.File("mine/keep.txt")));
}

TEST_F(CliTest, DescribeAndBuild) {
  ASSERT_OK(WriteMeshFile(dir_.File("chair.off"), GenerateShape("chair", 2).value()));
  CliRun r = Cli("describe chair.off --points 16 --scales 0.5,2 --type sd --type hsd --type fsd --json");
  ASSERT_EQ(r.rc, 0) << r.err;
  nlohmann::json j = nlohmann::json::parse(r.out);
  ASSERT_EQ(j["points"].size(), 16u);
  EXPECT_EQ(j["points"][0]["position"].size(), 3u);
  EXPECT_EQ(j["points"][0]["normal"].size(), 3u);
  for (const char* type : {"sd", "hsd", "fsd"}) {
    for (const char* scale : {"0.5", "2.0"}) {
      ASSERT_TRUE(j["descriptors"][type].contains(scale))
          << type << " " << scale << ": " << j["descriptors"][type].dump().substr(0, 80);
      ASSERT_EQ(j["descriptors"][type][scale].size(), 16u);
    }
  }
  EXPECT_EQ(j["descriptors"]["sd"]["0.5"][0].size(), 32u);
  EXPECT_EQ(j["descriptors"]["hsd"]["0.5"][0].size(), 512u);
  EXPECT_EQ(j["descriptors"]["fsd"]["2.0"][3].size(), 4352u);
  r = Cli("describe chair.off --type ghsd --type d2 --json");
  ASSERT_EQ(r.rc, 0) << r.err;
  j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["descriptors"]["ghsd"].size(), 512u);
  EXPECT_EQ(j["descriptors"]["d2"].size(), 64u);
  EXPECT_FALSE(j["descriptors"].contains("hsd"));
  EXPECT_EQ(Cli("describe chair.off --type nope").rc, 2);
  EXPECT_EQ(Cli("describe chair.off --points 8").rc, 2);
  r = Cli("describe chair.off --points 16");
  EXPECT_EQ(r.rc, 0);
  EXPECT_NE(r.out.find("hsd    1.0       512"), std::string::npos) << r.out;

  ASSERT_EQ(Cli("--db db init --points 16 --scales 1").rc, 0);
  ASSERT_TRUE(WriteProceduralSet(dir_.File("models"), {.seed = 4, .models_per_class = 1}).ok());
  ASSERT_EQ(Cli("--db db import models/procedural.cla models").rc, 0);
  EXPECT_EQ(Cli("--db db build --json").rc, 0);
  r = Cli("--db db build --json");  // the stored basis stays until an explicit refit
  ASSERT_EQ(r.rc, 0) << r.err;
  j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["pca_generation"], 1);
  EXPECT_EQ(j["meshes_compressed"], 0);
  EXPECT_TRUE(j["maintained"].get<bool>()) << "a first build makes the database live";
  EXPECT_EQ(j["truncation"], 128);
  r = Cli("--db db build --refit --json");
  ASSERT_EQ(r.rc, 0) << r.err;
  j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["pca_generation"], 2);
  EXPECT_EQ(j["pca"]["bases"].size(), 3u);
  EXPECT_TRUE(j["maintained"].get<bool>()) << "a plain build keeps the mode";
  // An insert into a maintained database is searchable at once: no warning. Into an exact
  // one it waits for the next build, and insert says so.
  ASSERT_OK(WriteMeshFile(dir_.File("extra.off"), GenerateShape("mug", 31).value()));
  r = Cli("--db db insert extra.off --class mug");
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_EQ(r.err.find("warning"), std::string::npos) << r.err;
  EXPECT_EQ(Cli("--db db build --mode exact --mode maintained").rc, 2) << "one mode or the other";
  r = Cli("--db db build --mode exact --json");
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_FALSE(nlohmann::json::parse(r.out)["maintained"].get<bool>());
  ASSERT_OK(WriteMeshFile(dir_.File("extra2.off"), GenerateShape("mug", 32).value()));
  r = Cli("--db db insert extra2.off --class mug");
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_NE(r.err.find("warning: distinction is exact"), std::string::npos) << r.err;
  r = Cli("--db db show m1 --json");
  ASSERT_EQ(r.rc, 0);
  j = nlohmann::json::parse(r.out);
  EXPECT_GT(j["storage_bytes"]["pca-hsd"].get<int>(), 0);
  EXPECT_GT(j["storage_bytes"]["total"].get<int>(), j["storage_bytes"]["geometry"].get<int>());
  EXPECT_EQ(Cli("--db db check").rc, 0);
}

TEST_F(CliTest, EvalWritesTablesMatricesPlotsImagesAndPages) {
  ASSERT_TRUE(WriteProceduralSet(dir_.File("models"), {.seed = 6, .models_per_class = 3}).ok());
  ASSERT_EQ(Cli("--db db init --points 16 --scales 0.5,1").rc, 0);
  std::filesystem::create_directories(dir_.File("out"));
  CliRun r =
      Cli("--db db eval --cla models/procedural.cla --models models --method ghsd --method d2 --method shells "
          "--method local-l2 --method local-l2-distinct@0.5 --method local-l2-random --method local-l2-likely "
          "--matrix out/m.matrix --plot out/pr.svg --pr-csv out/pr.csv --tier-image out/tier.png "
          "--distance-image out/dist.png --html out/html --json");
  ASSERT_EQ(r.rc, 0) << r.err;
  const nlohmann::json table = nlohmann::json::parse(r.out);
  ASSERT_EQ(table.size(), 7u);
  double norm_sum = 0;
  for (const auto& row : table) {
    EXPECT_EQ(row["queries"], 24);
    EXPECT_GE(row["dcg"].get<double>(), 0.0);
    EXPECT_LE(row["dcg"].get<double>(), 1.0);
    norm_sum += row["normalized_dcg"].get<double>();
  }
  EXPECT_NEAR(norm_sum, 0.0, 1e-9);               // normalized DCG averages to zero across methods
  EXPECT_GT(table[0]["dcg"].get<double>(), 0.4);  // procedural classes are easy for GHSD
  EXPECT_EQ(std::filesystem::file_size(dir_.File("out/m-ghsd.matrix")), 24u * 24u * 4u);
  EXPECT_TRUE(std::filesystem::exists(dir_.File("out/m-local-l2-distinct_0.5.matrix")));
  EXPECT_NE(testing::ReadFile(dir_.File("out/pr.svg")).find("<polyline"), std::string::npos);
  EXPECT_EQ(testing::ReadFile(dir_.File("out/pr.csv")).rfind("recall,ghsd,d2,shells,local-l2,", 0), 0u);
  EXPECT_TRUE(std::filesystem::exists(dir_.File("out/tier-shells.png")));
  EXPECT_TRUE(std::filesystem::exists(dir_.File("out/dist-local-l2-likely.png")));
  EXPECT_TRUE(std::filesystem::exists(dir_.File("out/html/index.html")));
  EXPECT_TRUE(std::filesystem::exists(dir_.File("out/html/matches/1.html")));
  EXPECT_TRUE(std::filesystem::exists(dir_.File("out/html/thumbs/1.png")));
  // The heat map export and bad methods.
  r = Cli("--db db export m1 out/heat.ply --heatmap --scale 0.5");
  EXPECT_EQ(r.rc, 0) << r.err;
  EXPECT_TRUE(ReadMeshFile(dir_.File("out/heat.ply")).ok());
  EXPECT_EQ(Cli("--db db export m1 out/heat.ply --heatmap --scale 3").rc, 1);
  r = Cli("--db db eval --cla models/procedural.cla --method nonsense");
  EXPECT_EQ(r.rc, 1);
  EXPECT_NE(r.err.find("unknown method 'nonsense'"), std::string::npos) << r.err;
}

TEST_F(CliTest, SimplifyAndIcon) {
  ASSERT_TRUE(WriteProceduralSet(dir_.File("models"), {.seed = 8, .models_per_class = 3}).ok());
  ASSERT_EQ(Cli("--db db init --points 16 --scales 0.25,1").rc, 0);
  ASSERT_EQ(Cli("--db db import models/procedural.cla models").rc, 0);
  // The default descriptor (FSD): on this 16-point database m1's most distinctive region is
  // seen from none of the icon's candidate views, so the icon shows the next one (a regression
  // test: the icon once showed the hidden region, with 0 % of it in view).
  ASSERT_EQ(Cli("--db db build").rc, 0);
  const Mesh m1 = ReadMeshFile(dir_.File("models/db/0/m1/m1.off")).value().mesh;
  const auto faces = static_cast<int>(m1.F.rows());
  ASSERT_GT(faces, 40);
  // A stored mesh, by ratio and by face count, weighted by its distinction.
  CliRun r = Cli("--db db simplify m1 half.off --ratio 0.5");
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_NE(r.out.find("weighted by distinction"), std::string::npos) << r.out;
  EXPECT_LE(ReadMeshFile(dir_.File("half.off")).value().mesh.F.rows(), faces / 2);
  r = Cli("--db db simplify m1 small.ply --faces 20 --json");
  ASSERT_EQ(r.rc, 0) << r.err;
  nlohmann::json j = nlohmann::json::parse(r.out);
  EXPECT_LE(j["faces"].get<int>(), 20);
  EXPECT_EQ(j["target_faces"], 20);
  EXPECT_EQ(j["weighting"], "distinction");
  EXPECT_EQ(j["predicted"], false);
  EXPECT_EQ(ReadMeshFile(dir_.File("small.ply")).value().mesh.F.rows(), j["faces"].get<int>());
  // A file: predicted distinction, or without weighting and without any database.
  ASSERT_OK(WriteMeshFile(dir_.File("new.off"), GenerateShape("lamp", 77).value()));
  r = Cli("--db db simplify new.off new-small.obj --ratio 0.3 --json");
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_EQ(nlohmann::json::parse(r.out)["predicted"], true);
  r = Cli("--db nowhere simplify new.off plain.stl --ratio 0.3 --weighting none");
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_NE(r.out.find("plain quadrics"), std::string::npos) << r.out;
  EXPECT_FALSE(std::filesystem::exists(dir_.File("nowhere")));
  // Usage errors exit 2, failures 1, and nothing is written.
  EXPECT_EQ(Cli("--db db simplify m1 x.off").rc, 2) << "neither --faces nor --ratio";
  EXPECT_EQ(Cli("--db db simplify m1 x.off --faces 2").rc, 2);
  EXPECT_EQ(Cli("--db db simplify m1 x.off --faces 10 --ratio 0.5").rc, 2);
  EXPECT_EQ(Cli("--db db simplify m1 x.off --ratio 1.5").rc, 2);
  EXPECT_EQ(Cli("--db db simplify m1 x.off --faces 10 --weighting bogus").rc, 2);
  r = Cli("--db db simplify m1 x.off --faces " + std::to_string(faces + 5));
  EXPECT_EQ(r.rc, 1);
  EXPECT_NE(r.err.find("not below the mesh's"), std::string::npos) << r.err;
  r = Cli("--db db simplify nosuch x.off --faces 10");
  EXPECT_EQ(r.rc, 1);
  EXPECT_NE(r.err.find("neither a mesh file nor a stored mesh"), std::string::npos) << r.err;
  r = Cli("--db db simplify m1 x.off --faces 10 --scale 0.5");
  EXPECT_EQ(r.rc, 1);
  EXPECT_NE(r.err.find("the database's scales are 0.25, 1"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(dir_.File("x.off")));

  // Icons: the region, with a heat map, the whole mesh, a file.
  r = Cli("--db db icon m1 icon.png --size 64 --json");
  ASSERT_EQ(r.rc, 0) << r.err;
  j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["region"]["center"].size(), 3u);
  EXPECT_GT(j["visible_fraction"].get<double>(), 0.0);
  EXPECT_GE(j["region"]["rank"].get<int>(), 1)
      << "m1's most distinctive region is in view: the test no longer covers a hidden one";
  const engine::RgbImage icon = engine::ReadPng(dir_.File("icon.png")).value();
  EXPECT_EQ(icon.width, 64);
  EXPECT_EQ(Cli("--db db icon m1 heat.png --heatmap").rc, 0);
  EXPECT_EQ(Cli("--db db icon m1 whole.png --whole").rc, 0);
  EXPECT_EQ(Cli("--db db icon new.off file.png").rc, 0);
  EXPECT_EQ(engine::ReadPng(dir_.File("heat.png")).value().width, 256);
  EXPECT_EQ(Cli("--db db icon m1 bad.png --size 4").rc, 2);
  EXPECT_EQ(Cli("--db db icon m1 bad.png --scale 0.5").rc, 1);
  // One default scale (0.25 where the database has it) for icon, simplify and export --heatmap.
  EXPECT_EQ(nlohmann::json::parse(Cli("--db db icon m1 default.png --json").out)["scale"], 0.25);
  EXPECT_EQ(nlohmann::json::parse(Cli("--db db simplify m1 default.off --faces 20 --json").out)["scale"], 0.25);
  EXPECT_EQ(nlohmann::json::parse(Cli("--db db export m1 default.ply --heatmap --json").out)["scale"], 0.25);
  // Best-match pages with icons.
  r = Cli("--db db eval --cla models/procedural.cla --method pds --html pages --icons");
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_TRUE(std::filesystem::exists(dir_.File("pages/thumbs/1.png")));
  EXPECT_EQ(engine::ReadPng(dir_.File("pages/thumbs/1.png")).value().width, 128);
}

TEST_F(CliTest, QueryAndClassify) {
  ASSERT_TRUE(WriteProceduralSet(dir_.File("models"), {.seed = 8, .models_per_class = 3}).ok());
  ASSERT_EQ(Cli("--db db init --points 16 --scales 0.5,1").rc, 0);
  ASSERT_EQ(Cli("--db db import models/procedural.cla models").rc, 0);
  EXPECT_EQ(Cli("--db db query models/db/0/m1/m1.off").rc, 1) << "no build yet";
  ASSERT_EQ(Cli("--db db build").rc, 0);
  CliRun r = Cli("--db db query models/db/0/m1/m1.off --top 3 --json");
  ASSERT_EQ(r.rc, 0) << r.err;
  nlohmann::json j = nlohmann::json::parse(r.out);
  ASSERT_EQ(j["matches"].size(), 3u);
  EXPECT_EQ(j["matches"][0]["name"], "m1");  // a stored mesh's own file finds itself first
  EXPECT_EQ(j["targets"], 24);
  // Every match has its rank and the score it is ordered by; its pairs only when asked for.
  EXPECT_EQ(j["matches"][0]["rank"], 1);
  EXPECT_LE(j["matches"][0]["score"].get<double>(), j["matches"][1]["score"].get<double>());
  EXPECT_FALSE(j["matches"][0].contains("pairs"));
  r = Cli("--db db query models/db/0/m1/m1.off --top 3 --pairs --json");
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_FALSE(nlohmann::json::parse(r.out)["matches"][0]["pairs"].empty());
  // Scale weights: one per scale of the database (this one has 0.5 and 1), else refused by name.
  r = Cli("--db db query --id m2 --top 4 --scale-weights 1,0.5 --json");
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_EQ(nlohmann::json::parse(r.out)["matches"].size(), 4u);
  r = Cli("--db db query --id m2 --scale-weights 1");
  EXPECT_EQ(r.rc, 1);
  EXPECT_NE(r.err.find("scale_weights"), std::string::npos) << r.err;
  r = Cli("--db db query --id m2 --top 4 --fast --json");
  ASSERT_EQ(r.rc, 0) << r.err;
  j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["targets"], 23);
  for (const auto& m : j["matches"]) EXPECT_NE(m["name"], "m2");
  r = Cli("--db db query");
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.err.find("give a mesh file, --id or --list"), std::string::npos) << r.err;
  EXPECT_EQ(Cli("--db db query a.off --id 1").rc, 1) << "two queries, the first of a missing file";
  ASSERT_OK(WriteMeshFile(dir_.File("new.off"), GenerateShape("airplane", 4242).value()));
  r = Cli("--db db classify new.off --json");
  ASSERT_EQ(r.rc, 0) << r.err;
  j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["class"], "airplane") << r.out;
  EXPECT_GT(j["score"].get<double>(), 0.0);
  r =
      Cli("--db db eval --cla models/procedural.cla --method pds --method pds-fast --method pds-scale1 --method "
          "pds-fast4 --json");
  ASSERT_EQ(r.rc, 0) << r.err;
  j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j.size(), 4u);
  EXPECT_GT(j[0]["dcg"].get<double>(), 0.5);
  // Issue 20: cross-validation, and a classification other than the stored one.
  r = Cli("--db db eval --cla models/procedural.cla --folds 3 --method pds --method ghsd --fold-csv folds.csv --json");
  ASSERT_EQ(r.rc, 0) << r.err;
  j = nlohmann::json::parse(r.out);
  ASSERT_EQ(j.size(), 2u);
  EXPECT_EQ(j[0]["distinction"], "per fold");
  EXPECT_EQ(j[0]["queries"], 24);
  ASSERT_EQ(j[0]["folds"].size(), 3u);
  EXPECT_EQ(j[0]["folds"][0]["queries"], 8);
  EXPECT_GT(j[0]["dcg"].get<double>(), 0.3);
  EXPECT_NE(testing::ReadFile(dir_.File("folds.csv")).find("pds,2,8,"), std::string::npos);
  r = Cli("--db db eval --cla models/procedural.cla --folds 3 --method pds");
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_NE(r.out.find("3-fold cross-validation"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("per fold"), std::string::npos) << r.out;
  // Issue 36 item 5(b): folds queried among themselves, unlabeled beside the others' labels, or
  // every mesh labeled (the baseline), or with every label hidden. Three models a class in two
  // folds: a query counts where its class has another member in its fold (two of each three).
  for (const char* protocol : {"unlabeled-fold", "labeled-fold"}) {
    r = Cli(std::string("--db db eval --cla models/procedural.cla --folds 2 --method pds --json --protocol ") +
            protocol);
    ASSERT_EQ(r.rc, 0) << r.err << r.out;
    j = nlohmann::json::parse(r.out);
    EXPECT_EQ(j[0]["protocol"], protocol);
    EXPECT_EQ(j[0]["queries"], 16);
    EXPECT_GT(j[0]["dcg"].get<double>(), 0.3);
  }
  r = Cli("--db db eval --cla models/procedural.cla --folds 2 --method pds --protocol labeled-fold --hide-labels");
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_NE(r.out.find("every label hidden"), std::string::npos) << r.out;
  EXPECT_EQ(Cli("--db db eval --cla models/procedural.cla --method pds --protocol unlabeled-fold").rc, 2);
  EXPECT_EQ(Cli("--db db eval --cla models/procedural.cla --folds 3 --method pds --protocol bogus").rc, 2);
  EXPECT_EQ(Cli("--db db eval --cla models/procedural.cla --folds 3 --method pds --protocol unlabeled-fold "
                "--hide-labels")
                .rc,
            2);
  EXPECT_EQ(Cli("--db db eval --cla models/procedural.cla --folds 3 --method pds --matrix m.matrix").rc, 2);
  EXPECT_EQ(Cli("--db db eval --cla models/procedural.cla --fold-csv f.csv --method pds").rc, 2);
  EXPECT_EQ(Cli("--db db eval --cla models/procedural.cla --folds 1 --method pds").rc, 2);
  EXPECT_EQ(Cli("--db db eval --cla models/procedural.cla --folds 3 --method local-l2-distinct").rc, 1);
  // --plot-method names curves of the methods evaluated, and needs --plot.
  EXPECT_EQ(Cli("--db db eval --cla models/procedural.cla --method pds --plot-method pds").rc, 2);
  EXPECT_EQ(Cli("--db db eval --cla models/procedural.cla --method pds --plot p.svg --plot-method ghsd").rc, 2);
  ASSERT_EQ(Cli("--db db eval --cla models/procedural.cla --method pds --method ghsd --plot p.svg --plot-method ghsd")
                .rc,
            0);
  const std::string plot = testing::ReadFile(dir_.File("p.svg"));
  EXPECT_NE(plot.find(">ghsd<"), std::string::npos);
  EXPECT_EQ(plot.find(">pds<"), std::string::npos) << "a curve not asked for";
  {
    // Two coarse classes of four procedural classes each; the database keeps its own.
    const Classification fine = ReadClassificationFile(dir_.File("models/procedural.cla")).value();
    Classification coarse;
    coarse.classes = {{"g0", "", {}}, {"g1", "", {}}};
    for (std::size_t c = 0; c < fine.classes.size(); ++c) {
      for (const std::string& m : fine.classes[c].models) coarse.classes[c % 2].models.push_back(m);
    }
    std::ofstream(dir_.File("coarse.cla")) << FormatClassification(coarse);
    r = Cli("--db db eval --cla coarse.cla --method pds --plot coarse.svg --json");
    ASSERT_EQ(r.rc, 0) << r.err;
    j = nlohmann::json::parse(r.out);
    EXPECT_EQ(j[0]["distinction"], "recomputed");
    EXPECT_EQ(j[0]["queries"], 24);
    EXPECT_TRUE(std::filesystem::exists(dir_.File("coarse.svg")));
    r = Cli("--db db classes --json");
    ASSERT_EQ(r.rc, 0) << r.err;
    EXPECT_EQ(r.out.find("g0"), std::string::npos) << r.out;
  }
  r = Cli("--db db eval --cla models/procedural.cla --method pds-fast0 --json");
  EXPECT_NE(r.rc, 0);
  // Under --json the error is JSON on stdout.
  EXPECT_NE(nlohmann::json::parse(r.out)["error"]["message"].get<std::string>().find("pds-fast0"), std::string::npos)
      << r.out;
  // Regression: a number beyond int in a method name aborted the CLI (an uncaught
  // std::out_of_range from std::stoi); it is a clear error now, exit code 1.
  for (const char* method : {"pds-f99999999999", "pds-fast99999999999", "pds-maxrank1e999", "local-l2@1e999"}) {
    r = Cli(std::string("--db db eval --cla models/procedural.cla --method ") + method);
    EXPECT_EQ(r.rc, 1) << method << ": " << r.err;
    EXPECT_NE(r.err.find(std::string("'") + method + "'"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("out of range"), std::string::npos) << r.err;
    EXPECT_EQ(r.err.find("terminate"), std::string::npos) << r.err;
  }
}

// Issue 19: the same exit code for the same kind of error in every command: 1 when the
// operation fails (a missing file, an unknown id), 2 when the command line is wrong (an
// unknown flag, a bad flag value).
TEST_F(CliTest, EveryCommandExitsOneOnFailureAndTwoOnBadUsage) {
  ASSERT_EQ(Cli("--db db init --points 16 --scales 1").rc, 0);
  ASSERT_OK(WriteMeshFile(dir_.File("a.off"), testing::UnitCube()));
  ASSERT_EQ(Cli("--db db insert a.off").rc, 0);
  const std::vector<std::string> missing_file = {
      "insert nofile.off", "import no.cla nodir", "import-folder nodir", "import-classification no.cla",
      "describe nofile.off",
      "query nofile.off", "classify nofile.off", "simplify nofile.off out.off --faces 10",
      "icon nofile.off out.png", "eval --cla no.cla", "serve --token-file nofile --port 0",
      "export 1 nodir/sub/out.off", "query --list nofile.txt", "backup db"};
  for (const std::string& args : missing_file) {
    const CliRun r = Cli("--db db " + args);
    EXPECT_EQ(r.rc, 1) << args << ": " << r.err;
    EXPECT_NE(r.err.find("shapedb: error:"), std::string::npos) << args << ": " << r.err;
  }
  const std::vector<std::string> bad_id = {"remove 999",           "set-class 999 x", "show 999",
                                           "export 999 out.off",   "query --id 999",  "classify --id nosuch",
                                           "simplify 999 o.off --faces 9", "icon 999 o.png"};
  for (const std::string& args : bad_id) {
    const CliRun r = Cli("--db db " + args);
    EXPECT_EQ(r.rc, 1) << args << ": " << r.err;
    EXPECT_NE(r.err.find("NotFound"), std::string::npos) << args << ": " << r.err;
  }
  EXPECT_EQ(Cli("--db nowhere info").rc, 1);
  const std::vector<std::string> commands = {"init",  "insert a.off", "import a b", "import-folder d",
                                             "import-classification c.cla", "remove 1",
                                             "set-class 1 x", "list", "show 1", "classes", "check", "export 1 o.off",
                                             "info",  "backup b", "compact", "describe a.off", "build", "eval",
                                             "query a.off", "classify a.off", "simplify a.off o.off", "icon a.off o.png",
                                             "serve", "demo"};
  for (const std::string& args : commands) {
    const CliRun r = Cli("--db db " + args + " --bogus-flag");
    EXPECT_EQ(r.rc, 2) << args << ": " << r.err;
  }
  // Bad values of flags.
  for (const char* args : {"query a.off --top 0", "query a.off --top abc", "build --distinction-metric bogus",
                                  "build --descriptor bogus", "query a.off --k 17", "--wait -1 list",
                                  "export 1 heat.off --heatmap", "insert a.off b.off --name x"}) {
    const CliRun r = Cli("--db db " + std::string(args));
    EXPECT_EQ(r.rc, 2) << args << ": " << r.err;
    EXPECT_EQ(r.err.find("179769313486"), std::string::npos) << args << ": " << r.err;
  }
  CliRun r = Cli("--db db query a.off --top 0");
  EXPECT_NE(r.err.find("must be 1 to 10000"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(dir_.File("heat.off")));
  // Under --json the error is JSON on stdout, usage errors too.
  for (const std::string args : {"show 999 --json", "query nofile.off --json", "list --bogus --json",
                                  "query --json", "insert nofile.off --json"}) {
    r = Cli("--db db " + args);
    const nlohmann::json j = nlohmann::json::parse(r.out, nullptr, false);
    ASSERT_FALSE(j.is_discarded()) << args << ": " << r.out;
    if (args.starts_with("insert")) {
      ASSERT_EQ(j["failures"].size(), 1u) << r.out;
      EXPECT_EQ(j["failures"][0]["error"]["code"], "NotFound") << r.out;
    } else {
      EXPECT_TRUE(j["error"]["code"].is_string()) << args << ": " << r.out;
      EXPECT_TRUE(j["error"]["message"].is_string()) << args << ": " << r.out;
    }
  }
  EXPECT_EQ(nlohmann::json::parse(Cli("--db db show 999 --json").out)["error"]["code"], "NotFound");
  EXPECT_EQ(nlohmann::json::parse(Cli("--db db list --bogus --json").out)["error"]["code"], "InvalidArgument");
}

TEST_F(CliTest, WritesRefuseWhatAUserDidNotMean) {
  // init never mixes a database into a folder of other files.
  std::filesystem::create_directories(dir_.File("mine"));
  testing::WriteFile(dir_.File("mine/notes.txt"), "mine");
  CliRun r = Cli("--db mine init");
  EXPECT_EQ(r.rc, 1);
  EXPECT_NE(r.err.find("not empty"), std::string::npos) << r.err;
  EXPECT_EQ(std::distance(std::filesystem::directory_iterator(dir_.File("mine")), {}), 1);
  std::filesystem::create_directories(dir_.File("empty"));
  EXPECT_EQ(Cli("--db empty init").rc, 0) << "an empty folder is fine";

  ASSERT_TRUE(WriteProceduralSet(dir_.File("models"), {.seed = 3, .models_per_class = 1}).ok());
  r = Cli("--db db init --points 16 --scales 1 --json");
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_EQ(nlohmann::json::parse(r.out)["descriptors"]["points"], 16);
  ASSERT_EQ(Cli("--db db import models/procedural.cla models").rc, 0);
  ASSERT_OK(WriteMeshFile(dir_.File("c.off"), testing::UnitCube()));
  EXPECT_EQ(Cli("--db db insert c.off --class nosuchclass").rc, 1);
  r = Cli("--db db insert c.off --class chair --json");
  ASSERT_EQ(r.rc, 0) << r.err;
  nlohmann::json j = nlohmann::json::parse(r.out);
  ASSERT_EQ(j["inserted"].size(), 1u);
  EXPECT_EQ(j["inserted"][0]["name"], "c");
  EXPECT_EQ(j["inserted"][0]["class"], "chair");
  const int id = j["inserted"][0]["id"].get<int>();
  // The source is recorded absolute.
  j = nlohmann::json::parse(Cli("--db db show c --json").out);
  EXPECT_EQ(j["source_path"], std::filesystem::canonical(dir_.File("c.off")).string());
  EXPECT_TRUE(j["distinction"].is_null()) << "no build yet";
  // set-class: an unknown class needs --create-class; "" unclassifies and creates no class.
  EXPECT_EQ(Cli("--db db set-class c nosuch").rc, 1);
  r = Cli("--db db set-class c \"\" --json");
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_TRUE(nlohmann::json::parse(r.out)["class"].is_null()) << r.out;
  for (const auto& c : nlohmann::json::parse(Cli("--db db classes --json").out)) EXPECT_NE(c["name"], "");
  r = Cli("--db db set-class c newclass --create-class --json");
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_EQ(nlohmann::json::parse(r.out)["class"], "newclass");
  // list --class takes a subtree, and an unknown class is an error.
  r = Cli("--db db list --class furniture --json");
  ASSERT_EQ(r.rc, 0) << r.err;
  std::set<std::string> classes;
  for (const auto& m : nlohmann::json::parse(r.out)) classes.insert(m["class"].get<std::string>());
  EXPECT_TRUE(classes.contains("chair") && classes.contains("table") && classes.contains("lamp")) << r.out;
  EXPECT_FALSE(classes.contains("airplane")) << r.out;
  r = Cli("--db db list --class nosuch");
  EXPECT_EQ(r.rc, 1);
  EXPECT_NE(r.err.find("nosuch"), std::string::npos) << r.err;
  r = Cli("--db db remove " + std::to_string(id) + " --json");
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_EQ(nlohmann::json::parse(r.out)["removed"]["name"], "c");
}

// Issue 36: labels in the workflow. A folder of class folders imports classified; its classes
// written as a .cla classify the same meshes again after they lost their labels; a .cla naming
// a missing mesh changes nothing.
TEST_F(CliTest, ClassesFromFoldersAndImportClassificationRoundTrip) {
  ASSERT_EQ(Cli("--db db init --points 16 --scales 1").rc, 0);
  std::filesystem::create_directories(dir_.File("real/Bicycle"));
  std::filesystem::create_directories(dir_.File("real/Chess"));
  ASSERT_OK(WriteMeshFile(dir_.File("real/Bicycle/D00016.obj"), GenerateShape("car", 1).value()));
  ASSERT_OK(WriteMeshFile(dir_.File("real/Bicycle/D00017.obj"), GenerateShape("car", 2).value()));
  ASSERT_OK(WriteMeshFile(dir_.File("real/Chess/D00040.obj"), GenerateShape("mug", 3).value()));
  CliRun r = Cli("--db db import-folder real --classes-from-folders --json");
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_EQ(nlohmann::json::parse(r.out)["inserted"], 3);
  r = Cli("--db db classes --cla real.cla --json");
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_EQ(nlohmann::json::parse(r.out).size(), 2u) << r.out;
  const std::string listed = Cli("--db db list --json").out;
  // Unclassified by replacing with an empty classification, classified again from the .cla.
  testing::WriteFile(dir_.File("empty.cla"), "PSB 1\n0 0\n");
  r = Cli("--db db import-classification empty.cla --replace --json");
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_EQ(nlohmann::json::parse(r.out)["unclassified"], 3) << r.out;
  r = Cli("--db db import-classification real.cla");
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_NE(r.out.find("3 meshes classified"), std::string::npos) << r.out;
  EXPECT_EQ(Cli("--db db list --json").out, listed);
  // One missing model: nothing changes, and the error names it.
  testing::WriteFile(dir_.File("part.cla"), "PSB 1\n1 2\nChess 0 2\nD00016\nD99999\n");
  r = Cli("--db db import-classification part.cla");
  EXPECT_EQ(r.rc, 1);
  EXPECT_NE(r.err.find("D99999"), std::string::npos) << r.err;
  EXPECT_EQ(Cli("--db db list --json").out, listed);
  EXPECT_EQ(Cli("--db db check --deep").rc, 0);
}

// Issue 36, the new user's loop: a folder imported without labels builds (unsupervised, and says
// what labels would add), `info` says which labels the distinction used, and the meshes are
// searched by id and by file at once.
TEST_F(CliTest, AnUnlabeledFolderBuildsAndIsSearched) {
  ASSERT_EQ(Cli("--db db init --points 16 --scales 1").rc, 0);
  std::filesystem::create_directories(dir_.File("real"));
  for (int i = 0; i < 6; ++i) {
    ASSERT_OK(WriteMeshFile(dir_.File("real/D0000" + std::to_string(i) + ".obj"),
                            GenerateShape(i % 2 == 0 ? "car" : "mug", static_cast<std::uint64_t>(i)).value()));
  }
  ASSERT_EQ(Cli("--db db import-folder real").rc, 0);
  CliRun r = Cli("--db db build");
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_NE(r.out.find("without labels"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("build again"), std::string::npos) << r.out;
  r = Cli("--db db info");
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_NE(r.out.find("unsupervised"), std::string::npos) << r.out;
  r = Cli("--db db query --id D00002 --top 3 --json");
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_EQ(nlohmann::json::parse(r.out)["matches"].size(), 3u) << r.out;
  r = Cli("--db db query real/D00002.obj --top 1 --json");
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_EQ(nlohmann::json::parse(r.out)["matches"][0]["name"], "D00002") << r.out;
  // Labels later: info says the next build uses them.
  ASSERT_EQ(Cli("--db db set-class D00000 car --create-class").rc, 0);
  ASSERT_EQ(Cli("--db db set-class D00002 car").rc, 0);
  r = Cli("--db db info");
  EXPECT_NE(r.out.find("build to use their classes"), std::string::npos) << r.out;
  EXPECT_EQ(Cli("--db db check --deep").rc, 0);
  r = Cli("--db db build");
  EXPECT_NE(r.out.find("of 2 classified meshes and 4 unclassified ones measured against the class their lists predict"),
            std::string::npos)
      << r.out;
  r = Cli("--db db info");
  EXPECT_NE(r.out.find("partly labeled"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("4 unclassified ones against the class their lists predicted"), std::string::npos) << r.out;
  // The one class there is: every unclassified mesh is measured as a car until it is labeled.
  r = Cli("--db db show D00001");
  EXPECT_NE(r.out.find("measured as  car (predicted at the build)"), std::string::npos) << r.out;
  r = Cli("--db db show D00001 --json");
  EXPECT_EQ(nlohmann::json::parse(r.out)["distinction"]["distinction_class"], "car") << r.out;
  EXPECT_EQ(Cli("--db db check --deep").rc, 0);
}

TEST_F(CliTest, InfoShowCheckDescribeBackupCompactAndManyQueries) {
  ASSERT_TRUE(WriteProceduralSet(dir_.File("models"), {.seed = 5, .models_per_class = 2}).ok());
  ASSERT_EQ(Cli("--db db init --points 16 --scales 0.5,1").rc, 0);
  ASSERT_EQ(Cli("--db db import models/procedural.cla models").rc, 0);
  // import-folder: unclassified meshes named by file.
  std::filesystem::create_directories(dir_.File("loose/sub"));
  ASSERT_OK(WriteMeshFile(dir_.File("loose/sub/first.obj"), GenerateShape("mug", 91).value()));
  ASSERT_OK(WriteMeshFile(dir_.File("loose/second.stl"), GenerateShape("chair", 92).value()));
  CliRun r = Cli("--db db import-folder loose --json");
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_EQ(nlohmann::json::parse(r.out)["inserted"], 2);
  ASSERT_EQ(Cli("--db db build").rc, 0);

  r = Cli("--db db info --json");
  ASSERT_EQ(r.rc, 0) << r.err;
  nlohmann::json j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["meshes"], 18);
  EXPECT_EQ(j["classified"], 16);
  EXPECT_TRUE(j["distinction"]["maintained"].get<bool>());
  EXPECT_GT(j["disk_bytes"].get<double>(), 0);
  r = Cli("--db db info");
  EXPECT_NE(r.out.find("meshes       18 (16 classified"), std::string::npos) << r.out;

  // show holds distinction and the selected features.
  j = nlohmann::json::parse(Cli("--db db show m1 --json").out);
  ASSERT_EQ(j["distinction"]["scales"].size(), 2u) << j.dump();
  EXPECT_FALSE(j["distinction"]["scales"][0]["selected"].empty());
  EXPECT_TRUE(j["distinction"]["scales"][0]["mean_distinction"].is_number());
  r = Cli("--db db show m1");
  EXPECT_NE(r.out.find("selected features"), std::string::npos) << r.out;

  // check --deep says what it compared.
  j = nlohmann::json::parse(Cli("--db db check --deep --json").out);
  EXPECT_TRUE(j["ok"].get<bool>());
  EXPECT_TRUE(j["deep"].get<bool>());
  EXPECT_TRUE(j["deep_recomputed"].get<bool>());
  EXPECT_GT(j["deep_records"].get<int>(), 0);
  EXPECT_FALSE(nlohmann::json::parse(Cli("--db db check --json").out)["deep"].get<bool>());

  // describe: a summary by default, the full descriptors with --type.
  r = Cli("describe models/db/0/m1/m1.off --points 16 --json");
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_LT(r.out.size(), 10000u);
  j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["points"], 16);
  EXPECT_EQ(j["descriptors"]["hsd"]["1.0"]["dim"], 512);
  r = Cli("describe models/db/0/m1/m1.off --points 16 --type sd --json");
  EXPECT_EQ(nlohmann::json::parse(r.out)["descriptors"]["sd"]["1.0"].size(), 16u);

  // Help shows defaults.
  r = Cli("query --help");
  EXPECT_NE(r.out.find("--top INT=10"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("--within-class"), std::string::npos) << r.out;

  // Many queries: JSON Lines, one per query, errors in their place.
  testing::WriteFile(dir_.File("queries.txt"), "# a list\nmodels/db/0/m2/m2.off\nid:m3\n\nnofile.off\n");
  r = Cli("--db db query models/db/0/m1/m1.off --list queries.txt --top 2 --json");
  EXPECT_EQ(r.rc, 1) << "one of them failed";
  std::vector<nlohmann::json> lines;
  std::stringstream in(r.out);
  for (std::string line; std::getline(in, line);) lines.push_back(nlohmann::json::parse(line));
  ASSERT_EQ(lines.size(), 4u) << r.out;
  EXPECT_EQ(lines[0]["input"], "models/db/0/m1/m1.off");
  EXPECT_EQ(lines[0]["matches"][0]["name"], "m1");
  EXPECT_EQ(lines[1]["matches"][0]["name"], "m2");
  EXPECT_EQ(lines[2]["input"], "id m3");
  for (const auto& m : lines[2]["matches"]) EXPECT_NE(m["name"], "m3");
  EXPECT_EQ(lines[3]["error"]["code"], "NotFound");
  // Filters.
  r = Cli("--db db query --id m1 --top 50 --within-class furniture --json");
  ASSERT_EQ(r.rc, 0) << r.err;
  j = nlohmann::json::parse(r.out);
  ASSERT_FALSE(j["matches"].empty());
  for (const auto& m : j["matches"]) {
    EXPECT_TRUE(m["class"] == "chair" || m["class"] == "table" || m["class"] == "lamp") << m.dump();
  }
  r = Cli("--db db query --id m1 --within-ids 2,3 --json");
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_EQ(nlohmann::json::parse(r.out)["matches"].size(), 2u);
  // classify by id and the results page.
  r = Cli("--db db classify --id m1 --json");
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_TRUE(nlohmann::json::parse(r.out)["class"].is_string());
  r = Cli("--db db query models/db/0/m1/m1.off --id m2 --top 3 --html page");
  ASSERT_EQ(r.rc, 0) << r.err;
  const std::string html = testing::ReadFile(dir_.File("page/index.html"));
  EXPECT_NE(html.find("Legend"), std::string::npos);
  EXPECT_NE(html.find("predicted class: <b>"), std::string::npos) << html;
  EXPECT_NE(html.find("<h2>id m2</h2>"), std::string::npos) << html;
  EXPECT_NE(html.find("href=\"file://"), std::string::npos) << html;
  EXPECT_TRUE(std::filesystem::exists(dir_.File("page/thumbs/query1.png")));
  EXPECT_TRUE(std::filesystem::exists(dir_.File("page/thumbs/query2.png")));

  // backup and compact.
  r = Cli("--db db backup copy --json");
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_EQ(Cli("--db db backup copy").rc, 1) << "the copy exists";
  j = nlohmann::json::parse(Cli("--db copy info --json").out);
  EXPECT_EQ(j["meshes"], 18);
  EXPECT_EQ(Cli("--db copy check --deep").rc, 0);
  EXPECT_EQ(Cli("--db db remove m1").rc, 0);
  r = Cli("--db db compact --json");
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_GT(nlohmann::json::parse(r.out)["disk_bytes_after"].get<double>(), 0);
  EXPECT_EQ(Cli("--db db check").rc, 0);
  // export: a heat map at a scale the database lacks names the ones it has.
  r = Cli("--db db export m2 heat.ply --heatmap --scale 0.3");
  EXPECT_EQ(r.rc, 1);
  EXPECT_NE(r.err.find("scales are 0.5, 1"), std::string::npos) << r.err;
  r = Cli("--db db export m2 heat.ply --heatmap --scale 0.5 --json");
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_EQ(nlohmann::json::parse(r.out)["file"], "heat.ply");
  // Without --scale: the one default of export --heatmap, icon and simplify, 0.25 or the
  // database's scale nearest it (0.5 here; export once defaulted to 1 and failed without 1).
  r = Cli("--db db export m2 heat.ply --heatmap --json");
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_EQ(nlohmann::json::parse(r.out)["scale"], 0.5);
}

// Reading commands open beside a writer in another process; writing ones wait for it (--wait)
// and, when they give up, name it.
TEST_F(CliTest, ReadersOpenBesideAWriterAndWritersWaitForIt) {
  ASSERT_OK(WriteMeshFile(dir_.File("a.off"), testing::UnitCube()));
  ASSERT_OK(WriteMeshFile(dir_.File("b.off"), GenerateShape("lamp", 2).value()));
  ASSERT_EQ(Cli("--db db init").rc, 0);
  ASSERT_EQ(Cli("--db db insert a.off").rc, 0);
  const std::string ready = dir_.File("ready");
  const std::string hold = "'" + std::string(SHAPEDB_PROCESS_CHILD_PATH) + "' hold '" + dir_.File("db") + "' '" +
                           ready + "' 3 > /dev/null 2>&1 &";
  ASSERT_EQ(std::system(hold.c_str()), 0);
  for (int i = 0; i < 600 && !std::filesystem::exists(ready); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  ASSERT_TRUE(std::filesystem::exists(ready));
  CliRun r = Cli("--db db list --json");
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_EQ(nlohmann::json::parse(r.out).size(), 1u);
  EXPECT_EQ(Cli("--db db show a").rc, 0);
  EXPECT_EQ(Cli("--db db check").rc, 0);
  r = Cli("--db db --wait 0 insert b.off");
  EXPECT_EQ(r.rc, 1);
  EXPECT_NE(r.err.find("in use by pid"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("process_child hold"), std::string::npos) << r.err;
  r = Cli("--db db --wait 60 insert b.off");
  EXPECT_EQ(r.rc, 0) << r.err;
  r = Cli("--db db list --json");
  EXPECT_EQ(nlohmann::json::parse(r.out).size(), 2u);
  EXPECT_EQ(Cli("--db db --wait -1 list").rc, 2);
}

}  // namespace
}  // namespace shapedb
