// shapedb query and shapedb classify: one query or many (files, stored meshes, a list file),
// printed as a table, as JSON (one document; JSON Lines for many), or as an HTML results page.
#include <cstdio>
#include <fstream>
#include <optional>

#include "cli/commands.h"
#include "cli/flags.h"

namespace shapedb::cli {
namespace {

// What is queried: a mesh file or a stored mesh.
struct QueryInput {
  std::string file;  // empty for a stored mesh
  std::string id;    // id or name of a stored mesh
  [[nodiscard]] std::string Label() const { return file.empty() ? "id " + id : file; }
};

// One answered query: the input, its mesh when it came from a file, and the result.
struct Answer {
  QueryInput input;
  std::optional<MeshId> stored;
  std::optional<Mesh> mesh;
  Result<QueryResult> result = Status::Internal("not run");
};

Answer RunOne(const Database& db, const QueryInput& in, const QueryOptions& options) {
  Answer a{in, {}, {}, Status::Internal("not run")};
  if (!in.file.empty()) {
    Result<ImportedMesh> m = ReadMeshFile(in.file, db.read_options());
    if (!m.ok()) {
      a.result = m.status();
      return a;
    }
    a.result = db.Query(m->mesh, options);
    a.mesh = std::move(m->mesh);
    return a;
  }
  Result<MeshId> id = ResolveMesh(db, in.id);
  if (!id.ok()) {
    a.result = id.status();
    return a;
  }
  a.stored = *id;
  a.result = db.QueryById(*id, options);
  return a;
}

// The inputs of the command line: files, then --id values, then the lines of --list (a mesh
// file per line, or "id:<id or name>"; blank lines and lines starting with # are skipped).
Result<std::vector<QueryInput>> CollectInputs(const std::vector<std::string>& files, const std::vector<std::string>& ids,
                                              const std::string& list) {
  std::vector<QueryInput> out;
  for (const std::string& f : files) out.push_back({f, ""});
  for (const std::string& i : ids) out.push_back({"", i});
  if (!list.empty()) {
    std::ifstream in(list);
    if (!in) return Status::NotFound(list + ": cannot open the list file");
    for (std::string line; std::getline(in, line);) {
      while (!line.empty() && (line.back() == '\r' || line.back() == ' ' || line.back() == '\t')) line.pop_back();
      const std::size_t start = line.find_first_not_of(" \t");
      if (start == std::string::npos || line[start] == '#') continue;
      line = line.substr(start);
      if (line.rfind("id:", 0) == 0) {
        out.push_back({"", line.substr(3)});
      } else {
        out.push_back({line, ""});
      }
    }
  }
  return out;
}

void PrintTable(const QueryResult& r) {
  if (r.stale) std::fprintf(stderr, "shapedb: note: distinction is stale (meshes changed since the last build)\n");
  // Ordered by score: the cost plus missing_cost for each correspondence missing.
  std::printf("%4s %8s  %-16s %-20s %10s %10s %8s %8s\n", "rank", "id", "name", "class", "score", "cost", "matched",
              "complete");
  for (const QueryMatch& m : r.matches) {
    std::printf("%4d %8llu  %-16s %-20s %10.4f %10.4f %8d %8d\n", m.rank, static_cast<unsigned long long>(m.id),
                m.name.c_str(), m.class_name.empty() ? "-" : m.class_name.c_str(), m.score, m.cost, m.matched,
                m.complete_scales);
  }
  std::printf("%llu targets, %llu candidates, %llu searched in %.3f s (describing the query %.3f s)\n",
              static_cast<unsigned long long>(r.targets), static_cast<unsigned long long>(r.candidates),
              static_cast<unsigned long long>(r.searched), r.seconds, r.describe_seconds);
}

// The results page of --html (WriteQueryPages): each query with its picture, linked to its file.
Status WriteHtml(const Database& db, const std::vector<Answer>& answers, const std::string& dir) {
  std::vector<QueryPageEntry> entries;
  for (const Answer& a : answers) {
    QueryPageEntry e;
    e.title = a.input.Label();
    e.result = a.result;
    if (a.mesh) {
      e.query = *a.mesh;
      e.query_file = a.input.file;
    } else if (a.stored && a.result.ok()) {
      SHAPEDB_ASSIGN_OR_RETURN(e.query, db.GetGeometry(*a.stored));
      SHAPEDB_ASSIGN_OR_RETURN(const MeshInfo info, db.Get(*a.stored));
      e.query_file = info.source_path;
    }
    entries.push_back(std::move(e));
  }
  return WriteQueryPages(dir, "shapedb query results", entries, db);
}

class QueryCommand : public Command {
 public:
  explicit QueryCommand(bool classify) : classify_(classify) {}
  CLI::App* Register(CLI::App& app) override {
    CLI::App* c =
        classify_ ? app.add_subcommand("classify", "Predict the class of mesh files or stored meshes from their best matches")
                  : app.add_subcommand("query", "Find the stored meshes most like mesh files or stored meshes");
    c->add_option("files", files_, "Mesh files (OFF, OBJ, PLY, STL; glTF, GLB, 3MF, COLLADA, FBX: docs/formats.md)");
    c->add_option("--id", ids_, "Query with a stored mesh (id or name; repeatable) instead of a file");
    c->add_option("--list", list_, "A file naming one query per line: a mesh file, or id:<id or name>");
    AddFlags(c, &options_);
    if (!classify_) c->add_option("--html", html_, "Also write a results page (index.html and images) into this folder");
    AddJsonFlag(c, "Print JSON (one document per query: JSON Lines when there are several)");
    return c;
  }
  int Run(const Context& ctx) override {
    if (files_.empty() && ids_.empty() && list_.empty()) return UsageError("give a mesh file, --id or --list");
    Result<std::unique_ptr<Database>> db = OpenReader(ctx);
    if (!db.ok()) return Fail(db.status());
    Result<std::vector<QueryInput>> inputs = CollectInputs(files_, ids_, list_);
    if (!inputs.ok()) return Fail(inputs.status());
    if (inputs->empty()) return Fail(Status::InvalidArgument(list_ + ": names no query"));
    const bool many = inputs->size() > 1;
    std::vector<Answer> answers;
    int rc = kExitOk;
    for (const QueryInput& in : *inputs) {
      Answer a = RunOne(**db, in, options_);
      // A stored mesh's query leaves it out, so it does not vote for itself (ClassifyById).
      Result<ClassifyResult> classified = Status::Internal("not classified");
      if (classify_ && a.result.ok()) classified = ClassifyMatches(*a.result);
      const Status failed = !a.result.ok() ? a.result.status() : classify_ ? classified.status() : Status::OK();
      if (!failed.ok()) rc = kExitFailure;
      if (JsonMode()) {
        nlohmann::json j = !failed.ok()         ? frontend::ErrorJson(failed)
                           : classify_          ? frontend::ToJson(*classified)
                                                : frontend::ToJson(*a.result);
        if (many) {
          j["input"] = in.Label();
          std::printf("%s\n", frontend::Dump(j, -1).c_str());
        } else {
          PrintJson(j);
        }
      } else {
        if (many) std::printf("%s== %s\n", answers.empty() ? "" : "\n", in.Label().c_str());
        if (!failed.ok()) {
          (void)Fail(failed.WithContext(in.Label()));
        } else if (classify_) {
          std::printf("%s: %s (score %.2f)\n", in.Label().c_str(), classified->class_name.c_str(), classified->score);
          for (const ClassVote& v : classified->classes) std::printf("  %-24s %.3f\n", v.class_name.c_str(), v.score);
        } else {
          PrintTable(*a.result);
        }
      }
      answers.push_back(std::move(a));
    }
    if (!html_.empty()) {
      if (Status s = WriteHtml(**db, answers, html_); !s.ok()) return Fail(s);
      if (!JsonMode()) std::printf("wrote the results page %s/index.html\n", html_.c_str());
    }
    return rc;
  }

 private:
  bool classify_;
  std::vector<std::string> files_, ids_;
  std::string list_, html_;
  QueryOptions options_;
};

}  // namespace

std::unique_ptr<Command> MakeQueryCommand() { return std::make_unique<QueryCommand>(false); }
std::unique_ptr<Command> MakeClassifyCommand() { return std::make_unique<QueryCommand>(true); }

}  // namespace shapedb::cli
