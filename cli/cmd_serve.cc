// shapedb serve: the database behind an HTTP/JSON API and a web search page.
#include <pthread.h>
#include <signal.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <thread>

#include "cli/commands.h"
#include "server/http_server.h"

namespace shapedb::cli {
namespace {

// The web page of this program: the installed one beside an installed program (found from the
// program's own path, so that a prefix chosen at install time works), the build tree's copy,
// else the one under the prefix configured at build time.
std::string DefaultWebRoot() {
  std::error_code ec;
  const auto has_page = [&ec](const std::filesystem::path& dir) {
    return std::filesystem::is_regular_file(dir / "index.html", ec);
  };
#ifdef SHAPEDB_WEB_DIR_FROM_BIN
  const std::filesystem::path program = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (!ec && !program.empty()) {
    const std::filesystem::path beside = (program.parent_path() / SHAPEDB_WEB_DIR_FROM_BIN).lexically_normal();
    if (has_page(beside)) return beside.string();
  }
#endif
#ifdef SHAPEDB_BUILD_WEB_DIR
  if (has_page(SHAPEDB_BUILD_WEB_DIR)) return SHAPEDB_BUILD_WEB_DIR;
#endif
#ifdef SHAPEDB_INSTALL_WEB_DIR
  if (has_page(SHAPEDB_INSTALL_WEB_DIR)) return SHAPEDB_INSTALL_WEB_DIR;
#endif
  return "";
}

class ServeCommand : public Command {
 public:
  CLI::App* Register(CLI::App& app) override {
    CLI::App* c = app.add_subcommand(
        "serve", "Serve the database over HTTP: a JSON API under /api/ and a web search page at / (Ctrl-C stops)");
    c->add_option("--bind", options_.bind, "Address to listen on (default 127.0.0.1: this machine only)");
    c->add_option("--port", options_.port, "Port (default 8080; 0: a free one, printed)")->check(CLI::Range(0, 65535));
    c->add_flag("--read-only", options_.read_only,
                "Open as a reader beside another process's writer; every write route answers 403");
    c->add_option("--token-file", token_file_,
                  "File whose first line is the bearer token writes must present (without it, writes get 403)");
    c->add_option("--max-upload-mb", max_upload_mb_, "Largest upload in MiB (default 64)")->check(CLI::Range(1, 4096));
    c->add_option("--max-upload-elements", options_.max_upload_elements,
                  "Largest vertex or face count an uploaded mesh may declare (default 4000000)")
        ->check(CLI::Range(std::uint64_t{1}, std::uint64_t{1} << 40));
    c->add_option("--threads", options_.threads, "Threads answering requests (default 8)")->check(CLI::Range(1, 256));
    c->add_option("--web-root", web_root_, "Folder of the web page (default: the one built or installed with shapedb)");
    c->add_option("--allow-host", options_.allow_hosts,
                  "A host name requests may name in their Host header besides IP addresses and localhost "
                  "(repeatable; others get 403, against DNS rebinding)");
    c->add_option("--max-connections", options_.max_connections, "Connections open at once (default 512)")
        ->check(CLI::Range(1, 1 << 20));
    c->add_option("--max-connections-per-client", options_.max_connections_per_client,
                  "Connections open at once from one address (default 128)")
        ->check(CLI::Range(1, 1 << 20));
    c->add_flag("--quiet", quiet_, "No request log (one line per request on stderr: client, method, path, status, "
                                  "bytes, milliseconds)");
    return c;
  }

  int Run(const Context& ctx) override {
    std::error_code ec;
    if (!token_file_.empty() && !std::filesystem::is_regular_file(token_file_, ec)) {
      return Fail(Status::NotFound(token_file_ + ": no such file"));
    }
    if (!web_root_.empty() && !std::filesystem::is_directory(web_root_, ec)) {
      return Fail(Status::NotFound(web_root_ + ": no such directory"));
    }
    if (!token_file_.empty()) {
      std::ifstream in(token_file_);
      std::getline(in, options_.token);
      while (!options_.token.empty() && (options_.token.back() == '\r' || options_.token.back() == ' ')) {
        options_.token.pop_back();
      }
      if (options_.token.size() < 8) {
        std::fprintf(stderr, "shapedb: error: %s: the token must be at least 8 characters\n", token_file_.c_str());
        return 2;
      }
    }
    options_.max_upload_bytes = static_cast<std::uint64_t>(max_upload_mb_) << 20;
    options_.web_root = web_root_.empty() ? DefaultWebRoot() : web_root_;
    options_.log_requests = !quiet_;
    // SIGINT and SIGTERM are taken by one thread that stops the server, so that the database
    // closes cleanly (blocked before the open: every thread started from here on, RocksDB's and the server's, inherits
    // the blocked mask).
    sigset_t stop_signals;
    sigemptyset(&stop_signals);
    sigaddset(&stop_signals, SIGINT);
    sigaddset(&stop_signals, SIGTERM);
    pthread_sigmask(SIG_BLOCK, &stop_signals, nullptr);

    Result<std::unique_ptr<Database>> db = options_.read_only ? OpenReader(ctx) : OpenExisting(ctx);
    if (!db.ok()) return Fail(db.status());

    server::HttpServer http(db->get(), options_);
    const Status bound = http.Bind();
    if (!bound.ok()) return Fail(bound);
    std::printf("serving %s on http://%s:%d/ (%s%s); Ctrl-C stops\n", ctx.db.c_str(), options_.bind.c_str(),
                http.port(), options_.read_only ? "read-only" : "the database's writer",
                options_.read_only || !options_.token.empty() ? "" : ", writes off without --token-file");
    std::fflush(stdout);
    std::printf("web page: %s\n", options_.web_root.empty() ? "none (no --web-root and none installed)"
                                                            : options_.web_root.c_str());
    std::fflush(stdout);
    std::thread stopper([&http, stop_signals] {
      int sig = 0;
      sigwait(&stop_signals, &sig);
      http.Stop();
    });
    const Status served = http.Run();
    ::kill(::getpid(), SIGTERM);  // wakes the stopper if the server ended by itself
    stopper.join();
    std::printf("stopped serving %s\n", ctx.db.c_str());
    std::fflush(stdout);
    if (!served.ok()) return Fail(served);
    return 0;
  }

 private:
  server::ServerOptions options_;
  std::string token_file_, web_root_;
  int max_upload_mb_ = 64;
  bool quiet_ = false;
};

}  // namespace

std::unique_ptr<Command> MakeServeCommand() { return std::make_unique<ServeCommand>(); }

}  // namespace shapedb::cli
