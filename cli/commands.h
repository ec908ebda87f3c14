// Subcommands of the shapedb command line. Each registers its options with CLI11 and runs
// against the library's public API only.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "frontend/json.h"
#include "shapedb/shapedb.h"

namespace shapedb::cli {

struct Context {
  std::string db;            // --db
  double wait_seconds = 60;  // --wait: how long a writing command waits for another writer
};

class Command {
 public:
  virtual ~Command() = default;
  // Adds the subcommand and its options to app.
  virtual CLI::App* Register(CLI::App& app) = 0;
  // Runs it; returns the process exit code.
  virtual int Run(const Context& ctx) = 0;
};

[[nodiscard]] std::vector<std::unique_ptr<Command>> MakeCommands();
// Commands defined in their own files.
[[nodiscard]] std::unique_ptr<Command> MakeDemoCommand();
[[nodiscard]] std::unique_ptr<Command> MakeDescribeCommand();
[[nodiscard]] std::unique_ptr<Command> MakeBuildCommand();
[[nodiscard]] std::unique_ptr<Command> MakeEvalCommand();
[[nodiscard]] std::unique_ptr<Command> MakeQueryCommand();
[[nodiscard]] std::unique_ptr<Command> MakeClassifyCommand();
[[nodiscard]] std::unique_ptr<Command> MakeServeCommand();
[[nodiscard]] std::unique_ptr<Command> MakeSimplifyCommand();
[[nodiscard]] std::unique_ptr<Command> MakeIconCommand();

// Exit codes, the same for every command.
inline constexpr int kExitOk = 0;
inline constexpr int kExitFailure = 1;  // the operation failed: a missing or bad file, an unknown id
inline constexpr int kExitUsage = 2;    // the command line is wrong: an unknown flag, a bad flag value

// Whether the command runs with --json: results, and errors too, are then printed as JSON on
// stdout (errors as frontend::ErrorJson, the server's shape).
[[nodiscard]] bool& JsonMode();
// Adds --json (bound to JsonMode) to a subcommand, described by `what`.
void AddJsonFlag(CLI::App* c, const std::string& what = "Print JSON");
// Reports a failed operation: "shapedb: error: <status>" on stderr, or its JSON error on
// stdout under --json; returns kExitFailure.
int Fail(const Status& status);
// Reports a usage error found after parsing (a combination of arguments that cannot work), the
// same way, as InvalidArgument; returns kExitUsage.
int UsageError(const std::string& message);
// The help of --scale for simplify, icon and export --heatmap, whose default is one rule
// (shapedb::DefaultDisplayScale).
inline constexpr const char* kScaleHelp =
    "The scale of the distinction used, one of the database's (default 0.25, else the database's scale nearest it)";
// A validator for integer options: at least `min`, with a message that says so.
[[nodiscard]] CLI::Validator AtLeast(int min);
// Opens the database of --db, which must already exist, as its writer (waiting up to --wait
// for another process's writer to finish).
[[nodiscard]] Result<std::unique_ptr<Database>> OpenExisting(const Context& ctx);
// Opens it as a reader beside any writer: reading commands neither wait for a writer nor block
// it, and see the state committed when they open.
[[nodiscard]] Result<std::unique_ptr<Database>> OpenReader(const Context& ctx);
// A mesh named by its numeric id or by its name (the rule every front end shares).
using frontend::ResolveMesh;
// Prints j to stdout, indented.
void PrintJson(const nlohmann::json& j);

}  // namespace shapedb::cli
