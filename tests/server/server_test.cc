// shapedb serve: the JSON API through a real HTTP client against a server on an ephemeral
// loopback port, its limits and refusals, a read-only server beside a writer, and a bounded
// load test.
#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <chrono>
#include <set>
#include <thread>

#include <nlohmann/json.hpp>

#include <gtest/gtest.h>

#include "frontend/params.h"
#include "server/http_server.h"
#include "tests/test_util.h"

// After Eigen: httplib includes <resolv.h>, whose _res macro breaks Eigen's headers.
#include <httplib.h>

namespace shapedb {
namespace {

using nlohmann::json;

constexpr const char* kToken = "test-token-123456";

// A built database of 12 procedural meshes in 4 classes, shared by the tests that only read.
class ServerTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new testing::TempDir();
    auto db = Database::Open(dir_->File("db"), testing::FastOptions()).value();
    const std::vector<std::string> shapes = ProceduralClasses();
    for (int i = 0; i < 12; ++i) {
      const std::string& cls = shapes[static_cast<std::size_t>(i) % 4];
      ASSERT_TRUE(db->Insert(GenerateShape(cls, static_cast<std::uint64_t>(i)).value(),
                             {.name = "m" + std::to_string(i), .class_name = cls, .create_class = true})
                      .ok());
    }
    ASSERT_TRUE(db->Build().ok());
    ASSERT_OK(WriteMeshFile(dir_->File("m3.off"), db->GetGeometry(db->FindByName("m3").value()).value()));
  }
  static void TearDownTestSuite() {
    delete dir_;
    dir_ = nullptr;
  }
  // Starts a server over a copy of the shared database (writes change only the copy).
  void StartServer(server::ServerOptions o = {}, bool read_only = false) {
    copy_ = std::make_unique<testing::TempDir>();
    std::filesystem::copy(dir_->File("db"), copy_->File("db"), std::filesystem::copy_options::recursive);
    Options open = testing::FastOptions();
    open.read_only = read_only;
    db_ = Database::Open(copy_->File("db"), open).value();
    o.port = 0;
    o.threads = 4;
    if (o.token.empty() && !read_only) o.token = kToken;
    server_ = std::make_unique<server::HttpServer>(db_.get(), o);
    ASSERT_OK(server_->Start());
    client_ = std::make_unique<httplib::Client>("127.0.0.1", server_->port());
    client_->set_read_timeout(60, 0);
  }
  void TearDown() override {
    client_.reset();
    server_.reset();
    db_.reset();
  }
  static json Json(const httplib::Result& r) {
    EXPECT_TRUE(r) << "no response";
    if (!r) return json();
    return json::parse(r->body, nullptr, /*allow_exceptions=*/false);
  }
  static void ExpectError(const httplib::Result& r, int http, const std::string& code) {
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, http) << r->body;
    const json j = json::parse(r->body, nullptr, false);
    ASSERT_TRUE(j.is_object() && j.contains("error")) << r->body;
    EXPECT_EQ(j["error"]["code"], code) << r->body;
    EXPECT_FALSE(j["error"]["message"].get<std::string>().empty());
  }
  httplib::Headers Auth(const std::string& token = kToken) { return {{"Authorization", "Bearer " + token}}; }
  httplib::Result Upload(const std::string& path, const std::string& filename, const std::string& content,
                         const httplib::Headers& headers = {}, httplib::MultipartFormDataItems extra = {}) {
    extra.push_back({"mesh", content, filename, "application/octet-stream"});
    return client_->Post(path.c_str(), headers, extra);
  }

  static testing::TempDir* dir_;
  std::unique_ptr<testing::TempDir> copy_;
  std::unique_ptr<Database> db_;
  std::unique_ptr<server::HttpServer> server_;
  std::unique_ptr<httplib::Client> client_;
};
testing::TempDir* ServerTest::dir_ = nullptr;

