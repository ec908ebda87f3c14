// `shapedb serve`'s connection layer: the routes (routes.h) behind Boost.Beast on Boost.Asio.
// One event loop reads and writes every connection, so idle, slow or many connections hold no
// request thread; a request, once its header and body are in, runs on a pool of
// ServerOptions::threads. Every connection is bounded: its count (overall and per client), its
// header and body deadlines, its header size, its body size whatever the framing (Content-
// Length, chunked or none), and its keep-alive.
#pragma once

#include <memory>
#include <string>
#include <thread>

#include "server/routes.h"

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
  // Stops accepting, closes every connection and waits for the requests running; idempotent.
  void Stop();

  class Impl;  // the event loop, its connections and the request threads (http_server.cc)

 private:
  Routes routes_;
  std::unique_ptr<Impl> impl_;
  int port_ = 0;
  std::thread thread_;
};

}  // namespace shapedb::server
