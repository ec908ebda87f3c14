// Store commands: init, insert, import, remove, set-class, list, show, classes, check, export.
#include "cli/commands.h"

#include <algorithm>
#include <charconv>
#include <cstdio>
#include <iostream>

#include "cli/progress.h"

namespace shapedb::cli {

int Fail(const Status& status) {
  std::fprintf(stderr, "shapedb: error: %s\n", status.ToString().c_str());
  return 1;
}

Result<std::unique_ptr<Database>> OpenExisting(const Context& ctx) {
  Options o;
  o.create_if_missing = false;
  o.lock_wait_seconds = ctx.wait_seconds;
  return Database::Open(ctx.db, o);
}

Result<std::unique_ptr<Database>> OpenReader(const Context& ctx) {
  Options o;
  o.create_if_missing = false;
  o.read_only = true;
  return Database::Open(ctx.db, o);
}

// Names and paths may hold bytes that are not UTF-8; see frontend::Dump.
void PrintJson(const nlohmann::json& j) { std::cout << frontend::Dump(j) << "\n"; }

namespace {

class InitCommand : public Command {
 public:
  CLI::App* Register(CLI::App& app) override {
    CLI::App* c = app.add_subcommand("init", "Create an empty database");
    c->add_option("--points", points_, "Sample points per mesh (16 to 4096)")->check(CLI::Range(16, 4096));
    c->add_option("--scale", scales_, "Region radius as a multiple of R (repeatable; default 0.25 0.5 1 2)");
    c->add_option("--seed", seed_, "Sampling seed");
    c->add_option("--frame", frame_, "Axes of the spherical grids: principal-axes (default) or grid (the file's own)")
        ->check(CLI::IsMember({"principal-axes", "grid"}));
    return c;
  }
  int Run(const Context& ctx) override {
    Options o;
    o.error_if_exists = true;
    o.descriptors.points = points_;
    o.descriptors.seed = seed_;
    if (!scales_.empty()) o.descriptors.scales = scales_;
    o.descriptors.frame = *ParseDescriptorFrame(frame_);  // CLI11 checked the name
    Result<std::unique_ptr<Database>> db = Database::Open(ctx.db, o);
    if (!db.ok()) return Fail(db.status());
    std::printf("created an empty database in %s (%d points per mesh)\n", ctx.db.c_str(), points_);
    return 0;
  }

 private:
  int points_ = 128;
  std::vector<double> scales_;
  std::uint64_t seed_ = 0;
  std::string frame_ = "principal-axes";
};

class InsertCommand : public Command {
 public:
  CLI::App* Register(CLI::App& app) override {
    CLI::App* c = app.add_subcommand(
        "insert", "Insert mesh files (OFF, OBJ, PLY, STL; glTF, 3MF, COLLADA, FBX: docs/formats.md)");
    c->add_option("files", files_, "Mesh files")->required()->check(CLI::ExistingFile);
    c->add_option("--class", class_, "Leaf class of the meshes");
    c->add_option("--name", name_, "Name of the mesh (one file only; default: file name without extension)");
    return c;
  }
  int Run(const Context& ctx) override {
    if (!name_.empty() && files_.size() != 1) {
      std::fprintf(stderr, "shapedb: --name needs exactly one file\n");
      return 2;
    }
    Result<std::unique_ptr<Database>> db = OpenExisting(ctx);
    if (!db.ok()) return Fail(db.status());
    int rc = 0;
    for (std::size_t i = 0; i < files_.size(); ++i) {
      InsertOptions o;
      o.class_name = class_;
      o.name = name_;
      o.write.sync = i + 1 == files_.size();
      Result<MeshId> id = (*db)->InsertFile(files_[i], o);
      if (!id.ok()) {
        rc = Fail(id.status());
        continue;
      }
      Result<MeshInfo> info = (*db)->Get(*id);
      std::printf("inserted %s as id %llu (%llu vertices, %llu triangles",
                  info.ok() ? info->name.c_str() : files_[i].c_str(), static_cast<unsigned long long>(*id),
                  info.ok() ? static_cast<unsigned long long>(info->vertex_count) : 0ull,
                  info.ok() ? static_cast<unsigned long long>(info->triangle_count) : 0ull);
      if (info.ok() && info->dropped_degenerate) {
        std::printf(", %llu degenerate dropped", static_cast<unsigned long long>(info->dropped_degenerate));
      }
      std::printf(")\n");
    }
    // A mesh is a query target at once only where distinction is maintained.
    Result<DistinctionInfo> state = (*db)->GetDistinctionInfo();
    if (state.ok() && !state->maintained) {
      std::fprintf(stderr, "shapedb: warning: %s\n",
                   state->generation == 0
                       ? "the database has no distinction yet: meshes become query targets at its first build"
                       : "distinction is exact (built with --exact): inserted meshes are no query targets until "
                         "the next build (build --maintained makes every insert searchable at once)");
    }
    return rc;
  }