TEST_F(ServerTest, StatusListingAndRecords) {
  StartServer();
  json status = Json(client_->Get("/api/status"));
  EXPECT_EQ(status["meshes"], 12);
  EXPECT_EQ(status["classes"], 4);
  EXPECT_EQ(status["read_only"], false);
  EXPECT_EQ(status["writes"], true);
  EXPECT_EQ(status["distinction"]["maintained"], true);
  EXPECT_EQ(status["descriptors"]["points"], 16);

  json all = Json(client_->Get("/api/meshes"));
  ASSERT_EQ(all.size(), 12u);
  EXPECT_EQ(all[0]["name"], "m0");
  EXPECT_TRUE(all[0].contains("class") && all[0].contains("id"));
  // Paged: 5, then 5 after the last id seen, then the rest.
  json page = Json(client_->Get("/api/meshes?limit=5"));
  ASSERT_EQ(page.size(), 5u);
  json next = Json(client_->Get(("/api/meshes?limit=5&after=" + std::to_string(page[4]["id"].get<int>())).c_str()));
  ASSERT_EQ(next.size(), 5u);
  EXPECT_EQ(next[0]["id"], all[5]["id"]);
  EXPECT_EQ(Json(client_->Get(("/api/meshes?after=" + std::to_string(next[4]["id"].get<int>())).c_str())).size(), 2u);
  // limit is at least 1 (0 would mean nothing or everything: a 400 says which it is not).
  ExpectError(client_->Get("/api/meshes?limit=0"), 400, "InvalidArgument");
  // A class filter takes the class's subtree, as the command line does; an unknown class is
  // NotFound, not an empty list.
  const std::string leaf = all[0]["class"];
  const json of_class = Json(client_->Get(("/api/meshes?class=" + leaf).c_str()));
  EXPECT_EQ(of_class.size(), 3u);
  for (const json& m : of_class) EXPECT_EQ(m["class"], leaf);
  ExpectError(client_->Get("/api/meshes?class=nosuch"), 404, "NotFound");

  const int id = all[3]["id"];
  json by_id = Json(client_->Get(("/api/meshes/" + std::to_string(id)).c_str()));
  json by_name = Json(client_->Get("/api/meshes/m3"));
  EXPECT_EQ(by_id, by_name);
  EXPECT_EQ(by_id["name"], "m3");
  EXPECT_GT(by_id["triangle_count"].get<int>(), 0);
  EXPECT_GT(by_id["stats"]["area"].get<double>(), 0);
  ExpectError(client_->Get("/api/meshes/nosuch"), 404, "NotFound");
  ExpectError(client_->Get("/api/meshes/99999"), 404, "NotFound");
  ExpectError(client_->Get("/api/nosuch"), 404, "NotFound");
  ExpectError(client_->Get("/api/meshes?limit=x"), 400, "InvalidArgument");

  json classes = Json(client_->Get("/api/classes"));
  ASSERT_EQ(classes.size(), 4u);
  EXPECT_EQ(classes[0]["member_count"], 3);

  // Geometry, heat map, thumbnail, descriptors and distinction of a stored mesh.
  httplib::Result off = client_->Get("/api/meshes/m3/geometry");
  ASSERT_TRUE(off);
  EXPECT_EQ(off->status, 200);
  Result<ImportedMesh> parsed = ParseMesh(off->body, "download", MeshFormat::kOff);
  ASSERT_TRUE(parsed.ok()) << parsed.status().ToString();
  EXPECT_EQ(parsed->mesh.F.rows(), by_id["triangle_count"].get<int>());
  EXPECT_NE(off->get_header_value("Content-Disposition").find("m3.off"), std::string::npos);
  ExpectError(client_->Get("/api/meshes/m3/geometry?format=gltf"), 400, "InvalidArgument");
  httplib::Result heat = client_->Get("/api/meshes/m3/heatmap?scale=0.5");
  ASSERT_TRUE(heat);
  EXPECT_EQ(heat->status, 200);
  EXPECT_EQ(heat->body.compare(0, 4, "ply\n"), 0);
  httplib::Result bad_scale = client_->Get("/api/meshes/m3/heatmap?scale=0.3");
  ExpectError(bad_scale, 400, "InvalidArgument");
  EXPECT_NE(bad_scale->body.find("scales are 0.5, 1, 2"), std::string::npos) << bad_scale->body;
  httplib::Result png = client_->Get("/api/meshes/m3/thumbnail?size=64");
  ASSERT_TRUE(png);
  EXPECT_EQ(png->status, 200);
  EXPECT_EQ(png->get_header_value("Content-Type"), "image/png");
  EXPECT_EQ(png->body.compare(1, 3, "PNG"), 0);
  // Icons of the most distinctive region (at the database's scale nearest 0.25), with or
  // without the heat map, and the whole view in heat-map colours.
  for (const char* q : {"?view=icon", "?view=icon&heatmap=1&size=32", "?heatmap=1", "?view=icon&scale=1"}) {
    httplib::Result icon = client_->Get(std::string("/api/meshes/m3/thumbnail") + q);
    ASSERT_TRUE(icon);
    EXPECT_EQ(icon->status, 200) << q << ": " << icon->body;
    EXPECT_EQ(icon->body.compare(1, 3, "PNG"), 0) << q;
    EXPECT_NE(icon->body, png->body) << q;
  }
  ExpectError(client_->Get("/api/meshes/m3/thumbnail?view=side"), 400, "InvalidArgument");
  ExpectError(client_->Get("/api/meshes/m3/thumbnail?view=icon&scale=0.3"), 400, "InvalidArgument");
  json desc = Json(client_->Get("/api/meshes/m3/descriptors"));
  EXPECT_EQ(desc["points"], 16);
  EXPECT_EQ(desc["scales"].size(), 3u);
  json dist = Json(client_->Get("/api/meshes/m3/distinction"));
  EXPECT_EQ(dist["points"].size(), 16u);
  EXPECT_EQ(dist["scales"].size(), 3u);
  EXPECT_FALSE(dist["scales"][0]["selected"].empty());
}

