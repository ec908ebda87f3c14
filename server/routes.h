// The routes of `shapedb serve`: HTTP/JSON requests mapped onto the public API. Requests and
// responses are plain structs, independent of the HTTP library, so that the tests and the
// fuzzer call the routes directly; http_server.h puts them behind Boost.Beast.
//
// The routes are one table, kRoutes in routes.cc: their methods, paths, parameters (the option
// structs' own fields, shapedb/fields.h) and whether they write. The dispatch's 404 and 405,
// OPTIONS, Admit and GET /api/openapi.json (an OpenAPI 3.0 document) all read it; the README
// lists it, checked by a test.
// Query routes take every QueryOptions field as a parameter of the same name (scales as a
// comma-separated list, booleans as true/false/1/0). Writes need "Authorization: Bearer
// TOKEN" and are refused on a read-only server. Errors are {"error": {"code", "message"}}
// with the fitting HTTP status.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "shapedb/shapedb.h"

namespace shapedb::server {

struct ServerOptions {
  // Address to listen on. Default loopback only: a server reachable from other machines is a
  // choice the user makes by naming an address.
  std::string bind = "127.0.0.1";
  // Port; 0 takes a free ephemeral one (tests). Default 8080.
  int port = 8080;
  // Serve a read-only open of the database (a reader beside another process's writer):
  // every write route answers 403. Default false: the server is the database's writer.
  bool read_only = false;
  // The bearer token writes must present; empty (the default) refuses every write.
  std::string token;
  // Largest request body (an upload) accepted, in bytes; larger ones get 413 before they are
  // read. Default 64 MiB.
  std::uint64_t max_upload_bytes = std::uint64_t{64} << 20;
  // Largest vertex or face count an uploaded mesh may declare; larger ones get 413 before
  // anything is allocated for them. Default 4 million.
  std::uint64_t max_upload_elements = 4'000'000;
  // Threads answering requests (each request runs on one; connections wait on none of them:
  // one event loop reads and writes every connection). Default 8.
  int threads = 8;
  // Connections open at once; one more is answered 503 and closed. Default 512.
  int max_connections = 512;
  // Connections open at once from one client address; one more is answered 503 and closed.
  // Default 128: above what the loopback tests and bench_serve open, well below max_connections.
  int max_connections_per_client = 128;
  // Seconds a client has to send a request's whole header, counted from the connection's open
  // or from the previous response (so also the longest idle keep-alive); then the connection is
  // closed. Default 10.
  double header_timeout_seconds = 10;
  // Seconds a client has to send a request's whole body, whatever its size. Default 120.
  double body_timeout_seconds = 120;
  // Seconds a response may take to be written to a client that reads slowly. Default 120.
  double write_timeout_seconds = 120;
  // Requests one connection may make before the server closes it after the response. Default 100.
  int max_requests_per_connection = 100;
  // One line per request on stderr: client, method, path (no query string, no headers, no
  // body), status, response bytes, milliseconds. Default off (shapedb serve turns it on).
  bool log_requests = false;
  // A read-only server catches up with the writer's commits before a request when this many
  // seconds passed since it last did. Default 1.
  double refresh_seconds = 1.0;
  // Folder of the web page's files, served at / (empty: no page, the API only).
  std::string web_root;
  // Host names requests may name in their Host header besides IP literals and "localhost"
  // (any other is refused, 403: a page on another site cannot reach this server through a
  // name of its own that resolves here, DNS rebinding). Default none.
  std::vector<std::string> allow_hosts;
};

struct Request {
  std::string method;                              // "GET", "POST", "PUT", "DELETE", ...
  std::string path;                                // without the query string, percent-decoded
  std::multimap<std::string, std::string> params;  // query string and url-encoded form fields
  std::map<std::string, std::string> headers;      // names in lower case
  struct Upload {
    std::string filename;
    std::string content;
  };
  std::multimap<std::string, Upload> uploads;  // multipart/form-data fields
  std::string body;
};

struct Response {
  int status = 200;
  std::string content_type = "application/json";
  std::string body;
  std::string download_name;  // set: sent as an attachment with this file name
  std::map<std::string, std::string> headers;  // further response headers (Allow, WWW-Authenticate)
};

class Routes {
 public:
  // db must outlive the routes; it is used from many threads at once (Database is thread-safe).
  Routes(Database* db, ServerOptions options);
  ~Routes();
  Routes(const Routes&) = delete;
  Routes& operator=(const Routes&) = delete;

  // Answers one request; never throws, and leaves the database as it was on any error.
  [[nodiscard]] Response Handle(const Request& request) noexcept;
  // What can be refused from a request's head alone (method, path, headers), before a byte of
  // its body is read: a Host header that names another server (options().allow_hosts), a
  // write without the token, or any write to a read-only server. OK for the rest, which Handle
  // answers once the body is in.
  [[nodiscard]] Status Admit(const Request& head) const;

  [[nodiscard]] const ServerOptions& options() const { return options_; }

 private:
  Response Dispatch(const Request& request);
  // /api/...: picks the route by method and path.
  Response Api(const Request& request, const std::string& rest);
  // The routes, one function each.
  Response StatusRoute();
  Response QueryRoute(const Request& request, bool classify);
  Response ListMeshes(const Request& request);
  Response InsertMesh(const Request& request);
  Response SetMeshClass(MeshId id, const Request& request);
  Response GetClassification();
  Response ImportClassification(const Request& request);
  Response Geometry(MeshId id, const Request& request);
  Response Heatmap(MeshId id, const Request& request);
  Response Thumbnail(MeshId id, const Request& request);
  Response Descriptors(MeshId id);
  Response Distinction(MeshId id);
  // POST /api/distinction: an uploaded mesh's predicted distinction per vertex (the page colours
  // an uploaded query with it).
  Response PredictedDistinction(const Request& request);
  // Files of the web page under options_.web_root.
  Response Static(const Request& request) const;
  Status Authorize(const Request& request) const;
  // Whether a Host header's value names this server: an IP literal, localhost, or allow_hosts.
  bool HostAllowed(const std::string& host) const;
  void MaybeRefresh();
  Result<ImportedMesh> ReadUpload(const Request& request) const;
  // What `write` writes to a file of the server's scratch folder, read back (the API's
  // exports write files); the file is removed.
  Result<std::string> TempBytes(const std::function<Status(const std::string&)>& write, const char* ext);

  Database* db_;
  const ServerOptions options_;
  // The server's own scratch folder (heat maps, downloads) under the temporary directory,
  // flock-ed through scratch_lock_ while the server lives, so that another server's cleanup
  // removes it only once this one is gone.
  std::string temp_dir_;
  int scratch_lock_ = -1;
  std::atomic<std::uint64_t> temp_counter_{0};
  std::mutex refresh_mu_;
  std::chrono::steady_clock::time_point last_refresh_;  // guarded by refresh_mu_
  std::mutex thumbnails_mu_;
  std::map<std::string, std::string> thumbnails_;  // (id, size, insert time) -> PNG; guarded
};

// The HTTP status of an error code (Unauthenticated 401, NotSupported 403, ...): the one map.
[[nodiscard]] int HttpStatusOf(const Status& status);
// The response of every error, from the routes and from the connection layer alike: the JSON
// {"error": {"code", "message"}} with HttpStatusOf (or `http` when not 0), and for
// Unauthenticated the WWW-Authenticate header a client needs.
[[nodiscard]] Response ErrorResponse(const Status& status, int http = 0);

}  // namespace shapedb::server
