// The shapedb command line: parses arguments, calls the library, prints. Exit codes: 0 ok,
// 1 failure, 2 usage. shapedb and shapedb-mpi (mpi/main.cc) both run it.
#include <CLI/CLI.hpp>

#include <cstdio>
#include <cstdlib>
#include <exception>
#include <iostream>
#include <new>
#include <string>
#include <string_view>

#include "cli/commands.h"
#include "cli/main.h"

namespace shapedb::cli {

int Main(int argc, char** argv) {
  CLI::App app{"shapedb: an embedded database for 3D shape retrieval by shape distinction", "shapedb"};
  app.set_version_flag("--version", shapedb::Version());
  // Every option's help shows its default (subcommands inherit this).
  app.option_defaults()->always_capture_default();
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
      ->check(CLI::Range(0.0, 86400.0));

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
    // Usage errors are JSON too when --json was asked for (it may not have been parsed yet).
    for (int i = 1; i < argc; ++i) {
      if (std::string_view(argv[i]) == "--json") JsonMode() = true;
    }
    if (JsonMode()) return UsageError(e.what());
    (void)app.exit(e);
    return kExitUsage;
  }
  if (chosen == nullptr) return kExitUsage;
  // The library reports every failure as a Status; an exception here is a defect (or memory
  // exhaustion), and still ends with a message and exit code 1 instead of an abort.
  try {
    return chosen->Run(ctx);
  } catch (const std::bad_alloc&) {
    return Fail(shapedb::Status::Internal("out of memory"));
  } catch (const std::exception& e) {
    return Fail(shapedb::Status::Internal(std::string("internal error: ") + e.what()));
  }
}

}  // namespace shapedb::cli