TEST_F(ServerTest, QueriesByIdAndByUpload) {
  StartServer();
  json q = Json(client_->Get("/api/query?id=m3&top=4"));
  ASSERT_EQ(q["matches"].size(), 4u) << q.dump();
  EXPECT_EQ(q["input"]["name"], "m3");
  int rank = 0;
  double score = -1;
  for (const json& m : q["matches"]) {
    EXPECT_NE(m["name"], "m3");
    EXPECT_TRUE(m.contains("cost") && m.contains("matched") && m.contains("class"));
    // Every match carries its rank and the score the results are ordered by; pairs only when
    // asked for.
    EXPECT_EQ(m["rank"], ++rank);
    EXPECT_GE(m["score"].get<double>(), score);
    score = m["score"];
    EXPECT_FALSE(m.contains("pairs"));
  }
  const json with_pairs = Json(client_->Get("/api/query?id=m3&top=2&pairs=1"));
  EXPECT_FALSE(with_pairs["matches"][0]["pairs"].empty()) << with_pairs.dump();
  // Every QueryOptions field is a parameter; bad values are 400 with the parameter named.
  EXPECT_EQ(
      Json(client_->Get("/api/query?id=m3&top=2&k=2&exhaustive=true&fast=1&fast_features=8&scales=0.5,1"))["matches"]
          .size(),
      2u);
  ExpectError(client_->Get("/api/query?id=m3&top=0"), 400, "InvalidArgument");
  // The target filters of QueryOptions.
  const std::string cls = ProceduralClasses()[1];
  for (const auto& m : Json(client_->Get("/api/query?id=m3&top=20&within_class=" + cls))["matches"]) {
    EXPECT_EQ(m["class"], cls);
  }
  // An uploaded mesh's predicted distinction, one score per vertex (the page colours with it).
  const std::string m3 = testing::ReadFile(dir_->File("m3.off"));
  const json predicted = Json(Upload("/api/distinction", "m3.off", m3));
  ASSERT_TRUE(predicted.contains("vertex_scores")) << predicted.dump().substr(0, 300);
  EXPECT_EQ(predicted["vertex_scores"].size(),
            static_cast<std::size_t>(db_->GetGeometry(db_->FindByName("m3").value()).value().V.rows()));
  EXPECT_EQ(predicted["predicted"], true);
  EXPECT_EQ(predicted["scale"], 0.5);  // 0.25 is not a scale here: the nearest
  ExpectError(Upload("/api/distinction?scale=0.3", "m3.off", m3), 400, "InvalidArgument");
  const json within = Json(client_->Get("/api/query?id=m3&top=20&within_ids=1,2"));
  ASSERT_EQ(within["matches"].size(), 2u) << within.dump();
  ExpectError(client_->Get("/api/query?id=m3&within_class=nosuch"), 404, "NotFound");
  ExpectError(client_->Get("/api/query?id=m3&within_ids=1,x"), 400, "InvalidArgument");
  ExpectError(client_->Get("/api/query?id=m3&within_ids=1,99999"), 404, "NotFound");
  // Bounds are the options' own: alpha_rank is at most 1000 (not 1e308, whose costs overflow).
  ExpectError(client_->Get("/api/query?id=m3&alpha_rank=1e308"), 400, "InvalidArgument");
  httplib::Result bad = client_->Get("/api/query?id=m3&top=abc");
  ExpectError(bad, 400, "InvalidArgument");
  EXPECT_NE(bad->body.find("top"), std::string::npos);
  ExpectError(client_->Get("/api/query?id=m3&frobnicate=1"), 400, "InvalidArgument");
  ExpectError(client_->Get("/api/query"), 400, "InvalidArgument");
  ExpectError(client_->Get("/api/query?id=nosuch"), 404, "NotFound");

  // An uploaded copy of a stored mesh finds it first, and its class is predicted.
  const std::string file = testing::ReadFile(dir_->File("m3.off"));
  json up = Json(Upload("/api/query?top=3", "copy.off", file));
  ASSERT_EQ(up["query"]["matches"].size(), 3u) << up.dump();
  EXPECT_EQ(up["query"]["matches"][0]["name"], "m3");
  EXPECT_EQ(up["class"], ProceduralClasses()[3]);
  EXPECT_FALSE(up["classes"].empty());
  EXPECT_EQ(up["input"]["vertices"], ParseMesh(file, "m3.off", MeshFormat::kOff).value().mesh.V.rows());
  // Classifying a stored mesh leaves it out of its own votes, as shapedb classify --id does.
  json c = Json(client_->Get("/api/classify?id=m3"));
  EXPECT_TRUE(c.contains("class")) << c.dump();
  EXPECT_EQ(c["input"]["name"], "m3");
  for (const json& m : c["query"]["matches"]) EXPECT_NE(m["name"], "m3");
  const ClassifyResult direct = db_->ClassifyById(db_->FindByName("m3").value()).value();
  EXPECT_EQ(c["class"], direct.class_name);
  EXPECT_DOUBLE_EQ(c["score"].get<double>(), direct.score);
}

