// `shapedb serve`: the routes (routes.h) behind cpp-httplib, on a bounded pool of threads.
#pragma once

#include <memory>
#include <string>
#include <thread>

#include "server/routes.h"

namespace httplib {
class Server;
}  // namespace httplib

namespace shapedb::server {

class HttpServer {
 public:
  // db must outlive the server.
  HttpServer(Database* db, ServerOptions options);
  ~HttpServer();  // stops it
  HttpServer(const HttpServer&) = delete;
  HttpServer& operator=(const HttpServer&) = delete;

  // Binds options.bind:options.port (port 0: an ephemeral port); IOError when it cannot.
  [[nodiscard]] Status Bind();
  // The port bound (after Bind).
  [[nodiscard]] int port() const { return port_; }
  // Serves until Stop (from another thread or a signal handler's thread).
  [[nodiscard]] Status Run();
  // Serves on a thread of its own until Stop or destruction (tests).
  [[nodiscard]] Status Start();
  void Stop();

 private:
  Routes routes_;
  std::unique_ptr<httplib::Server> http_;
  int port_ = 0;
  std::thread thread_;
};

}  // namespace shapedb::server
