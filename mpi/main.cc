// shapedb-mpi: the sharded database under MPI (issue 22). Every rank runs the same command on
// its own shard; rank 0 prints. Exit codes: 0 ok, 1 failure (on every rank), 2 usage.
//   mpirun -np P build/shapedb-mpi --shards DIR init
//   mpirun -np P build/shapedb-mpi --shards DIR import CLA MODEL_DIR
//   mpirun -np P build/shapedb-mpi --shards DIR build [--refit] [--descriptor hsd|fsd]
//   mpirun -np P build/shapedb-mpi --shards DIR insert FILE [--class C] [--name N]
//   mpirun -np P build/shapedb-mpi --shards DIR remove ID
//   mpirun -np P build/shapedb-mpi --shards DIR set-class ID CLASS
//   mpirun -np P build/shapedb-mpi --shards DIR query [FILE...] [--id ID...] [-n N] [--exhaustive] [--candidates C]
//   mpirun -np P build/shapedb-mpi --shards DIR serve [--host H] [--port P] [--token T]
//   mpirun -np P build/shapedb-mpi --shards DIR check [--deep]
//   mpirun -np P build/shapedb-mpi --shards DIR info
#include <CLI/CLI.hpp>
#include <mpi.h>

#include <cstdio>
#include <exception>
#include <iostream>
#include <string>

#include <nlohmann/json.hpp>

#include "frontend/json.h"
#include "frontend/params.h"
#include "mpi/sharded_build.h"
#include "mpi/sharded_database.h"
#include "mpi/sharded_maintenance.h"
#include "mpi/sharded_query.h"
#include "mpi/sharded_server.h"
#include "mpi/shards.h"