 private:
  std::vector<std::string> files_;
  std::string class_, name_;
};

class ImportCommand : public Command {
 public:
  CLI::App* Register(CLI::App& app) override {
    CLI::App* c = app.add_subcommand("import", "Import a classified collection: a .cla file and its model folder");
    c->add_option("cla", cla_, "Classification (.cla)")->required()->check(CLI::ExistingFile);
    c->add_option("model_dir", dir_, "Folder of models (db/<id/100>/m<id>/m<id>.off or m<id>.off)")
        ->required()
        ->check(CLI::ExistingDirectory);
    c->add_option("--threads", threads_, "Parser threads (0: all cores)");
    c->add_flag("--json", json_, "Print the report as JSON");
    return c;
  }
  int Run(const Context& ctx) override {
    Result<std::unique_ptr<Database>> db = OpenExisting(ctx);
    if (!db.ok()) return Fail(db.status());
    ProgressBar bar("importing");
    ImportOptions o;
    o.threads = threads_;
    o.progress = [&](std::uint64_t done, std::uint64_t total) {
      bar.Update(done, total);
      return true;
    };
    Result<ImportReport> r = (*db)->ImportCollection(cla_, dir_, o);
    bar.Finish();
    if (!r.ok()) return Fail(r.status());
    for (const auto& [model, error] : r->failures)
      std::fprintf(stderr, "shapedb: model %s: %s\n", model.c_str(), error.c_str());
    if (json_) {
      nlohmann::json failures = nlohmann::json::array();
      for (const auto& [model, error] : r->failures) failures.push_back({{"model", model}, {"error", error}});
      PrintJson({{"inserted", r->inserted}, {"skipped_existing", r->skipped_existing}, {"failures", failures}});
    } else {
      std::printf("imported %llu models (%llu already present, %zu failed)\n",
                  static_cast<unsigned long long>(r->inserted), static_cast<unsigned long long>(r->skipped_existing),
                  r->failures.size());
    }
    return r->failures.empty() ? 0 : 1;
  }

 private:
  std::string cla_, dir_;
  int threads_ = 0;
  bool json_ = false;
};

class RemoveCommand : public Command {
 public:
  CLI::App* Register(CLI::App& app) override {
    CLI::App* c = app.add_subcommand("remove", "Remove a mesh");
    c->add_option("id", id_, "Mesh id or name")->required();
    return c;
  }
  int Run(const Context& ctx) override {
    Result<std::unique_ptr<Database>> db = OpenExisting(ctx);
    if (!db.ok()) return Fail(db.status());
    Result<MeshId> id = ResolveMesh(**db, id_);
    if (!id.ok()) return Fail(id.status());
    WriteOptions w;
    w.sync = true;
    if (Status s = (*db)->Remove(*id, w); !s.ok()) return Fail(s);
    std::printf("removed mesh %llu\n", static_cast<unsigned long long>(*id));
    return 0;
  }

