// The shapedb command line: parses arguments, calls the library, prints. Exit codes: 0 ok,
// 1 failure, 2 usage.
#include <CLI/CLI.hpp>

#include <cstdio>
#include <cstdlib>
#include <exception>
#include <iostream>
#include <new>

#include "cli/commands.h"

int main(int argc, char** argv) {
  using namespace shapedb::cli;
  CLI::App app{"shapedb: an embedded database for 3D shape retrieval by shape distinction", "shapedb"};
  app.set_version_flag("--version", shapedb::Version());
  app.require_subcommand(1);
  // Options of the main command (--db) may also come after the subcommand.
  app.fallthrough();

  Context ctx;
  const char* env = std::getenv("SHAPEDB_DB");
  ctx.db = env && *env ? env : "./shapedb.db";
  app.add_option("--db", ctx.db, "Database directory (default: $SHAPEDB_DB, else ./shapedb.db)");
  app.add_option("--wait", ctx.wait_seconds,
                 "Seconds a writing command waits for another process writing the same database (default 60); "
                 "reading commands never wait")
      ->check(CLI::NonNegativeNumber);

  std::vector<std::unique_ptr<Command>> commands = MakeCommands();
  Command* chosen = nullptr;
  for (auto& c : commands) {
    CLI::App* sub = c->Register(app);
    sub->callback([&chosen, cmd = c.get()] { chosen = cmd; });
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    (void)app.exit(e);
    return 2;
  }
  if (chosen == nullptr) return 2;
  // The library reports every failure as a Status; an exception here is a defect (or memory
  // exhaustion), and still ends with a message and exit code 1 instead of an abort.
  try {
    return chosen->Run(ctx);
  } catch (const std::bad_alloc&) {
    std::fprintf(stderr, "shapedb: error: out of memory\n");
  } catch (const std::exception& e) {
    std::fprintf(stderr, "shapedb: error: internal error: %s\n", e.what());
  }
  return 1;
}