TEST_F(ServerTest, WritesNeedTheTokenAndChangeTheDatabase) {
  StartServer();
  const std::string file = testing::ReadFile(dir_->File("m3.off"));
  // A missing or wrong token: 401 with the challenge a client needs.
  httplib::Result anonymous = Upload("/api/meshes", "new.off", file);
  ExpectError(anonymous, 401, "Unauthenticated");
  EXPECT_EQ(anonymous->get_header_value("WWW-Authenticate"), "Bearer realm=\"shapedb\"");
  ExpectError(Upload("/api/meshes", "new.off", file, Auth("wrong-token-000000")), 401, "Unauthenticated");
  ExpectError(client_->Delete("/api/meshes/m3"), 401, "Unauthenticated");
  EXPECT_EQ(Json(client_->Get("/api/status"))["meshes"], 12);

  // An unknown class is NotFound unless the request creates it explicitly, and nothing is
  // stored.
  ExpectError(Upload("/api/meshes", "new.off", file, Auth(), {{"class", "fresh", "", ""}}), 404, "NotFound");
  EXPECT_EQ(Json(client_->Get("/api/status"))["meshes"], 12);
  httplib::Result added =
      Upload("/api/meshes", "new.off", file, Auth(), {{"class", "fresh", "", ""}, {"create_class", "1", "", ""}});
  ASSERT_TRUE(added);
  ASSERT_EQ(added->status, 201) << added->body;
  json rec = json::parse(added->body);
  EXPECT_EQ(rec["name"], "new");
  EXPECT_EQ(rec["class"], "fresh");
  // Live: the new mesh is a target and can be queried by id at once.
  json q = Json(client_->Get("/api/query?id=new&top=1"));
  ASSERT_EQ(q["matches"].size(), 1u) << q.dump();
  EXPECT_EQ(q["matches"][0]["name"], "m3");
  // A second upload under the same name is refused and changes nothing.
  ExpectError(Upload("/api/meshes", "new.off", file, Auth()), 409, "AlreadyExists");
  // Set the class, remove, and the record is gone.
  httplib::Result unknown =
      client_->Put("/api/meshes/new/class", Auth(), "class=other", "application/x-www-form-urlencoded");
  ExpectError(unknown, 404, "NotFound");
  httplib::Result put = client_->Put("/api/meshes/new/class", Auth(), "class=other&create_class=true",
                                     "application/x-www-form-urlencoded");
  ASSERT_TRUE(put);
  EXPECT_EQ(put->status, 200) << put->body;
  EXPECT_EQ(json::parse(put->body)["class"], "other");
  httplib::Result del = client_->Delete("/api/meshes/new", Auth());
  ASSERT_TRUE(del);
  EXPECT_EQ(del->status, 200) << del->body;
  ExpectError(client_->Get("/api/meshes/new"), 404, "NotFound");
  EXPECT_EQ(Json(client_->Get("/api/status"))["meshes"], 12);
  EXPECT_OK(db_->CheckDeep());
}

