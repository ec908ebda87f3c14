// The shapedb command line, run as a real process.
#include <sys/wait.h>

#include <chrono>
#include <filesystem>
#include <thread>

#include <nlohmann/json.hpp>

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
  r = Cli("insert m1231.off cone.ply --class thing --db db");  // --db after the subcommand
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
  EXPECT_DOUBLE_EQ(show["area"].get<double>(), 6.0);
  EXPECT_EQ(show["triangles"], 12);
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
  EXPECT_EQ(Cli("").rc, 2);
  EXPECT_EQ(Cli("frobnicate").rc, 2);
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
  for (const auto& c : classes) found_chair |= c["name"] == "chair" && c["parent"] == "furniture" && c["members"] == 2;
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
  CliRun r = Cli("describe chair.off --points 16 --scale 0.5 --scale 2 --json");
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

  ASSERT_EQ(Cli("--db db init --points 16 --scale 1").rc, 0);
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
  EXPECT_EQ(j["bases"].size(), 3u);
  EXPECT_TRUE(j["maintained"].get<bool>()) << "a plain build keeps the mode";
  // An insert into a maintained database is searchable at once: no warning. Into an exact
  // one it waits for the next build, and insert says so.
  ASSERT_OK(WriteMeshFile(dir_.File("extra.off"), GenerateShape("mug", 31).value()));
  r = Cli("--db db insert extra.off --class mug");
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_EQ(r.err.find("warning"), std::string::npos) << r.err;
  EXPECT_EQ(Cli("--db db build --exact --maintained").rc, 2) << "one mode or the other";
  r = Cli("--db db build --exact --json");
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
  ASSERT_EQ(Cli("--db db init --points 16 --scale 0.5 --scale 1").rc, 0);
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
  ASSERT_EQ(Cli("--db db init --points 16 --scale 0.25 --scale 1").rc, 0);
  ASSERT_EQ(Cli("--db db import models/procedural.cla models").rc, 0);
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
  const engine::RgbImage icon = engine::ReadPng(dir_.File("icon.png")).value();
  EXPECT_EQ(icon.width, 64);
  EXPECT_EQ(Cli("--db db icon m1 heat.png --heatmap").rc, 0);
  EXPECT_EQ(Cli("--db db icon m1 whole.png --whole").rc, 0);
  EXPECT_EQ(Cli("--db db icon new.off file.png").rc, 0);
  EXPECT_EQ(engine::ReadPng(dir_.File("heat.png")).value().width, 256);
  EXPECT_EQ(Cli("--db db icon m1 bad.png --size 4").rc, 2);
  EXPECT_EQ(Cli("--db db icon m1 bad.png --scale 0.5").rc, 1);
  // Best-match pages with icons.
  r = Cli("--db db eval --cla models/procedural.cla --method pds --html pages --icons");
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_TRUE(std::filesystem::exists(dir_.File("pages/thumbs/1.png")));
  EXPECT_EQ(engine::ReadPng(dir_.File("pages/thumbs/1.png")).value().width, 128);
}

TEST_F(CliTest, QueryAndClassify) {
  ASSERT_TRUE(WriteProceduralSet(dir_.File("models"), {.seed = 8, .models_per_class = 3}).ok());
  ASSERT_EQ(Cli("--db db init --points 16 --scale 0.5 --scale 1").rc, 0);
  ASSERT_EQ(Cli("--db db import models/procedural.cla models").rc, 0);
  EXPECT_EQ(Cli("--db db query models/db/0/m1/m1.off").rc, 1) << "no build yet";
  ASSERT_EQ(Cli("--db db build").rc, 0);
  CliRun r = Cli("--db db query models/db/0/m1/m1.off --top 3 --json");
  ASSERT_EQ(r.rc, 0) << r.err;
  nlohmann::json j = nlohmann::json::parse(r.out);
  ASSERT_EQ(j["matches"].size(), 3u);
  EXPECT_EQ(j["matches"][0]["name"], "m1");  // a stored mesh's own file finds itself first
  EXPECT_EQ(j["targets"], 24);
  EXPECT_FALSE(j["matches"][0]["pairs"].empty());
  r = Cli("--db db query --id m2 --top 4 --fast --json");
  ASSERT_EQ(r.rc, 0) << r.err;
  j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["targets"], 23);
  for (const auto& m : j["matches"]) EXPECT_NE(m["name"], "m2");
  EXPECT_EQ(Cli("--db db query").rc, 2);
  EXPECT_EQ(Cli("--db db query a.off --id 1").rc, 2);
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
  r = Cli("--db db eval --cla models/procedural.cla --method pds-fast0 --json");
  EXPECT_NE(r.rc, 0);
  EXPECT_NE(r.err.find("pds-fast0"), std::string::npos) << r.err;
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
