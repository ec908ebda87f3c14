// shapedb serve's connection layer (server/http_server.h) against what hostile or careless
// clients do, over raw sockets on an ephemeral loopback port: bodies past the limit whatever
// their framing, idle, slow and too many connections, Range, empty PUTs, control bytes in the
// path, pipelining, Host, keep-alive bounds and Expect: 100-continue. Every wait is bounded by
// a socket timeout; none is a speed assertion.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "server/http_server.h"
#include "tests/test_util.h"

namespace shapedb {
namespace {

constexpr const char* kToken = "test-token-123456";

// A connected loopback socket, closed on destruction.
class Socket {
 public:
  explicit Socket(int port) : fd_(::socket(AF_INET, SOCK_STREAM, 0)) {
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(static_cast<std::uint16_t>(port));
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    connected_ = fd_ >= 0 && ::connect(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0;
  }
  ~Socket() {
    if (fd_ >= 0) ::close(fd_);
  }
  Socket(const Socket&) = delete;
  Socket& operator=(const Socket&) = delete;

  bool connected() const { return connected_; }
  // Sends all of `bytes`; false when the server closed or reset the connection.
  bool Send(const std::string& bytes) {
    std::size_t sent = 0;
    while (sent < bytes.size()) {
      const ssize_t n = ::send(fd_, bytes.data() + sent, bytes.size() - sent, MSG_NOSIGNAL);
      if (n <= 0) return false;
      sent += static_cast<std::size_t>(n);
    }
    return true;
  }
  // Whether bytes (or the close) are ready to read within `ms`.
  bool Readable(int ms) {
    pollfd p{fd_, POLLIN, 0};
    return ::poll(&p, 1, ms) == 1;
  }
  // Reads until `done(text)` holds, the server closes, or `seconds` pass; returns what came.
  std::string Read(double seconds, const std::function<bool(const std::string&)>& done) {
    std::string text;
    const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
    while (!done(text)) {
      const auto left =
          std::chrono::duration_cast<std::chrono::milliseconds>(until - std::chrono::steady_clock::now()).count();
      if (left <= 0 || !Readable(static_cast<int>(left))) break;
      char buf[65536];
      const ssize_t n = ::recv(fd_, buf, sizeof buf, 0);
      if (n <= 0) {
        closed_ = true;
        break;
      }
      text.append(buf, static_cast<std::size_t>(n));
    }
    return text;
  }
  // One whole response (its header and the Content-Length of body after it).
  std::string ReadResponse(double seconds = 10) { return Read(seconds, WholeResponses(1)); }
  // Reads until the server closes the connection (true) or `seconds` pass (false).
  bool ClosedWithin(double seconds) {
    (void)Read(seconds, [](const std::string&) { return false; });
    return closed_;
  }

  // A predicate: `count` whole responses have arrived.
  static std::function<bool(const std::string&)> WholeResponses(int count) {
    return [count](const std::string& text) {
      std::size_t at = 0;
      for (int i = 0; i < count; ++i) {
        const std::size_t end = text.find("\r\n\r\n", at);
        if (end == std::string::npos) return false;
        std::size_t length = 0;
        const std::size_t cl = Lower(text.substr(at, end - at)).find("content-length:");
        if (cl != std::string::npos) length = std::stoul(text.substr(at + cl + 15));
        if (text.size() < end + 4 + length) return false;
        at = end + 4 + length;
      }
      return true;
    };
  }
  static std::string Lower(std::string s) {
    for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    return s;
  }

 private:
  int fd_;
  bool connected_ = false;
  bool closed_ = false;
};

int StatusOf(const std::string& response) {
  if (response.rfind("HTTP/1.", 0) != 0 || response.size() < 12) return 0;
  return std::stoi(response.substr(9, 3));
}

class HttpServerTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new testing::TempDir();
    auto db = Database::Open(dir_->File("db"), testing::FastOptions()).value();
    const std::vector<std::string> shapes = ProceduralClasses();
    for (int i = 0; i < 4; ++i) {
      const std::string& cls = shapes[static_cast<std::size_t>(i) % 2];
      ASSERT_OK(db->Insert(GenerateShape(cls, static_cast<std::uint64_t>(i)).value(),
                           {.name = "m" + std::to_string(i), .class_name = cls, .create_class = true})
                    .status());
    }
  }
  static void TearDownTestSuite() {
    delete dir_;
    dir_ = nullptr;
  }
  void StartServer(server::ServerOptions o = {}) {
    copy_ = std::make_unique<testing::TempDir>();
    std::filesystem::copy(dir_->File("db"), copy_->File("db"), std::filesystem::copy_options::recursive);
    db_ = Database::Open(copy_->File("db"), testing::FastOptions()).value();
    o.port = 0;
    o.threads = 2;
    o.token = kToken;
    if (o.max_upload_bytes == server::ServerOptions{}.max_upload_bytes) o.max_upload_bytes = 4096;
    server_ = std::make_unique<server::HttpServer>(db_.get(), o);
    ASSERT_OK(server_->Start());
  }
  void TearDown() override {
    server_.reset();
    db_.reset();
  }
  // A plain GET of `path` on a new connection.
  std::string Get(const std::string& path, const std::string& extra_headers = "") {
    Socket s(server_->port());
    EXPECT_TRUE(s.connected());
    EXPECT_TRUE(s.Send("GET " + path + " HTTP/1.1\r\nHost: 127.0.0.1\r\n" + extra_headers + "Connection: close\r\n\r\n"));
    return s.ReadResponse();
  }

