#include "server/http_server.h"

// After Eigen (through http_server.h): httplib includes <resolv.h>, whose _res macro breaks
// Eigen's headers.
#include <httplib.h>

#include <algorithm>
#include <charconv>

#include "frontend/json.h"

namespace shapedb::server {
namespace {

Request FromHttp(const httplib::Request& in) {
  Request r;
  r.method = in.method;
  r.path = in.path;
  r.params = std::multimap<std::string, std::string>(in.params.begin(), in.params.end());
  for (const auto& [name, value] : in.headers) {
    std::string lower = name;
    std::transform(lower.begin(), lower.end(), lower.begin(),
                   [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    r.headers.emplace(lower, value);
  }
  // Multipart parts with a file name are uploads; the others are form fields, read like
  // query parameters.
  for (const auto& [name, part] : in.files) {
    if (part.filename.empty()) {
      r.params.emplace(name, part.content);
    } else {
      r.uploads.emplace(name, Request::Upload{part.filename, part.content});
    }
  }
  r.body = in.body;
  return r;
}

void ToHttp(const Response& r, httplib::Response* out) {
  out->status = r.status;
  out->set_content(r.body, r.content_type.c_str());
  if (!r.download_name.empty()) {
    std::string safe = r.download_name;
    for (char& c : safe) {
      if (c == '"' || c == '\\' || static_cast<unsigned char>(c) < 32) c = '_';
    }
    out->set_header("Content-Disposition", "attachment; filename=\"" + safe + "\"");
  }
  out->set_header("X-Content-Type-Options", "nosniff");
}

void JsonError(httplib::Response* out, int http, const Status& status) {
  out->status = http;
  out->set_content(frontend::Dump(frontend::ErrorJson(status), -1), "application/json");
}

}  // namespace

HttpServer::HttpServer(Database* db, ServerOptions options)
    : routes_(db, std::move(options)), http_(std::make_unique<httplib::Server>()) {
  const ServerOptions& o = routes_.options();
  const int threads = std::max(1, o.threads);
  http_->new_task_queue = [threads] { return new httplib::ThreadPool(static_cast<std::size_t>(threads)); };
  http_->set_payload_max_length(static_cast<std::size_t>(o.max_upload_bytes) + (64 << 10));
  http_->set_read_timeout(30, 0);
  http_->set_write_timeout(30, 0);
  const std::uint64_t max_body = o.max_upload_bytes + (64 << 10);  // the multipart framing
  // Refuse an oversized body by its declared length, before a byte of it is read.
  http_->set_pre_routing_handler([max_body](const httplib::Request& req, httplib::Response& res) {
    const std::string length = req.get_header_value("Content-Length");
    if (!length.empty()) {
      std::uint64_t n = 0;
      const auto [end, ec] = std::from_chars(length.data(), length.data() + length.size(), n);
      if (ec != std::errc() || n > max_body) {
        JsonError(&res, 413,
                  Status::InvalidArgument("request body of " + length + " bytes exceeds the server's upload limit"));
        return httplib::Server::HandlerResponse::Handled;
      }
    }
    return httplib::Server::HandlerResponse::Unhandled;
  });
  auto handle = [this](const httplib::Request& req, httplib::Response& res) {
    ToHttp(routes_.Handle(FromHttp(req)), &res);
  };
  http_->Get(".*", handle);
  http_->Post(".*", handle);
  http_->Put(".*", handle);
  http_->Delete(".*", handle);
  // Errors httplib answers itself (413 of a body longer than declared, 400 of a malformed
  // request) get the same JSON shape.
  http_->set_error_handler([](const httplib::Request&, httplib::Response& res) {
    if (!res.body.empty()) return;
    JsonError(&res, res.status,
              res.status == 413
                  ? Status::InvalidArgument("request body exceeds the server's upload limit")
                  : Status::InvalidArgument("malformed request (HTTP " + std::to_string(res.status) + ")"));
  });
  http_->set_exception_handler([](const httplib::Request&, httplib::Response& res, std::exception_ptr) {
    JsonError(&res, 500, Status::Internal("internal error"));
  });
}

HttpServer::~HttpServer() { Stop(); }

Status HttpServer::Bind() {
  const ServerOptions& o = routes_.options();
  if (o.port == 0) {
    port_ = http_->bind_to_any_port(o.bind);
    if (port_ < 0) port_ = 0;
  } else if (http_->bind_to_port(o.bind, o.port)) {
    port_ = o.port;
  }
  if (port_ <= 0) return Status::IOError("cannot listen on " + o.bind + ":" + std::to_string(o.port));
  return Status::OK();
}

Status HttpServer::Run() {
  if (port_ <= 0) SHAPEDB_RETURN_IF_ERROR(Bind());
  if (!http_->listen_after_bind()) return Status::IOError("the server stopped listening");
  return Status::OK();
}

Status HttpServer::Start() {
  if (port_ <= 0) SHAPEDB_RETURN_IF_ERROR(Bind());
  thread_ = std::thread([this] { (void)http_->listen_after_bind(); });
  // Requests made before the listening loop runs wait in the socket's backlog, so nothing
  // needs to wait here.
  return Status::OK();
}

void HttpServer::Stop() {
  if (http_) http_->stop();
  if (thread_.joinable()) thread_.join();
}

}  // namespace shapedb::server