TEST_F(ServerTest, ClassificationRoundTripsAndMergesWithTheToken) {
  StartServer();
  httplib::Result got = client_->Get("/api/classification");
  ASSERT_TRUE(got);
  ASSERT_EQ(got->status, 200) << got->body;
  const std::string cla = got->body;
  EXPECT_EQ(cla.rfind("PSB 1\n", 0), 0u) << cla;
  const auto post = [&](const std::string& text, const httplib::Headers& headers,
                        httplib::MultipartFormDataItems extra = {}) {
    extra.push_back({"cla", text, "part.cla", "text/plain"});
    return client_->Post("/api/classification", headers, extra);
  };
  ExpectError(post(cla, {}), 401, "Unauthenticated");
  // One missing model: NotFound, nothing changed; an unknown option: 400.
  ExpectError(post("PSB 1\n1 2\nfresh 0 2\nm3\nnosuch\n", Auth()), 404, "NotFound");
  ExpectError(post(cla, Auth(), {{"bogus", "1", "", ""}}), 400, "InvalidArgument");
  EXPECT_EQ(client_->Get("/api/classification")->body, cla);
  // A part merges: one mesh moves to a new class, the rest keep theirs.
  httplib::Result merged = post("PSB 1\n1 1\nfresh 0 1\nm3\n", Auth());
  ASSERT_TRUE(merged);
  ASSERT_EQ(merged->status, 200) << merged->body;
  json report = json::parse(merged->body);
  EXPECT_EQ(report["reclassified"], 1);
  EXPECT_EQ(report["created_classes"], json::array({"fresh"}));
  EXPECT_EQ(report["classified"], 12);
  EXPECT_EQ(Json(client_->Get("/api/meshes/m3"))["class"], "fresh");
  // The whole classification replaces it again.
  httplib::Result replaced = post(cla, Auth(), {{"replace", "true", "", ""}});
  ASSERT_TRUE(replaced);
  ASSERT_EQ(replaced->status, 200) << replaced->body;
  EXPECT_EQ(client_->Get("/api/classification")->body, cla);
  EXPECT_OK(db_->Check());
}

TEST_F(ServerTest, BadInputIsRefusedAndTheServerKeepsServing) {
  server::ServerOptions o;
  o.max_upload_bytes = 4096;
  o.max_upload_elements = 1000;
  StartServer(o);
  // Too large by its declared length: 413 before the body is read.
  ExpectError(Upload("/api/query", "big.off", std::string(200000, ' ')), 413, "InvalidArgument");
  // Declaring more vertices than the limit: refused before allocating.
  ExpectError(Upload("/api/query", "huge.off", "OFF\n100000000 100000000 0\n"), 400, "InvalidArgument");
  // Malformed: 400 with the reader's message naming the upload and line.
  httplib::Result bad = Upload("/api/query", "bad.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n");
  ExpectError(bad, 400, "InvalidArgument");
  EXPECT_NE(bad->body.find("upload bad.off"), std::string::npos) << bad->body;
  // Formats that could name other files are not taken.
  ExpectError(Upload("/api/query", "scene.gltf", "{}"), 400, "InvalidArgument");
  ExpectError(Upload("/api/query", "noext", "OFF\n"), 400, "InvalidArgument");
  // Content of no format: the message names the formats the server takes, not Assimp's.
  httplib::Result garbage = Upload("/api/query", "junk.ply", "hello");
  ExpectError(garbage, 400, "InvalidArgument");
  EXPECT_EQ(garbage->body.find("glTF"), std::string::npos) << garbage->body;
  ExpectError(client_->Post("/api/query", "", "text/plain"), 400, "InvalidArgument");
  // No file system path reaches outside: no web root here, and traversal is a 404 anyway.
  ExpectError(client_->Get("/../../etc/passwd"), 404, "NotFound");
  ExpectError(client_->Get("/api/meshes/..%2F..%2Fetc"), 404, "NotFound");
  // A route's wrong method is 405 with the methods it has; OPTIONS lists them.
  httplib::Result wrong = client_->Post("/api/status", "", "text/plain");
  ExpectError(wrong, 405, "NotSupported");
  EXPECT_EQ(wrong->get_header_value("Allow"), "GET, HEAD, OPTIONS");
  httplib::Result options = client_->Options("/api/meshes/m3");
  ASSERT_TRUE(options);
  EXPECT_EQ(options->status, 204);
  EXPECT_EQ(options->get_header_value("Allow"), "GET, HEAD, DELETE, OPTIONS");
  ExpectError(client_->Get("/api/nosuch"), 404, "NotFound");
  // Still serving.
  EXPECT_EQ(Json(client_->Get("/api/status"))["meshes"], 12);
}

