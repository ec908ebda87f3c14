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
namespace {

// No command, or a word that names none: says which, then the usage (the list of commands).
int NoCommand(const CLI::App& app) {
  std::string unknown;
  for (const std::string& word : app.remaining()) {
    if (!word.empty() && word[0] != '-') {
      unknown = word;
      break;
    }
  }
  const std::string message = unknown.empty() ? "no command given" : "unknown command '" + unknown + "'";
  if (JsonMode()) return UsageError(message + " (shapedb --help lists the commands)");
  std::fprintf(stderr, "shapedb: error: %s\n\n%s", message.c_str(), app.help().c_str());
  return kExitUsage;
}

}  // namespace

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

  // --json before the command as well as after it (the command's own flag, which describes its
  // document): the commands that print JSON take it either way.
  app.add_flag("--json", JsonMode(),
               "Print results and errors as JSON (also accepted after the command; serve and demo print none)");

  std::vector<std::unique_ptr<Command>> commands = MakeCommands();
  Command* chosen = nullptr;
  CLI::App* chosen_app = nullptr;
  for (auto& c : commands) {
    CLI::App* sub = c->Register(app);
    sub->callback([&chosen, &chosen_app, cmd = c.get(), sub] {
      chosen = cmd;
      chosen_app = sub;
    });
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
    if (app.get_subcommands().empty()) return NoCommand(app);
    if (JsonMode()) return UsageError(e.what());
    (void)app.exit(e);
    return kExitUsage;
  }
  if (chosen == nullptr) return NoCommand(app);
  if (JsonMode() && chosen_app->get_option_no_throw("--json") == nullptr) {
    return UsageError(chosen_app->get_name() + " prints no JSON: run it without --json");
  }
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