namespace {

using namespace shapedb;
using namespace shapedb::mpi;
using nlohmann::json;

struct Args {
  std::string dir;
  bool json = false;
  std::string cla, model_dir;
  bool refit = false;
  std::string descriptor;  // build: empty, the database's own (BuildOptions::descriptor)
  bool deep = false;
  std::vector<MeshId> ids;
  std::vector<std::string> files;
  std::string file, class_name, name;
  MeshId mesh_id = 0;
  ShardedServerOptions serve;
  QueryOptions query;  // what `query` takes of it: top, exhaustive, candidates
};

// Prints on rank 0: the JSON object, or its text form (one "key: value" per line).
void Print(const Comm& comm, const Args& args, const json& j) {
  if (comm.rank() != 0) return;
  if (args.json) {
    std::cout << j.dump() << "\n";
    return;
  }
  for (const auto& [k, v] : j.items()) std::cout << k << ": " << (v.is_string() ? v.get<std::string>() : v.dump()) << "\n";
}

int Fail(const Comm& comm, const Args& args, const Status& s) {
  if (comm.rank() == 0) {
    if (args.json) {
      std::cout << frontend::ErrorJson(s).dump() << "\n";
    } else {
      std::cerr << "shapedb-mpi: " << s.ToString() << "\n";
    }
  }
  return 1;
}

int Run(const Comm& comm, const Args& args, const std::string& command) {
  const Options options;
  if (command == "init") {
    const Status s = ShardedInit(comm, args.dir, options);
    if (!s.ok()) return Fail(comm, args, s);
    Print(comm, args, json{{"shards", comm.size()}, {"dir", args.dir}});
    return 0;
  }
  Result<OpenShard> shard = OpenShardOf(comm, args.dir, options);
  if (!shard.ok()) return Fail(comm, args, shard.status());
  if (command == "import") {
    ShardedImportReport r;
    const Status s = ShardedImport(comm, args.dir, &*shard, args.cla, args.model_dir, &r);
    if (!s.ok()) return Fail(comm, args, s);
    json failures = json::array();
    for (const auto& [key, why] : r.failures) failures.push_back({{"model", key}, {"error", why}});
    Print(comm, args,
          json{{"inserted", r.inserted}, {"first_id", r.first_id}, {"next_id", r.next_id}, {"failures", failures}});
    return 0;
  }
  if (command == "build") {
    BuildOptions o;
    o.refit = args.refit;
    o.descriptor = frontend::BuildDescriptorOf(args.descriptor);
    ShardedBuildReport r;
    Status s = ShardedBuild(comm, shard->impl, o, &r);
    if (s.ok()) s = MarkBuilt(comm, args.dir, &*shard);
    if (!s.ok()) return Fail(comm, args, s);
    // Bytes each rank sent, for the scaling bench.
    const std::uint64_t sent_total = comm.Sum(r.bytes_sent);
    Print(comm, args,
          json{{"meshes", r.meshes},
               {"classified_meshes", r.build.classified_meshes},
               {"pca_generation", r.build.pca_generation},
               {"distinction_generation", r.build.distinction_generation},
               {"truncation", r.build.truncation},
               {"rank0_seconds", {{"pca", r.pca_seconds}, {"ring", r.ring_seconds}, {"models", r.model_seconds},
                                  {"write", r.write_seconds}}},
               {"bytes_sent", {{"rank0", r.bytes_sent}, {"all_ranks", sent_total}}}});
    return 0;
  }
  if (command == "check") {
    ShardedCheckReport r;
    const Status s = ShardedCheck(comm, &*shard, args.deep, &r);
    if (!s.ok()) return Fail(comm, args, s);
    json problems = r.problems;
    for (std::size_t i = 0; i < r.shards.size(); ++i) {
      for (const std::string& p : r.shards[i].problems) problems.push_back("shard " + std::to_string(i) + ": " + p);
    }
    Print(comm, args, json{{"meshes", r.meshes}, {"shards", r.shards.size()}, {"ok", problems.empty()},
                           {"deep_recomputed", r.deep_recomputed}, {"problems", problems}});
    return problems.empty() ? 0 : 1;
  }
  if (command == "insert" || command == "remove" || command == "set-class") {
    ShardedWriteReport r;
    const Status s =
        command == "insert"   ? ShardedInsert(comm, args.dir, &*shard, {args.file, args.class_name, args.name, ""}, &r)
        : command == "remove" ? ShardedRemove(comm, args.dir, &*shard, args.mesh_id, &r)
                              : ShardedSetClass(comm, args.dir, &*shard, args.mesh_id, args.class_name, &r);
    if (!s.ok()) return Fail(comm, args, s);
    const char* done = command == "insert" ? "inserted" : command == "remove" ? "removed" : "set_class";
    Print(comm, args,
          json{{done, r.id}, {"lists_changed", r.lists_changed},
               {"records_written", r.records_written}, {"load_seconds", r.load_seconds}, {"seconds", r.seconds}});
    return 0;
  }
  if (command == "query") {
    const QueryOptions& o = args.query;
    ShardCandidateIndex candidates;  // built by the first query that needs it, kept for the others
    json all = json::array();
    const std::size_t queries = args.files.size() + args.ids.size();
    for (std::size_t q = 0; q < queries; ++q) {
      ShardedQueryResult r;
      const bool by_file = q < args.files.size();
      const Status s = by_file ? ShardedQueryFile(comm, *shard->impl, args.files[q], o, &candidates, &r)
                               : ShardedQueryById(comm, *shard->impl, shard->manifest.shards,
                                                  args.ids[q - args.files.size()], o, &candidates, &r);
      if (!s.ok()) return Fail(comm, args, s);
      all.push_back(ShardedQueryJson(by_file ? json(args.files[q]) : json(r.query), r.result));
    }
    if (comm.rank() == 0) {
      if (args.json) {
        std::cout << all.dump() << "\n";
      } else {
        for (const json& q : all) {
          std::cout << "query " << q["query"] << " (" << q["targets"] << " targets):\n";
          for (const json& m : q["matches"]) {
            std::cout << "  " << m["id"] << " " << m["name"].get<std::string>() << " "
                      << m["class"].get<std::string>() << " cost " << m["cost"] << " matched " << m["matched"] << "\n";
          }
        }
      }
    }
    return 0;
  }
  if (command == "serve") {
    const Status s = ServeSharded(comm, args.dir, &*shard, args.serve);
    if (!s.ok()) return Fail(comm, args, s);
    return 0;
  }
  if (command == "info") {
    Result<std::vector<MeshInfo>> meshes = shard->db->List();
    const Status s = comm.Agree(meshes.status());
    if (!s.ok()) return Fail(comm, args, s);
    const std::uint64_t total = comm.Sum(meshes->size());
    Print(comm, args,
          json{{"shards", shard->manifest.shards}, {"rule", shard->manifest.rule}, {"next_id", shard->manifest.next_id},
               {"generation", shard->manifest.generation}, {"built", shard->manifest.built}, {"meshes", total}});
    return 0;
  }
  return Fail(comm, args, Status::InvalidArgument("unknown command " + command));
}

}  // namespace