TEST_F(ServerTest, WithoutATokenOrReadOnlyNothingIsWritten) {
  server::ServerOptions o;
  o.token = "";
  StartServer(o, /*read_only=*/true);
  json status = Json(client_->Get("/api/status"));
  EXPECT_EQ(status["read_only"], true);
  EXPECT_EQ(status["writes"], false);
  const std::string file = testing::ReadFile(dir_->File("m3.off"));
  ExpectError(Upload("/api/meshes", "new.off", file, Auth()), 403, "NotSupported");
  ExpectError(client_->Delete("/api/meshes/m3", Auth()), 403, "NotSupported");
  EXPECT_EQ(Json(client_->Get("/api/query?id=m3&top=2"))["matches"].size(), 2u);
}

TEST_F(ServerTest, AReadOnlyServerFollowsTheWriter) {
  server::ServerOptions o;
  o.refresh_seconds = 0;  // catch up before every request
  StartServer(o, /*read_only=*/true);
  auto writer = Database::Open(copy_->File("db"), testing::FastOptions()).value();
  const std::string file = testing::ReadFile(dir_->File("m3.off"));
  Result<ImportedMesh> mesh = ParseMesh(file, "m3.off", MeshFormat::kOff);
  ASSERT_TRUE(mesh.ok());
  ASSERT_TRUE(writer->Insert(mesh->mesh, {.name = "late", .class_name = ProceduralClasses()[3], .create_class = true}).ok());
  json rec = Json(client_->Get("/api/meshes/late"));
  EXPECT_EQ(rec["name"], "late");
  json q = Json(client_->Get("/api/query?id=late&top=1"));
  ASSERT_EQ(q["matches"].size(), 1u) << q.dump();
  EXPECT_EQ(q["matches"][0]["name"], "m3");
}

