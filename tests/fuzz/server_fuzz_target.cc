// ServerRoutes (fuzz_targets.h): the routes of shapedb serve on arbitrary requests.
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <memory>
#include <string>

#include "server/http_request.h"
#include "server/routes.h"
#include "shapedb/shapedb.h"
#include "tests/fuzz/fuzz_targets.h"

namespace shapedb::fuzz {
namespace {

constexpr const char* kToken = "fuzz-token-0123456789";

// A database of 4 procedural meshes in 2 classes, built (maintained), made once per process and removed at
// exit; the routes answer on it.
struct FuzzServer {
  std::string dir;
  std::unique_ptr<Database> db;
  std::unique_ptr<server::Routes> routes;
  FuzzServer() {
    dir = (std::filesystem::temp_directory_path() / ("shapedb-fuzz-server-" + std::to_string(::getpid()))).string();
    std::filesystem::remove_all(dir);
    Options o;
    // One coarse scale: describing an uploaded query (a GEDT grid per scale) is the costly
    // step, and under the sanitizers it decides how many requests a second are fuzzed.
    o.descriptors.emplace();
    o.descriptors->points = 16;
    o.descriptors->scales = {2.0};
    o.descriptors->fsd = false;
    db = Database::Open(dir, o).value();
    const std::vector<std::string> shapes = ProceduralClasses();
    for (int i = 0; i < 4; ++i) {
      const std::string& cls = shapes[static_cast<std::size_t>(i) % 2];
      (void)db->Insert(GenerateShape(cls, static_cast<std::uint64_t>(i)).value(),
                       {.name = "m" + std::to_string(i), .class_name = cls, .create_class = true});
    }
    (void)db->Build();
    server::ServerOptions so;
    so.token = kToken;
    so.max_upload_bytes = 1 << 16;
    so.max_upload_elements = 1 << 12;
    routes = std::make_unique<server::Routes>(db.get(), so);
  }
  ~FuzzServer() {
    routes.reset();
    db.reset();
    std::error_code ec;
    std::filesystem::remove_all(dir, ec);
  }
};

std::string Line(std::string_view* rest) {
  const std::size_t n = rest->find('\n');
  std::string line(rest->substr(0, n));
  rest->remove_prefix(n == std::string_view::npos ? rest->size() : n + 1);
  return line;
}

}  // namespace

void ServerRoutes(const std::uint8_t* data, std::size_t size) {
  static FuzzServer fuzz;  // made on the first call, closed and removed at exit
  if (size == 0) return;
  std::string_view rest(reinterpret_cast<const char*>(data) + 1, size - 1);
  server::Request r;
  r.method = Line(&rest);
  // The target and the body decoded as the connection layer decodes them (server/http_request.h).
  if (!server::ParseTarget(Line(&rest), &r).ok()) return;
  const std::string upload = Line(&rest);
  if (data[0] & 2) {
    // The rest is a multipart body (its first line the boundary's).
    r.headers["content-type"] = "multipart/form-data; boundary=" + upload;
    r.body = std::string(rest);
    if (!server::ParseBody(&r).ok()) return;
  } else if (!upload.empty()) {
    r.uploads.emplace("mesh", server::Request::Upload{upload, std::string(rest)});
  }
  if (data[0] & 1) r.headers["authorization"] = std::string("Bearer ") + kToken;
  if (!fuzz.routes->Admit(r).ok()) return;
  const server::Response response = fuzz.routes->Handle(r);
  if (response.status < 100 || response.status > 599) std::abort();
}

}  // namespace shapedb::fuzz