 private:
  std::string id_;
};

class SetClassCommand : public Command {
 public:
  CLI::App* Register(CLI::App& app) override {
    CLI::App* c = app.add_subcommand("set-class", "Change the class of a mesh (empty string: unclassify)");
    c->add_option("id", id_, "Mesh id or name")->required();
    c->add_option("class", class_, "New leaf class")->required();
    return c;
  }
  int Run(const Context& ctx) override {
    Result<std::unique_ptr<Database>> db = OpenExisting(ctx);
    if (!db.ok()) return Fail(db.status());
    Result<MeshId> id = ResolveMesh(**db, id_);
    if (!id.ok()) return Fail(id.status());
    WriteOptions w;
    w.sync = true;
    if (Status s = (*db)->SetClass(*id, class_, w); !s.ok()) return Fail(s);
    std::printf("mesh %llu is now in class '%s'\n", static_cast<unsigned long long>(*id), class_.c_str());
    return 0;
  }

 private:
  std::string id_, class_;
};

class ListCommand : public Command {
 public:
  CLI::App* Register(CLI::App& app) override {
    CLI::App* c = app.add_subcommand("list", "List the stored meshes");
    c->add_option("--class", class_, "Only meshes of this leaf class");
    c->add_flag("--json", json_, "Print a JSON array");
    return c;
  }
  int Run(const Context& ctx) override {
    Result<std::unique_ptr<Database>> db = OpenReader(ctx);
    if (!db.ok()) return Fail(db.status());
    Result<std::vector<MeshInfo>> all = (*db)->List();
    if (!all.ok()) return Fail(all.status());
    nlohmann::json out = nlohmann::json::array();
    if (!json_) std::printf("%8s  %-24s %-24s %10s %10s\n", "id", "name", "class", "vertices", "triangles");
    for (const MeshInfo& m : *all) {
      if (!class_.empty() && m.class_name != class_) continue;
      if (json_) {
        out.push_back(frontend::MeshJson(m));
      } else {
        std::printf("%8llu  %-24s %-24s %10llu %10llu\n", static_cast<unsigned long long>(m.id), m.name.c_str(),
                    m.class_name.empty() ? "-" : m.class_name.c_str(), static_cast<unsigned long long>(m.vertex_count),
                    static_cast<unsigned long long>(m.triangle_count));
      }
    }
    if (json_) PrintJson(out);
    return 0;
  }