// 8 clients query by id while a writer inserts through the API: no request fails.
TEST_F(ServerTest, LoadOfConcurrentQueriesBesideWrites) {
  StartServer();
  const std::string file = testing::ReadFile(dir_->File("m3.off"));
  const int clients = 8, per_client = 40;
  std::vector<std::vector<double>> latencies(clients);
  std::vector<int> failures(clients, 0);
  std::vector<std::thread> threads;
  for (int c = 0; c < clients; ++c) {
    threads.emplace_back([&, c] {
      httplib::Client client("127.0.0.1", server_->port());
      client.set_read_timeout(60, 0);
      for (int i = 0; i < per_client; ++i) {
        const std::string path = "/api/query?top=5&id=m" + std::to_string((c + i) % 12);
        const auto t0 = std::chrono::steady_clock::now();
        httplib::Result r = client.Get(path.c_str());
        latencies[c].push_back(
            std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
        if (!r || r->status != 200) ++failures[c];
      }
    });
  }
  int writes_failed = 0;
  for (int i = 0; i < 4; ++i) {
    httplib::Result r = Upload("/api/meshes", "w" + std::to_string(i) + ".off", file, Auth());
    if (!r || r->status != 201) ++writes_failed;
  }
  for (std::thread& t : threads) t.join();
  std::vector<double> all;
  for (const auto& l : latencies) all.insert(all.end(), l.begin(), l.end());
  std::sort(all.begin(), all.end());
  std::printf("load: %zu queries by id over HTTP, p50 %.1f ms, p99 %.1f ms\n", all.size(), all[all.size() / 2],
              all[all.size() * 99 / 100]);
  int failed = 0;
  for (int f : failures) failed += f;
  EXPECT_EQ(failed, 0);
  EXPECT_EQ(writes_failed, 0);
  EXPECT_EQ(Json(client_->Get("/api/status"))["meshes"], 16);
}

// The published API is the routes the server has, and the README lists each of them.
TEST_F(ServerTest, TheOpenApiDocumentIsTheRoutesTheServerHas) {
  StartServer();
  const json doc = Json(client_->Get("/api/openapi.json"));
  ASSERT_EQ(doc["openapi"], "3.0.3") << doc.dump();
  const std::string readme = testing::ReadFile(std::string(SHAPEDB_SOURCE_DIR) + "/README.md");
  int routes = 0;
  for (const auto& [path, methods] : doc["paths"].items()) {
    std::string concrete = path;
    if (const std::size_t ref = concrete.find("{ref}"); ref != std::string::npos) concrete.replace(ref, 5, "m3");
    for (const auto& [method, op] : methods.items()) {
      ++routes;
      std::string upper = method;
      for (char& c : upper) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
      EXPECT_NE(readme.find(upper + " " + path), std::string::npos) << "the README does not list " << upper << " " << path;
      // Without a token and a body: never "no such route" (404 "no route") or 405.
      ASSERT_TRUE(upper == "GET" || upper == "POST" || upper == "PUT" || upper == "DELETE") << upper;
      httplib::Result r = upper == "GET"    ? client_->Get(concrete)
                          : upper == "POST" ? client_->Post(concrete, "", "text/plain")
                          : upper == "PUT"  ? client_->Put(concrete, "", "text/plain")
                                            : client_->Delete(concrete);
      ASSERT_TRUE(r) << upper << " " << concrete;
      EXPECT_NE(r->status, 405) << upper << " " << concrete << ": " << r->body;
      EXPECT_EQ(r->body.find("no route"), std::string::npos) << upper << " " << concrete << ": " << r->body;
      if (op.contains("security")) EXPECT_EQ(r->status, 401) << upper << " " << concrete;
    }
  }
  EXPECT_EQ(routes, 21);
  // A query's parameters are QueryOptions' own (fields.h) and the stored mesh's id.
  std::set<std::string> names;
  for (const json& p : doc["paths"]["/api/query"]["get"]["parameters"]) names.insert(p["name"].get<std::string>());
  for (const std::string& name : frontend::ParamNames<QueryOptions>()) EXPECT_EQ(names.count(name), 1u) << name;
  EXPECT_EQ(names.count("id"), 1u);
  ExpectError(client_->Get("/api/meshes/m3/nosuch"), 404, "NotFound");
}

// A server that died (SIGKILL) left its scratch folder behind; the next server removes the
// folders whose lock no live server holds, never a live one's.
TEST(ServerScratchTest, AStartingServerRemovesTheFoldersOfDeadServersOnly) {
  testing::TempDir dir;
  auto db = Database::Open(dir.File("db"), testing::FastOptions()).value();
  const std::filesystem::path tmp = std::filesystem::temp_directory_path();
  const std::string pid = std::to_string(::getpid());
  const std::filesystem::path dead = tmp / ("shapedb-serve-testdead" + pid);
  const std::filesystem::path live = tmp / ("shapedb-serve-testlive" + pid);
  for (const auto& d : {dead, live}) {
    std::filesystem::create_directories(d);
    testing::WriteFile((d / ".lock").string(), "");
    testing::WriteFile((d / "t0.ply").string(), "left behind");
  }
  const int held = ::open((live / ".lock").c_str(), O_RDWR);
  ASSERT_GE(held, 0);
  ASSERT_EQ(::flock(held, LOCK_EX | LOCK_NB), 0);
  {
    server::Routes routes(db.get(), {});
    EXPECT_FALSE(std::filesystem::exists(dead));
    EXPECT_TRUE(std::filesystem::exists(live / "t0.ply"));
  }
  ::close(held);
  std::filesystem::remove_all(live);
}

}  // namespace
}  // namespace shapedb
