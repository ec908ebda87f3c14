// Subcommands of the shapedb command line. Each registers its options with CLI11 and runs
// against the library's public API only.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "shapedb/shapedb.h"

namespace shapedb::cli {

struct Context {
  std::string db;  // --db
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

// Prints "shapedb: error: <status>" to stderr and returns exit code 1.
int Fail(const Status& status);
// Opens the database of --db, which must already exist.
[[nodiscard]] Result<std::unique_ptr<Database>> OpenExisting(const Context& ctx);
// A mesh named by its numeric id or by its name.
[[nodiscard]] Result<MeshId> ResolveMesh(const Database& db, const std::string& id_or_name);
[[nodiscard]] nlohmann::json ToJson(const MeshInfo& info);
// Prints j to stdout, indented.
void PrintJson(const nlohmann::json& j);

}  // namespace shapedb::cli
