#include "server/http_server.h"

#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <chrono>
#include <cstdio>
#include <map>
#include <mutex>
#include <optional>

#include "frontend/json.h"
#include "server/http_request.h"

namespace shapedb::server {
namespace {

namespace beast = boost::beast;
namespace http = beast::http;
namespace net = boost::asio;
using tcp = net::ip::tcp;

// A request's header (request line and fields) may not exceed this; 431 past it.
constexpr std::uint32_t kMaxHeaderBytes = 16 << 10;
// What a multipart body may add to the largest upload (its boundaries and part headers).
constexpr std::uint64_t kMultipartFraming = 64 << 10;
// After a refusal whose body was not read, the server reads and drops at most this much of it,
// for at most a second, before closing, so that the client reads the refusal instead of a reset.
constexpr std::size_t kMaxDrainBytes = 1 << 20;

std::chrono::steady_clock::duration Seconds(double s) {
  return std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(s));
}

std::string Lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

}  // namespace

class HttpServer::Impl {
 public:
  Impl(Routes* routes, const ServerOptions& options)
      : routes_(routes),
        options_(options),
        max_body_(options.max_upload_bytes + kMultipartFraming),
        acceptor_(io_),
        workers_(static_cast<std::size_t>(std::max(1, options.threads))) {}

  ~Impl() { Stop(); }

  Status Bind(int* port) {
    beast::error_code ec;
    const net::ip::address address = net::ip::make_address(options_.bind, ec);
    if (ec) return Status::InvalidArgument("cannot listen on '" + options_.bind + "': not an IP address");
    const tcp::endpoint endpoint(address, static_cast<unsigned short>(options_.port));
    const Status cannot = Status::IOError("cannot listen on " + options_.bind + ":" + std::to_string(options_.port));
    acceptor_.open(endpoint.protocol(), ec);
    if (ec) return cannot;
    acceptor_.set_option(net::socket_base::reuse_address(true), ec);
    acceptor_.bind(endpoint, ec);
    if (ec) return cannot;
    acceptor_.listen(net::socket_base::max_listen_connections, ec);
    if (ec) return cannot;
    *port = acceptor_.local_endpoint().port();
    Accept();
    return Status::OK();
  }

  // Runs the event loop on this thread until Stop.
  void Run() { io_.run(); }

  void Stop() {
    if (stopped_.exchange(true)) return;
    io_.stop();     // the loop ends; every connection's pending operation is dropped with it
    workers_.stop();
    workers_.join();  // requests already running finish; their answers go nowhere
  }

  const ServerOptions& options() const { return options_; }
  Routes& routes() { return *routes_; }
  net::thread_pool& workers() { return workers_; }
  std::uint64_t max_body() const { return max_body_; }

  // Connection accounting: a session takes a slot when it opens and gives it back on close.
  bool TakeSlot(const std::string& client) {
    std::lock_guard<std::mutex> lock(mu_);
    int& mine = per_client_[client];
    if (open_ >= options_.max_connections || mine >= options_.max_connections_per_client) {
      if (mine == 0) per_client_.erase(client);
      return false;
    }
    ++open_;
    ++mine;
    return true;
  }
  void GiveSlot(const std::string& client) {
    std::lock_guard<std::mutex> lock(mu_);
    --open_;
    if (--per_client_[client] <= 0) per_client_.erase(client);
  }

 private:
  void Accept();

  Routes* routes_;
  const ServerOptions& options_;
  const std::uint64_t max_body_;
  std::mutex mu_;
  int open_ = 0;                          // guarded by mu_
  std::map<std::string, int> per_client_;  // guarded by mu_
  std::atomic<bool> stopped_{false};
  // Declared last: destroyed first, while what their pending handlers touch is alive. The
  // workers go before the loop whose sockets their queued requests hold.
  net::io_context io_{1};
  tcp::acceptor acceptor_;
  net::thread_pool workers_;
};

namespace {

// One connection: reads a request's header, refuses what the head alone decides, reads the
// body within the limits, hands the request to a worker, writes the answer, and reads the next
// (keep-alive) until the client closes, a deadline passes or the request count is reached.
class Session : public std::enable_shared_from_this<Session> {
 public:
  Session(tcp::socket socket, HttpServer::Impl* server, std::string client)
      : stream_(std::move(socket)), server_(server), client_(std::move(client)) {}
  ~Session() { server_->GiveSlot(client_); }

  void Start() { ReadHeader(); }

 private:
  const ServerOptions& options() const { return server_->options(); }

  void ReadHeader() {
    // What the log line and the answer read is the next request's, even one refused before
    // its head is whole.
    head_ = false;
    method_.clear();
    path_.clear();
    started_ = std::chrono::steady_clock::now();
    parser_.emplace();
    parser_->header_limit(kMaxHeaderBytes);
    parser_->body_limit(server_->max_body());
    stream_.expires_after(Seconds(options().header_timeout_seconds));
    http::async_read_header(stream_, buffer_, *parser_,
                            [self = shared_from_this()](beast::error_code ec, std::size_t) { self->OnHeader(ec); });
  }

