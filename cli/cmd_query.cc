// shapedb query and shapedb classify.
#include <cstdio>

#include "cli/commands.h"

namespace shapedb::cli {
namespace {

void AddQueryOptions(CLI::App* c, QueryOptions* o) {
  c->add_option("--top", o->top, "Best matches to return")->check(CLI::PositiveNumber);
  c->add_option("--k", o->k, "Feature correspondences per match")->check(CLI::Range(1, 16));
  c->add_option("--scales", o->scales, "Scales to match at (default: all of the database's)");
  c->add_flag("--fast", o->fast, "Match only the query's most distinctive features (predicted distinction)");
  c->add_option("--fast-features", o->fast_features, "Query features per scale in fast mode")
      ->check(CLI::PositiveNumber);
  c->add_flag("--exhaustive", o->exhaustive,
              "Search every target to the end instead of the candidates an index proposes");
  c->add_option("--candidates", o->candidates,
                "Targets the candidate stage proposes (default " + std::to_string(QueryOptions{}.candidates) + ")")
      ->check(CLI::PositiveNumber);
}

class QueryCommand : public Command {
 public:
  CLI::App* Register(CLI::App& app) override {
    CLI::App* c = app.add_subcommand("query", "Find the stored meshes most like a mesh file or a stored mesh");
    c->add_option("file", file_, "Mesh file (OFF, OBJ, PLY, STL; glTF, 3MF, COLLADA, FBX: docs/formats.md)");
    c->add_option("--id", id_, "Query with a stored mesh (id or name) instead of a file");
    AddQueryOptions(c, &options_);
    c->add_flag("--json", json_, "Print JSON");
    return c;
  }
  int Run(const Context& ctx) override {
    if (file_.empty() == id_.empty()) {
      std::fprintf(stderr, "shapedb: give a mesh file or --id, not both\n");
      return 2;
    }
    Result<std::unique_ptr<Database>> db = OpenReader(ctx);
    if (!db.ok()) return Fail(db.status());
    Result<QueryResult> r = Status::Internal("unset");
    if (!id_.empty()) {
      Result<MeshId> id = ResolveMesh(**db, id_);
      if (!id.ok()) return Fail(id.status());
      r = (*db)->QueryById(*id, options_);
    } else {
      r = (*db)->QueryFile(file_, options_);
    }
    if (!r.ok()) return Fail(r.status());
    if (json_) {
      PrintJson(frontend::QueryJson(*r));
      return 0;
    }
    if (r->stale) std::fprintf(stderr, "shapedb: note: distinction is stale (meshes changed since the last build)\n");
    std::printf("%4s %8s  %-16s %-20s %8s %8s %14s\n", "rank", "id", "name", "class", "matched", "complete", "cost");
    for (std::size_t i = 0; i < r->matches.size(); ++i) {
      const QueryMatch& m = r->matches[i];
      std::printf("%4zu %8llu  %-16s %-20s %8d %8d %14.4f\n", i + 1, static_cast<unsigned long long>(m.id),
                  m.name.c_str(), m.class_name.empty() ? "-" : m.class_name.c_str(), m.matched, m.complete_scales,
                  m.cost);
    }
    std::printf("%llu targets, %llu candidates, %llu searched in %.3f s (describing the query %.3f s)\n",
                static_cast<unsigned long long>(r->targets), static_cast<unsigned long long>(r->candidates),
                static_cast<unsigned long long>(r->searched), r->seconds, r->describe_seconds);
    return 0;
  }

 private:
  std::string file_, id_;
  QueryOptions options_;
  bool json_ = false;
};

class ClassifyCommand : public Command {
 public:
  CLI::App* Register(CLI::App& app) override {
    CLI::App* c = app.add_subcommand("classify", "Predict the class of a mesh file from its best matches");
    c->add_option("file", file_, "Mesh file")->required();
    AddQueryOptions(c, &options_);
    c->add_flag("--json", json_, "Print JSON");
    return c;
  }
  int Run(const Context& ctx) override {
    Result<std::unique_ptr<Database>> db = OpenReader(ctx);
    if (!db.ok()) return Fail(db.status());
    Result<ImportedMesh> mesh = ReadMeshFile(file_);
    if (!mesh.ok()) return Fail(mesh.status());
    Result<ClassifyResult> r = (*db)->Classify(mesh->mesh, options_);
    if (!r.ok()) return Fail(r.status());
    if (json_) {
      PrintJson(frontend::ClassifyJson(*r));
      return 0;
    }
    std::printf("%s: %s (score %.2f)\n", file_.c_str(), r->class_name.c_str(), r->score);
    for (const ClassVote& v : r->classes) std::printf("  %-24s %.3f\n", v.class_name.c_str(), v.score);
    return 0;
  }

 private:
  std::string file_;
  QueryOptions options_;
  bool json_ = false;
};

}  // namespace

std::unique_ptr<Command> MakeQueryCommand() { return std::make_unique<QueryCommand>(); }
std::unique_ptr<Command> MakeClassifyCommand() { return std::make_unique<ClassifyCommand>(); }

}  // namespace shapedb::cli