 private:
  std::string class_;
  bool json_ = false;
};

class ShowCommand : public Command {
 public:
  CLI::App* Register(CLI::App& app) override {
    CLI::App* c = app.add_subcommand("show", "Show everything stored about a mesh");
    c->add_option("id", id_, "Mesh id or name")->required();
    c->add_flag("--json", json_, "Print JSON");
    return c;
  }
  int Run(const Context& ctx) override {
    Result<std::unique_ptr<Database>> db = OpenReader(ctx);
    if (!db.ok()) return Fail(db.status());
    Result<MeshId> id = ResolveMesh(**db, id_);
    if (!id.ok()) return Fail(id.status());
    Result<MeshInfo> m = (*db)->Get(*id);
    if (!m.ok()) return Fail(m.status());
    Result<std::vector<StorageItem>> storage = (*db)->MeshStorage(*id);
    if (!storage.ok()) return Fail(storage.status());
    std::uint64_t total = 0;
    for (const StorageItem& item : *storage) total += item.bytes;
    if (json_) {
      nlohmann::json j = frontend::MeshJson(*m);
      nlohmann::json st = nlohmann::json::object();
      for (const StorageItem& item : *storage) st[item.what] = item.bytes;
      st["total"] = total;
      j["storage_bytes"] = st;
      PrintJson(j);
      return 0;
    }
    const MeshStats& s = m->stats;
    std::printf("id           %llu\nname         %s\nclass        %s\nsource       %s (%s)\n",
                static_cast<unsigned long long>(m->id), m->name.c_str(),
                m->class_name.empty() ? "-" : m->class_name.c_str(), m->source_path.c_str(), m->source_format.c_str());
    std::printf("vertices     %llu\ntriangles    %llu (%llu degenerate dropped)\n",
                static_cast<unsigned long long>(m->vertex_count), static_cast<unsigned long long>(m->triangle_count),
                static_cast<unsigned long long>(m->dropped_degenerate));
    std::printf("area         %.6g\ncenter       %.6g %.6g %.6g\nradius       %.6g\n", s.area, s.center.x(),
                s.center.y(), s.center.z(), s.radius);
    for (int k = 0; k < 3; ++k) {
      std::printf("axis %d       %.4f %.4f %.4f  (variance %.6g)\n", k, s.axes(0, k), s.axes(1, k), s.axes(2, k),
                  s.axis_variances[k]);
    }
    std::printf("bbox         [%.6g %.6g %.6g] - [%.6g %.6g %.6g]\n", s.bbox_min.x(), s.bbox_min.y(), s.bbox_min.z(),
                s.bbox_max.x(), s.bbox_max.y(), s.bbox_max.z());
    std::printf("storage      %.1f KB:", static_cast<double>(total) / 1024.0);
    for (const StorageItem& item : *storage)
      std::printf(" %s %.1f KB", item.what.c_str(), static_cast<double>(item.bytes) / 1024.0);
    std::printf(" (before RocksDB compression)\n");
    return 0;
  }

 private:
  std::string id_;
  bool json_ = false;
};

class ClassesCommand : public Command {
 public:
  CLI::App* Register(CLI::App& app) override {
    CLI::App* c = app.add_subcommand("classes", "List the classes of the stored classification");
    c->add_option("--cla", cla_out_, "Also write the classification as a .cla file");
    c->add_flag("--json", json_, "Print a JSON array");
    return c;
  }
  int Run(const Context& ctx) override {
    Result<std::unique_ptr<Database>> db = OpenReader(ctx);
    if (!db.ok()) return Fail(db.status());
    Result<std::vector<ClassInfo>> classes = (*db)->Classes();
    if (!classes.ok()) return Fail(classes.status());
    if (!cla_out_.empty()) {
      Result<Classification> cla = (*db)->GetClassification();
      if (!cla.ok()) return Fail(cla.status());
      FILE* f = std::fopen(cla_out_.c_str(), "wb");
      const std::string text = FormatClassification(*cla);
      if (f == nullptr || std::fwrite(text.data(), 1, text.size(), f) != text.size() || std::fclose(f) != 0) {
        return Fail(Status::IOError(cla_out_ + ": cannot write"));
      }
    }
    if (json_) {
      PrintJson(frontend::ClassesJson(*classes));
      return 0;
    }
    for (const ClassInfo& c : *classes) {
      std::printf("%-28s %-20s %6llu\n", c.name.c_str(), c.parent.empty() ? "-" : c.parent.c_str(),
                  static_cast<unsigned long long>(c.member_count));
    }
    return 0;
  }

 private:
  std::string cla_out_;
  bool json_ = false;
};

class CheckCommand : public Command {
 public:
  CLI::App* Register(CLI::App& app) override {
    CLI::App* c = app.add_subcommand("check", "Verify every record and every cross-reference of the store");
    c->add_flag("--json", json_, "Print JSON");
    c->add_flag("--deep", deep_,
                "Also recompute distinction from scratch and compare every stored list, score, RTD and selection");
    return c;
  }
  int Run(const Context& ctx) override {
    Result<std::unique_ptr<Database>> db = OpenReader(ctx);
    if (!db.ok()) return Fail(db.status());
    CheckReport report;
    const Status s = deep_ ? (*db)->CheckDeep(&report) : (*db)->Check(&report);
    if (!s.ok() && !s.IsCorruption()) return Fail(s);
    if (json_) {
      PrintJson(frontend::CheckJson(s, report));
    } else if (s.ok()) {
      std::printf("ok: %llu meshes, %llu classes, %llu records verified\n",
                  static_cast<unsigned long long>(report.meshes), static_cast<unsigned long long>(report.classes),
                  static_cast<unsigned long long>(report.records));
    } else {
      for (const std::string& p : report.problems) std::printf("problem: %s\n", p.c_str());
    }
    return s.ok() ? 0 : 1;
  }