  void OnHeader(beast::error_code ec) {
    if (ec) return ReadFailed(ec);
    started_ = std::chrono::steady_clock::now();
    const auto& req = parser_->get();
    method_ = std::string(req.method_string());
    version_ = req.version();
    head_ = req.method() == http::verb::head;
    head_request_ = Request{};
    head_request_.method = method_;
    for (const auto& field : req) {
      head_request_.headers.emplace(Lower(std::string(field.name_string())), std::string(field.value()));
    }
    // The path decides the log line and the early refusals; a bad one is refused at once.
    if (const Status s = ParseTarget(req.target(), &head_request_); !s.ok()) {
      path_ = "-";
      return Send(ErrorResponse(s, 400), true);
    }
    path_ = head_request_.path;
    if (const auto length = parser_->content_length(); length && *length > server_->max_body()) {
      return Send(ErrorResponse(Status::InvalidArgument("request body of " + std::to_string(*length) +
                                                        " bytes exceeds the server's upload limit"),
                                413),
                  true);
    }
    if (const Status admitted = server_->routes().Admit(head_request_); !admitted.ok()) {
      return Send(ErrorResponse(admitted), true);
    }
    if (parser_->is_done()) return Dispatch();
    if (beast::iequals(req[http::field::expect], "100-continue")) {
      auto go_on = std::make_shared<http::response<http::empty_body>>(http::status::continue_, req.version());
      stream_.expires_after(Seconds(options().write_timeout_seconds));
      http::async_write(stream_, *go_on, [self = shared_from_this(), go_on](beast::error_code e, std::size_t) {
        if (e) return self->Close();
        self->ReadBody();
      });
      return;
    }
    ReadBody();
  }

  void ReadBody() {
    stream_.expires_after(Seconds(options().body_timeout_seconds));
    http::async_read(stream_, buffer_, *parser_,
                     [self = shared_from_this()](beast::error_code ec, std::size_t) { self->OnBody(ec); });
  }

  void OnBody(beast::error_code ec) {
    if (ec) return ReadFailed(ec);
    Dispatch();
  }

  void ReadFailed(beast::error_code ec) {
    if (ec == http::error::body_limit) {
      return Send(ErrorResponse(Status::InvalidArgument("request body exceeds the server's upload limit"), 413), true);
    }
    if (ec == http::error::header_limit) {
      return Send(ErrorResponse(Status::InvalidArgument("request header exceeds " + std::to_string(kMaxHeaderBytes) +
                                                        " bytes"),
                                431),
                  true);
    }
    // The client closed, reset or ran out of time (the stream is closed then): nothing to say.
    if (ec == http::error::end_of_stream || ec == beast::error::timeout || ec == net::error::eof ||
        ec == net::error::connection_reset || ec == net::error::operation_aborted || ec == http::error::partial_message) {
      return Close();
    }
    if (path_.empty()) path_ = "-";
    Send(ErrorResponse(Status::InvalidArgument("malformed request: " + ec.message()), 400), true);
  }

  // The request is whole: a worker answers it, and the loop writes the answer.
  void Dispatch() {
    auto req = parser_->release();
    Request request = std::move(head_request_);
    request.body = std::move(req.body());
    if (const Status s = ParseBody(&request); !s.ok()) return Send(ErrorResponse(s, 400), true);
    const bool close = !req.keep_alive() || ++served_ >= options().max_requests_per_connection;
    stream_.expires_never();  // a long query is the server's time, not the client's
    net::post(server_->workers(), [self = shared_from_this(), request = std::move(request), close]() {
      Response answer = self->server_->routes().Handle(request);
      net::post(self->stream_.get_executor(), [self, answer = std::move(answer), close]() mutable {
        self->Send(std::move(answer), close);
      });
    });
  }

  // Writes `r`; then reads the next request, or closes (after draining an unread body) when
  // `close`.
  void Send(Response r, bool close) {
    const bool body_unread = parser_ && !parser_->is_done();
    auto res = std::make_shared<http::response<http::string_body>>(static_cast<http::status>(r.status), version_);
    res->set(http::field::server, "shapedb");
    if (!r.content_type.empty()) res->set(http::field::content_type, r.content_type);
    res->set("X-Content-Type-Options", "nosniff");
    if (!r.download_name.empty()) {
      std::string safe = r.download_name;
      for (char& c : safe) {
        if (c == '"' || c == '\\' || static_cast<unsigned char>(c) < 32 || static_cast<unsigned char>(c) == 127) c = '_';
      }
      res->set(http::field::content_disposition, "attachment; filename=\"" + safe + "\"");
    }
    for (const auto& [name, value] : r.headers) res->set(name, value);
    const std::size_t bytes = r.body.size();
    res->body() = std::move(r.body);
    res->keep_alive(!close);
    res->prepare_payload();
    if (head_) res->body().clear();  // HEAD: the length a GET would send, without the body
    Log(r.status, bytes);
    stream_.expires_after(Seconds(options().write_timeout_seconds));
    http::async_write(stream_, *res, [self = shared_from_this(), res, close, body_unread](beast::error_code ec, std::size_t) {
      if (ec) return self->Close();
      if (!close) return self->ReadHeader();
      if (body_unread) return self->Drain();
      self->Close();
    });
  }

