// shapedb serve against the library (issue 18): query latency by id in-process
// (Database::QueryById) and through HTTP to a server in the same process (loopback, JSON
// encoded and parsed), interleaved query by query so that both see the same machine; then a
// load of C clients x M queries by id, reporting requests per second, p50/p99 and failures.
//
//   build/bench/bench_serve --db DB [--sample 100] [--clients 8] [--per-client 50] [--read-only]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <string>
#include <thread>
#include <vector>

#include "bench/bench_util.h"
#include "server/http_server.h"
#include "shapedb/shapedb.h"

// After Eigen: httplib includes <resolv.h>, whose _res macro breaks Eigen's headers.
#include <httplib.h>

namespace {

using shapedb::bench::Clock;
using shapedb::bench::Fail;
using shapedb::bench::Quantile;
double Ms(Clock::time_point t) { return 1e3 * shapedb::bench::Since(t); }

}  // namespace

int main(int argc, char** argv) {
  std::string path = ".data/psb.db";
  int sample = 100, clients = 8, per_client = 50;
  bool read_only = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--read-only") read_only = true;
    if (i + 1 >= argc) break;
    if (a == "--db") path = argv[i + 1];
    if (a == "--sample") sample = std::stoi(argv[i + 1]);
    if (a == "--clients") clients = std::stoi(argv[i + 1]);
    if (a == "--per-client") per_client = std::stoi(argv[i + 1]);
  }
  shapedb::Options o;
  o.create_if_missing = false;
  o.read_only = read_only;
  auto db = shapedb::Database::Open(path, o);
  if (!db.ok()) return Fail(db.status());
  std::vector<shapedb::MeshInfo> meshes = (*db)->List().value();
  if (meshes.empty()) return Fail(shapedb::Status::FailedPrecondition("no meshes"));
  shapedb::server::ServerOptions so;
  so.port = 0;
  so.threads = clients;
  shapedb::server::HttpServer server(db->get(), so);
  if (auto s = server.Start(); !s.ok()) return Fail(s);
  httplib::Client client("127.0.0.1", server.port());
  client.set_read_timeout(120, 0);

  // The first query of each path loads the feature index; not timed.
  (void)(*db)->QueryById(meshes[0].id);
  (void)client.Get(("/api/query?id=" + std::to_string(meshes[0].id)).c_str());
  std::vector<double> direct, http;
  const std::size_t step = std::max<std::size_t>(1, meshes.size() / static_cast<std::size_t>(sample));
  for (std::size_t i = 0; i < meshes.size() && direct.size() < static_cast<std::size_t>(sample); i += step) {
    auto t = Clock::now();
    if (!(*db)->QueryById(meshes[i].id).ok()) continue;
    direct.push_back(Ms(t));
    t = Clock::now();
    httplib::Result r = client.Get(("/api/query?id=" + std::to_string(meshes[i].id)).c_str());
    if (!r || r->status != 200) return Fail(shapedb::Status::Internal("HTTP query failed"));
    http.push_back(Ms(t));
  }
  std::printf("%s: %zu meshes, %zu queries by id (top 10), interleaved\n", path.c_str(), meshes.size(), direct.size());
  std::printf("  in-process   p50 %7.1f ms  p90 %7.1f ms  p99 %7.1f ms\n", Quantile(direct, 0.5), Quantile(direct, 0.9),
              Quantile(direct, 0.99));
  std::printf("  HTTP         p50 %7.1f ms  p90 %7.1f ms  p99 %7.1f ms\n", Quantile(http, 0.5), Quantile(http, 0.9),
              Quantile(http, 0.99));

  std::vector<std::vector<double>> lat(static_cast<std::size_t>(clients));
  std::vector<int> failed(static_cast<std::size_t>(clients), 0);
  std::vector<std::thread> threads;
  const auto start = Clock::now();
  for (int c = 0; c < clients; ++c) {
    threads.emplace_back([&, c] {
      httplib::Client cl("127.0.0.1", server.port());
      cl.set_read_timeout(120, 0);
      for (int i = 0; i < per_client; ++i) {
        const shapedb::MeshInfo& m = meshes[static_cast<std::size_t>(c * 7919 + i * 104729) % meshes.size()];
        const auto t = Clock::now();
        httplib::Result r = cl.Get(("/api/query?id=" + std::to_string(m.id)).c_str());
        lat[static_cast<std::size_t>(c)].push_back(Ms(t));
        if (!r || r->status != 200) ++failed[static_cast<std::size_t>(c)];
      }
    });
  }
  for (std::thread& t : threads) t.join();
  const double seconds = shapedb::bench::Since(start);
  std::vector<double> all;
  int failures = 0;
  for (int c = 0; c < clients; ++c) {
    all.insert(all.end(), lat[static_cast<std::size_t>(c)].begin(), lat[static_cast<std::size_t>(c)].end());
    failures += failed[static_cast<std::size_t>(c)];
  }
  std::printf("  load: %d clients x %d queries by id: %.1f requests/s, p50 %.1f ms, p99 %.1f ms, %d failed\n", clients,
              per_client, static_cast<double>(all.size()) / seconds, Quantile(all, 0.5), Quantile(all, 0.99), failures);
  server.Stop();
  return failures == 0 ? 0 : 1;
}