  static testing::TempDir* dir_;
  std::unique_ptr<testing::TempDir> copy_;
  std::unique_ptr<Database> db_;
  std::unique_ptr<server::HttpServer> server_;
};
testing::TempDir* HttpServerTest::dir_ = nullptr;

// D1: a chunked body stops at the limit with 413 long before the client has sent it all, on a
// read route and, without the token, on a write route before any of it is read.
TEST_F(HttpServerTest, AChunkedBodyPastTheLimitIsRefusedBeforeItIsWhole) {
  StartServer();
  for (const std::string route : {"/api/query", "/api/meshes"}) {
    Socket s(server_->port());
    ASSERT_TRUE(s.connected());
    ASSERT_TRUE(s.Send("POST " + route + " HTTP/1.1\r\nHost: 127.0.0.1\r\nTransfer-Encoding: chunked\r\n"
                       "Content-Type: multipart/form-data; boundary=b\r\n\r\n"));
    const std::string chunk(16 << 10, 'x');
    char size[32];
    std::snprintf(size, sizeof size, "%zx\r\n", chunk.size());
    std::size_t sent = 0;
    const std::size_t whole = std::size_t{48} << 20;  // the attack of the report: 48 MiB
    while (sent < whole && !s.Readable(0)) {
      if (!s.Send(size + chunk + "\r\n")) break;
      sent += chunk.size();
    }
    const std::string response = s.ReadResponse();
    EXPECT_EQ(StatusOf(response), route == "/api/query" ? 413 : 401) << route << ": " << response.substr(0, 300);
    EXPECT_LT(sent, whole) << route << ": the whole body went out before any answer";
    EXPECT_TRUE(s.ClosedWithin(5)) << route;
  }
}

// D1: a POST with neither Content-Length nor chunked framing has no body (HTTP/1.1): it is
// answered as such, and what follows is a malformed next request that closes the connection.
TEST_F(HttpServerTest, ABodyWithoutFramingIsNotRead) {
  StartServer();
  Socket s(server_->port());
  ASSERT_TRUE(s.connected());
  ASSERT_TRUE(s.Send("POST /api/query HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n"));
  (void)s.Send(std::string(1 << 20, 'y'));
  const std::string text = s.Read(10, Socket::WholeResponses(2));
  EXPECT_EQ(StatusOf(text), 400) << text.substr(0, 300);
  const std::size_t second = text.find("HTTP/1.1 ", 10);
  ASSERT_NE(second, std::string::npos) << text.substr(0, 600);
  const int next = StatusOf(text.substr(second));
  EXPECT_TRUE(next == 400 || next == 431) << text.substr(second, 300);
  EXPECT_TRUE(s.ClosedWithin(5));
}

// D2: idle connections hold no request thread; past the per-client limit a connection gets 503.
TEST_F(HttpServerTest, IdleConnectionsStarveNoOneAndEachClientIsBounded) {
  server::ServerOptions o;
  o.max_connections_per_client = 40;
  StartServer(o);
  std::vector<std::unique_ptr<Socket>> idle;
  for (int i = 0; i < 39; ++i) {
    idle.push_back(std::make_unique<Socket>(server_->port()));
    ASSERT_TRUE(idle.back()->connected());
  }
  // 2 request threads, 39 idle connections: a request is still answered at once.
  std::string response = Get("/api/status");
  EXPECT_EQ(StatusOf(response), 200) << response.substr(0, 300);
  // The 40th connection is open (idle), so the 41st is over this client's limit.
  idle.push_back(std::make_unique<Socket>(server_->port()));
  std::this_thread::sleep_for(std::chrono::milliseconds(200));  // the server accepts the 40th first
  response = Get("/api/status");
  EXPECT_EQ(StatusOf(response), 503) << response.substr(0, 300);
  idle.clear();
  // Freed slots are taken again.
  std::string again;
  for (int i = 0; i < 50 && StatusOf(again) != 200; ++i) {
    again = Get("/api/status");
    if (StatusOf(again) != 200) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  EXPECT_EQ(StatusOf(again), 200) << again.substr(0, 300);
}

// D2: a client that sends its header slowly is cut off at the header deadline, however it
// spaces its bytes, and others are served meanwhile.
TEST_F(HttpServerTest, ASlowHeaderIsCutOffAtTheDeadline) {
  server::ServerOptions o;
  o.header_timeout_seconds = 0.5;
  StartServer(o);
  Socket slow(server_->port());
  ASSERT_TRUE(slow.connected());
  const std::string header = "GET /api/status HTTP/1.1\r\nHost: 127.0.0.1\r\n";
  bool cut = false;
  for (std::size_t i = 0; i < header.size() && !cut; ++i) {
    if (!slow.Send(header.substr(i, 1))) cut = true;
    EXPECT_EQ(StatusOf(Get("/api/status")), 200);
    if (slow.ClosedWithin(0.1)) cut = true;
  }
  EXPECT_TRUE(cut || slow.ClosedWithin(2)) << "a header sent a byte at a time was never cut off";
  // An idle keep-alive connection is closed at the same deadline.
  Socket kept(server_->port());
  ASSERT_TRUE(kept.Send("GET /api/status HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n"));
  EXPECT_EQ(StatusOf(kept.ReadResponse()), 200);
  EXPECT_TRUE(kept.ClosedWithin(5));
}

// D3, D4 and the lesser defects of the report.
TEST_F(HttpServerTest, RangeEmptyPutControlBytesPipeliningHostAndKeepAlive) {
  server::ServerOptions o;
  o.allow_hosts = {"shapes.example"};
  o.max_requests_per_connection = 3;
  StartServer(o);
  // Range is not served: 2,700 ranges get the resource once, whole.
  std::string ranges = "Range: bytes=0-";
  for (int i = 0; i < 2700; ++i) ranges += ",0-";
  std::string whole = Get("/api/meshes/m1/geometry");
  std::string ranged = Get("/api/meshes/m1/geometry", ranges + "\r\n");
  EXPECT_EQ(StatusOf(ranged), 200) << ranged.substr(0, 300);
  EXPECT_EQ(ranged.size(), whole.size());
  EXPECT_EQ(ranged.find("multipart/byteranges"), std::string::npos);

  // A PUT without a body (no Content-Length) is answered at once.
  Socket put(server_->port());
  ASSERT_TRUE(put.Send("PUT /api/meshes/m1/class?class=" + ProceduralClasses()[1] +
                       " HTTP/1.1\r\nHost: 127.0.0.1\r\nAuthorization: Bearer " + kToken + "\r\n\r\n"));
  const std::string put_response = put.ReadResponse(10);
  EXPECT_EQ(StatusOf(put_response), 200) << put_response.substr(0, 400);
  EXPECT_EQ(db_->Get(db_->FindByName("m1").value()).value().class_name, ProceduralClasses()[1]);

  // NUL or another control byte in the path: 400, not a truncated name.
  EXPECT_EQ(StatusOf(Get("/app.js%00.html")), 400);
  EXPECT_EQ(StatusOf(Get("/api/meshes/m1%0a")), 400);
  EXPECT_EQ(StatusOf(Get("/api/meshes/%zz")), 400);

  // Pipelined requests are each answered, in order; the connection's third request is its last.
  Socket pipe(server_->port());
  const std::string one = "GET /api/status HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n";
  ASSERT_TRUE(pipe.Send(one + "GET /api/classes HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n" + one));
  const std::string three = pipe.Read(10, Socket::WholeResponses(3));
  std::size_t count = 0;
  for (std::size_t at = three.find("HTTP/1.1 200"); at != std::string::npos; at = three.find("HTTP/1.1 200", at + 1)) {
    ++count;
  }
  EXPECT_EQ(count, 3u) << three.substr(0, 400);
  EXPECT_NE(Socket::Lower(three.substr(three.rfind("HTTP/1.1 200"))).find("connection: close"), std::string::npos);
  EXPECT_TRUE(pipe.ClosedWithin(5));

  // Host: IP literals, localhost and the allowed names; any other name is refused.
  EXPECT_EQ(StatusOf(Get("/api/status", "")), 200);
  for (const std::string host : {"localhost:8080", "[::1]:80", "SHAPES.example", "10.1.2.3"}) {
    Socket s(server_->port());
    ASSERT_TRUE(s.Send("GET /api/status HTTP/1.1\r\nHost: " + host + "\r\nConnection: close\r\n\r\n"));
    EXPECT_EQ(StatusOf(s.ReadResponse()), 200) << host;
  }
  Socket rebound(server_->port());
  ASSERT_TRUE(rebound.Send("GET /api/status HTTP/1.1\r\nHost: evil.example\r\nConnection: close\r\n\r\n"));
  const std::string refused = rebound.ReadResponse();
  EXPECT_EQ(StatusOf(refused), 403) << refused.substr(0, 300);
  EXPECT_NE(refused.find("--allow-host"), std::string::npos);

  // Expect: 100-continue gets its interim answer before the body is sent.
  Socket expect(server_->port());
  const std::string body = "class=" + ProceduralClasses()[0];
  ASSERT_TRUE(expect.Send("PUT /api/meshes/m1/class HTTP/1.1\r\nHost: 127.0.0.1\r\nAuthorization: Bearer " +
                          std::string(kToken) +
                          "\r\nContent-Type: application/x-www-form-urlencoded\r\nExpect: 100-continue\r\n"
                          "Content-Length: " +
                          std::to_string(body.size()) + "\r\n\r\n"));
  const std::string interim = expect.Read(10, [](const std::string& t) { return t.find("\r\n\r\n") != std::string::npos; });
  EXPECT_EQ(StatusOf(interim), 100) << interim;
  ASSERT_TRUE(expect.Send(body));
  const std::string final_response = expect.ReadResponse();
  EXPECT_EQ(StatusOf(final_response), 200) << final_response.substr(0, 300);
  EXPECT_EQ(db_->Get(db_->FindByName("m1").value()).value().class_name, ProceduralClasses()[0]);
}

// A header past its limit is 431, and the server keeps serving.
TEST_F(HttpServerTest, AnOversizedHeaderIsRefused) {
  StartServer();
  const std::string response = Get("/api/status", "X-Padding: " + std::string(64 << 10, 'p') + "\r\n");
  EXPECT_EQ(StatusOf(response), 431) << response.substr(0, 300);
  EXPECT_EQ(StatusOf(Get("/api/status")), 200);
  // After a HEAD on the same connection, the refusal still carries its body (a regression:
  // the previous request's HEAD once emptied it).
  Socket s(server_->port());
  ASSERT_TRUE(s.Send("HEAD /api/status HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n"));
  const std::string head = s.Read(10, [](const std::string& t) { return t.find("\r\n\r\n") != std::string::npos; });
  EXPECT_EQ(StatusOf(head), 200) << head;
  EXPECT_EQ(head.substr(head.find("\r\n\r\n") + 4), "") << "a HEAD answer has no body";
  ASSERT_TRUE(s.Send("GET /api/status HTTP/1.1\r\nHost: 127.0.0.1\r\nX-Padding: " + std::string(64 << 10, 'p') +
                     "\r\n\r\n"));
  const std::string refused = s.ReadResponse();
  EXPECT_EQ(StatusOf(refused), 431) << refused.substr(0, 300);
  EXPECT_NE(refused.find("\"error\""), std::string::npos) << refused.substr(0, 300);
}

}  // namespace
}  // namespace shapedb