  void Log(int status, std::size_t bytes) const {
    if (!options().log_requests) return;
    const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - started_).count();
    std::fprintf(stderr, "%s %s %s %d %zu %.1f ms\n", client_.c_str(), method_.empty() ? "-" : method_.c_str(),
                 path_.empty() ? "-" : path_.c_str(), status, bytes, ms);
  }

  // A refusal was sent before the body was read: stop sending, read and drop what the client
  // is still sending (bounded), then close.
  void Drain() {
    beast::error_code ec;
    stream_.socket().shutdown(tcp::socket::shutdown_send, ec);
    stream_.expires_after(std::chrono::seconds(1));
    drain_.resize(16 << 10);
    stream_.async_read_some(net::buffer(drain_), [self = shared_from_this()](beast::error_code e, std::size_t n) {
      self->drained_ += n;
      if (e || self->drained_ >= kMaxDrainBytes) return self->Close();
      self->Drain();
    });
  }

  void Close() {
    beast::error_code ec;
    stream_.socket().shutdown(tcp::socket::shutdown_both, ec);
    stream_.close();
  }

  beast::tcp_stream stream_;
  HttpServer::Impl* server_;
  const std::string client_;
  beast::flat_buffer buffer_;
  std::optional<http::request_parser<http::string_body>> parser_;
  Request head_request_;  // the current request's method, path, query and headers
  std::string method_, path_;
  bool head_ = false;
  unsigned version_ = 11;
  int served_ = 0;
  std::vector<char> drain_;
  std::size_t drained_ = 0;
  std::chrono::steady_clock::time_point started_ = std::chrono::steady_clock::now();
};

// Answers a connection over the limits with 503 at once (without reading its request) and
// closes it.
void Refuse(tcp::socket socket) {
  auto s = std::make_shared<tcp::socket>(std::move(socket));
  auto text = std::make_shared<std::string>();
  const std::string body =
      frontend::Dump(frontend::ErrorJson(Status::Cancelled("too many connections: try again later")), -1);
  *text = "HTTP/1.1 503 Service Unavailable\r\nContent-Type: application/json\r\nRetry-After: 1\r\n"
          "Connection: close\r\nContent-Length: " + std::to_string(body.size()) + "\r\n\r\n" + body;
  net::async_write(*s, net::buffer(*text), [s, text](beast::error_code, std::size_t) {
    beast::error_code ec;
    s->shutdown(tcp::socket::shutdown_both, ec);
    s->close(ec);
  });
}

}  // namespace

void HttpServer::Impl::Accept() {
  acceptor_.async_accept([this](beast::error_code ec, tcp::socket socket) {
    if (ec == net::error::operation_aborted || !acceptor_.is_open()) return;
    if (!ec) {
      beast::error_code e;
      const tcp::endpoint peer = socket.remote_endpoint(e);
      if (!e) {
        const std::string client = peer.address().to_string();
        if (TakeSlot(client)) {
          std::make_shared<Session>(std::move(socket), this, client)->Start();
        } else {
          Refuse(std::move(socket));
        }
      }
      return Accept();
    }
    // Out of descriptors or another passing failure: try again shortly instead of spinning.
    auto timer = std::make_shared<net::steady_timer>(io_, std::chrono::milliseconds(50));
    timer->async_wait([this, timer](beast::error_code) { Accept(); });
  });
}

HttpServer::HttpServer(Database* db, ServerOptions options)
    : routes_(db, std::move(options)), impl_(std::make_unique<Impl>(&routes_, routes_.options())) {}

HttpServer::~HttpServer() { Stop(); }

Status HttpServer::Bind() {
  if (port_ > 0) return Status::OK();
  return impl_->Bind(&port_);
}

Status HttpServer::Run() {
  SHAPEDB_RETURN_IF_ERROR(Bind());
  impl_->Run();
  return Status::OK();
}

Status HttpServer::Start() {
  SHAPEDB_RETURN_IF_ERROR(Bind());
  thread_ = std::thread([this] { impl_->Run(); });
  return Status::OK();
}

void HttpServer::Stop() {
  if (impl_) impl_->Stop();
  if (thread_.joinable()) thread_.join();
}

}  // namespace shapedb::server