 private:
  bool json_ = false;
  bool deep_ = false;
};

class ExportCommand : public Command {
 public:
  CLI::App* Register(CLI::App& app) override {
    CLI::App* c = app.add_subcommand(
        "export", "Write a stored mesh to a file (.off .obj .ply .stl), or its distinction heat map");
    c->add_option("id", id_, "Mesh id or name")->required();
    c->add_option("file", file_, "Output file")->required();
    c->add_flag("--heatmap", heatmap_,
                "Write a binary PLY coloured by distinction per vertex (red distinctive, blue not)");
    c->add_option("--scale", scale_, "Scale of the heat map (default 1.0)");
    return c;
  }
  int Run(const Context& ctx) override {
    Result<std::unique_ptr<Database>> db = OpenReader(ctx);
    if (!db.ok()) return Fail(db.status());
    Result<MeshId> id = ResolveMesh(**db, id_);
    if (!id.ok()) return Fail(id.status());
    if (heatmap_) {
      const std::vector<double>& scales = (*db)->descriptor_config().scales;
      const auto it = std::find(scales.begin(), scales.end(), scale_);
      if (it == scales.end())
        return Fail(Status::InvalidArgument("the database has no scale " + std::to_string(scale_)));
      if (Status s = (*db)->ExportHeatmap(*id, static_cast<std::size_t>(it - scales.begin()), file_); !s.ok())
        return Fail(s);
      std::printf("wrote the distinction heat map of mesh %llu at scale %g to %s\n",
                  static_cast<unsigned long long>(*id), scale_, file_.c_str());
      return 0;
    }
    Result<Mesh> mesh = (*db)->GetGeometry(*id);
    if (!mesh.ok()) return Fail(mesh.status());
    if (Status s = WriteMeshFile(file_, *mesh); !s.ok()) return Fail(s);
    std::printf("wrote mesh %llu to %s\n", static_cast<unsigned long long>(*id), file_.c_str());
    return 0;
  }

 private:
  std::string id_, file_;
  bool heatmap_ = false;
  double scale_ = 1.0;
};

}  // namespace

std::vector<std::unique_ptr<Command>> MakeCommands() {
  std::vector<std::unique_ptr<Command>> c;
  c.push_back(std::make_unique<InitCommand>());
  c.push_back(std::make_unique<InsertCommand>());
  c.push_back(std::make_unique<ImportCommand>());
  c.push_back(std::make_unique<RemoveCommand>());
  c.push_back(std::make_unique<SetClassCommand>());
  c.push_back(std::make_unique<ListCommand>());
  c.push_back(std::make_unique<ShowCommand>());
  c.push_back(std::make_unique<ClassesCommand>());
  c.push_back(std::make_unique<CheckCommand>());
  c.push_back(std::make_unique<ExportCommand>());
  c.push_back(MakeDescribeCommand());
  c.push_back(MakeBuildCommand());
  c.push_back(MakeEvalCommand());
  c.push_back(MakeQueryCommand());
  c.push_back(MakeClassifyCommand());
  c.push_back(MakeSimplifyCommand());
  c.push_back(MakeIconCommand());
  c.push_back(MakeServeCommand());
  c.push_back(MakeDemoCommand());
  return c;
}

}  // namespace shapedb::cli