int main(int argc, char** argv) {
  MpiSession session(&argc, &argv);
  const Comm comm;
  CLI::App app{"shapedb-mpi: a sharded shapedb database, one shard per MPI rank", "shapedb-mpi"};
  app.require_subcommand(1);
  app.fallthrough();
  Args args;
  app.add_option("--shards", args.dir, "Folder of the sharded database (its manifest and one shard per rank)")
      ->required();
  app.add_flag("--json", args.json, "Print JSON");
  std::string command;
  app.add_subcommand("init", "Create an empty sharded database with one shard per rank")
      ->callback([&] { command = "init"; });
  CLI::App* import = app.add_subcommand("import", "Import a classified collection, each mesh into its id's shard");
  import->add_option("cla", args.cla, ".cla file")->required();
  import->add_option("model_dir", args.model_dir, "Folder of the models")->required();
  import->callback([&] { command = "import"; });
  CLI::App* build = app.add_subcommand("build", "Fit PCA and compute maintained distinction across every shard");
  build->add_flag("--refit", args.refit, "Fit new PCA bases even when complete ones exist");
  build->add_option("--descriptor", args.descriptor, frontend::BuildDescriptorHelp())
      ->check(CLI::IsMember(frontend::kBuildDescriptorNames));
  build->callback([&] { command = "build"; });
  CLI::App* insert = app.add_subcommand("insert", "Insert a mesh file into its id's shard, maintaining every shard's lists");
  insert->add_option("file", args.file, "Mesh file")->required();
  insert->add_option("--class", args.class_name, "Its class (an existing one; none: unclassified)");
  insert->add_option("--name", args.name, "Its name (default: the file's stem)");
  insert->callback([&] { command = "insert"; });
  CLI::App* remove = app.add_subcommand("remove", "Remove a mesh, maintaining every shard's lists");
  remove->add_option("id", args.mesh_id, "Mesh id")->required();
  remove->callback([&] { command = "remove"; });
  CLI::App* set_class =
      app.add_subcommand("set-class", "Move a mesh into an existing class (\"\": unclassified), maintaining every shard's lists");
  set_class->add_option("id", args.mesh_id, "Mesh id")->required();
  set_class->add_option("class", args.class_name, "Its class (\"\": none)")->required();
  set_class->callback([&] { command = "set-class"; });
  CLI::App* query = app.add_subcommand(
      "query", "Find the stored meshes most like mesh files or stored meshes, over every shard");
  query->add_option("files", args.files, "Mesh files to query with");
  query->add_option("--id", args.ids, "Stored mesh id to query with (repeatable)");
  query->add_option("-n,--top", args.query.top, "Matches to return")->check(CLI::Range(1, 100000));
  query->add_flag("--exhaustive", args.query.exhaustive,
                  "Search every target to the end instead of the candidates an index proposes");
  query->add_option("--candidates", args.query.candidates, "Targets the candidate stage proposes")
      ->check(CLI::Range(1, 1 << 30));
  query->callback([&] { command = "query"; });
  CLI::App* serve = app.add_subcommand("serve", "HTTP/JSON queries over the sharded database, served by rank 0");
  serve->add_option("--host", args.serve.host, "Address to listen on (loopback by default)");
  serve->add_option("--port", args.serve.port, "Port (0: any free one, printed)")->check(CLI::Range(0, 65535));
  serve->add_option("--token", args.serve.token,
                    "Token that writes (POST /api/meshes, DELETE /api/meshes/ID) and POST /api/shutdown need "
                    "(none: refused)");
  serve->add_option("--threads", args.serve.threads, "HTTP worker threads")->check(CLI::Range(1, 64));
  serve->callback([&] { command = "serve"; });
  CLI::App* check = app.add_subcommand("check", "Check every shard and that they agree");
  check->add_flag("--deep", args.deep, "Also recompute distinction across the ranks and compare every record");
  check->callback([&] { command = "check"; });
  app.add_subcommand("info", "The manifest and the number of meshes")->callback([&] { command = "info"; });
  try {
    app.parse(argc, argv);
    if (command == "query" && args.files.empty() && args.ids.empty()) {
      throw CLI::ValidationError("query", "give mesh files, --id IDs, or both");
    }
  } catch (const CLI::ParseError& e) {
    if (comm.rank() == 0) return app.exit(e) == 0 ? 0 : 2;
    return e.get_exit_code() == 0 ? 0 : 2;
  }
  try {
    return Run(comm, args, command);
  } catch (const std::exception& e) {
    // A defect or memory exhaustion: a message, and the other ranks are not left waiting.
    std::fprintf(stderr, "shapedb-mpi: rank %d: internal error: %s\n", comm.rank(), e.what());
    MPI_Abort(MPI_COMM_WORLD, 1);
    return 1;
  }
}
