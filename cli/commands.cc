// Store commands: init, insert, import, import-folder, remove, set-class, list, show, classes, check,
// export, info, backup, compact.
#include "cli/commands.h"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <filesystem>
#include <cstdio>
#include <iostream>
#include <optional>

#include "cli/flags.h"
#include "cli/progress.h"
#include "frontend/params.h"

namespace shapedb::cli {

bool& JsonMode() {
  static bool json = false;
  return json;
}

void AddJsonFlag(CLI::App* c, const std::string& what) { c->add_flag("--json", JsonMode(), what); }

int Fail(const Status& status) {
  if (JsonMode()) {
    std::cout << frontend::Dump(frontend::ErrorJson(status)) << "\n";
  } else {
    std::fprintf(stderr, "shapedb: error: %s\n", status.ToString().c_str());
  }
  return kExitFailure;
}

int UsageError(const std::string& message) {
  if (JsonMode()) {
    std::cout << frontend::Dump(frontend::ErrorJson(Status::InvalidArgument(message))) << "\n";
  } else {
    std::fprintf(stderr, "shapedb: error: %s\n", message.c_str());
  }
  return kExitUsage;
}

CLI::Validator AtLeast(int min) {
  return CLI::Validator(
      [min](std::string& text) -> std::string {
        long long v = 0;
        const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
        if (ec != std::errc() || end != text.data() + text.size()) return "'" + text + "' is not an integer";
        if (v < min) return "must be at least " + std::to_string(min) + ", not " + text;
        return "";
      },
      "INT>=" + std::to_string(min));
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
    CLI::App* c = app.add_subcommand("init", "Create an empty database (in a new or empty directory)");
    AddFlags(c, &descriptors_);
    AddJsonFlag(c);
    return c;
  }
  int Run(const Context& ctx) override {
    Options o;
    o.error_if_exists = true;
    o.descriptors = descriptors_;
    Result<std::unique_ptr<Database>> db = Database::Open(ctx.db, o);
    if (!db.ok()) return Fail(db.status());
    if (JsonMode()) {
      Result<nlohmann::json> info = frontend::DatabaseInfoJson(**db);
      if (!info.ok()) return Fail(info.status());
      PrintJson(*info);
    } else {
      std::printf("created an empty database in %s (%d points per mesh)\n", ctx.db.c_str(), descriptors_.points);
    }
    return kExitOk;
  }

 private:
  DescriptorOptions descriptors_;
};

// The warning of a write that leaves meshes out of queries until a build.
void WarnIfNotSearchable(const Database& db, nlohmann::json* json) {
  Result<DistinctionInfo> state = db.GetDistinctionInfo();
  if (!state.ok() || state->maintained) return;
  const char* warning =
      state->generation == 0
          ? "the database has no distinction yet: meshes become query targets at its first build"
          : "distinction is exact (built with --mode exact): inserted meshes are no query targets until the next build "
            "(build --mode maintained makes every insert searchable at once)";
  if (json) {
    (*json)["warning"] = warning;
  } else {
    std::fprintf(stderr, "shapedb: warning: %s\n", warning);
  }
}

class InsertCommand : public Command {
 public:
  CLI::App* Register(CLI::App& app) override {
    CLI::App* c = app.add_subcommand(
        "insert", "Insert mesh files (OFF, OBJ, PLY, STL; glTF, GLB, 3MF, COLLADA, FBX: docs/formats.md)");
    c->add_option("files", files_, "Mesh files")->required();
    AddFlags(c, &options_, {"source_path"});
    AddJsonFlag(c, "Print {\"inserted\": [...], \"failures\": [...]} as JSON");
    return c;
  }
  int Run(const Context& ctx) override {
    if (!options_.name.empty() && files_.size() != 1) return UsageError("--name needs exactly one file");
    Result<std::unique_ptr<Database>> db = OpenExisting(ctx);
    if (!db.ok()) return Fail(db.status());
    nlohmann::json inserted = nlohmann::json::array(), failures = nlohmann::json::array();
    int rc = kExitOk;
    for (std::size_t i = 0; i < files_.size(); ++i) {
      InsertOptions o = options_;
      // The last write syncs, so that everything the command reports is on stable storage.
      o.write.sync = o.write.sync || i + 1 == files_.size();
      Result<MeshId> id = (*db)->InsertFile(files_[i], o);
      if (!id.ok()) {
        rc = kExitFailure;
        if (JsonMode()) {
          failures.push_back(frontend::ToJson(ImportFailure{files_[i], id.status()}));
        } else {
          (void)Fail(id.status());
        }
        continue;
      }
      Result<MeshInfo> info = (*db)->Get(*id);
      if (!info.ok()) return Fail(info.status());
      if (JsonMode()) {
        nlohmann::json j = frontend::ToJson(*info);
        j["file"] = files_[i];
        inserted.push_back(j);
        continue;
      }
      std::printf("inserted %s as id %llu (%llu vertices, %llu triangles", info->name.c_str(),
                  static_cast<unsigned long long>(*id), static_cast<unsigned long long>(info->vertex_count),
                  static_cast<unsigned long long>(info->triangle_count));
      if (info->dropped_degenerate) {
        std::printf(", %llu degenerate dropped", static_cast<unsigned long long>(info->dropped_degenerate));
      }
      std::printf(")\n");
    }
    // A mesh is a query target at once only where distinction is maintained.
    if (JsonMode()) {
      nlohmann::json out = {{"inserted", inserted}, {"failures", failures}};
      WarnIfNotSearchable(**db, &out);
      PrintJson(out);
    } else {
      WarnIfNotSearchable(**db, nullptr);
    }
    return rc;
  }

 private:
  std::vector<std::string> files_;
  InsertOptions options_;
};

// Shared by import and import-folder: a progress bar (not under --json), the report printed.
int PrintImport(const Result<ImportReport>& r, const char* what) {
  if (!r.ok()) return Fail(r.status());
  if (JsonMode()) {
    PrintJson(frontend::ToJson(*r));
  } else {
    for (const ImportFailure& f : r->failures) {
      std::fprintf(stderr, "shapedb: %s: %s\n", f.source.c_str(), f.error.ToString().c_str());
    }
    std::printf("imported %llu %s (%llu already present, %zu failed)\n", static_cast<unsigned long long>(r->inserted),
                what, static_cast<unsigned long long>(r->skipped_existing), r->failures.size());
    if (r->bases_fitted_on > 0) {
      std::printf("PCA bases fitted on %llu of them: every mesh is compressed, the build describes none again\n",
                  static_cast<unsigned long long>(r->bases_fitted_on));
    }
  }
  return r->failures.empty() ? kExitOk : kExitFailure;
}

// The options with a progress bar that `bar` draws (none under --json).
ImportOptions WithBar(ImportOptions o, ProgressBar* bar) {
  if (!JsonMode()) {
    o.progress = [bar](std::uint64_t done, std::uint64_t total) {
      bar->Update(done, total);
      return true;
    };
  }
  return o;
}

class ImportCommand : public Command {
 public:
  CLI::App* Register(CLI::App& app) override {
    CLI::App* c = app.add_subcommand("import", "Import a classified collection: a .cla file and its model folder");
    c->add_option("cla", cla_, "Classification (.cla)")->required();
    c->add_option("model_dir", dir_, "Folder of models (db/<id/100>/m<id>/m<id>.off or m<id>.off)")->required();
    AddFlags(c, &options_);
    AddJsonFlag(c, "Print the report as JSON");
    return c;
  }
  int Run(const Context& ctx) override {
    Result<std::unique_ptr<Database>> db = OpenExisting(ctx);
    if (!db.ok()) return Fail(db.status());
    ProgressBar bar("importing");
    Result<ImportReport> r = (*db)->ImportCollection(cla_, dir_, WithBar(options_, &bar));
    bar.Finish();
    return PrintImport(r, "models");
  }

 private:
  std::string cla_, dir_;
  ImportOptions options_;
};

class ImportFolderCommand : public Command {
 public:
  CLI::App* Register(CLI::App& app) override {
    CLI::App* c = app.add_subcommand("import-folder",
                                     "Insert every mesh file under a folder and its subfolders (named by file), "
                                     "unclassified or classed by their folders");
    c->add_option("folder", dir_, "Folder of mesh files")->required();
    AddFlags(c, &options_);
    AddJsonFlag(c, "Print the report as JSON");
    return c;
  }
  int Run(const Context& ctx) override {
    Result<std::unique_ptr<Database>> db = OpenExisting(ctx);
    if (!db.ok()) return Fail(db.status());
    ProgressBar bar("importing");
    ImportFolderOptions o = options_;
    o.import = WithBar(o.import, &bar);
    Result<ImportReport> r = (*db)->ImportFolder(dir_, o);
    bar.Finish();
    return PrintImport(r, "files");
  }

 private:
  std::string dir_;
  ImportFolderOptions options_;
};

class ImportClassificationCommand : public Command {
 public:
  CLI::App* Register(CLI::App& app) override {
    CLI::App* c = app.add_subcommand(
        "import-classification",
        "Classify stored meshes from a .cla file (models named by mesh name or id), merged into the stored classes");
    c->add_option("cla", cla_, "Classification (.cla): model X names the mesh called X or mX, or with id X")
        ->required();
    AddFlags(c, &options_);
    AddJsonFlag(c, "Print the report as JSON");
    return c;
  }
  int Run(const Context& ctx) override {
    Result<std::unique_ptr<Database>> db = OpenExisting(ctx);
    if (!db.ok()) return Fail(db.status());
    Result<Classification> cla = ReadClassificationFile(cla_);
    if (!cla.ok()) return Fail(cla.status());
    ImportClassificationOptions o = options_;
    o.write.sync = true;
    Result<ClassificationReport> r = (*db)->ImportClassification(*cla, o);
    if (!r.ok()) return Fail(r.status());
    if (JsonMode()) {
      PrintJson(frontend::ToJson(*r));
      return kExitOk;
    }
    std::printf("%llu meshes classified, %llu unclassified; %llu changed class; %zu classes created\n",
                static_cast<unsigned long long>(r->classified), static_cast<unsigned long long>(r->unclassified),
                static_cast<unsigned long long>(r->reclassified), r->created_classes.size());
    if (r->reclassified > 0) std::printf("distinction is stale until the next build\n");
    return kExitOk;
  }

 private:
  std::string cla_;
  ImportClassificationOptions options_;
};

class RemoveCommand : public Command {
 public:
  CLI::App* Register(CLI::App& app) override {
    CLI::App* c = app.add_subcommand("remove", "Remove a mesh");
    c->add_option("id", id_, "Mesh id or name")->required();
    AddJsonFlag(c);
    return c;
  }
  int Run(const Context& ctx) override {
    Result<std::unique_ptr<Database>> db = OpenExisting(ctx);
    if (!db.ok()) return Fail(db.status());
    Result<MeshId> id = ResolveMesh(**db, id_);
    if (!id.ok()) return Fail(id.status());
    Result<MeshInfo> info = (*db)->Get(*id);
    if (!info.ok()) return Fail(info.status());
    WriteOptions w;
    w.sync = true;
    if (Status s = (*db)->Remove(*id, w); !s.ok()) return Fail(s);
    if (JsonMode()) {
      PrintJson({{"removed", frontend::MeshSummaryJson(*info)}});
    } else {
      std::printf("removed mesh %llu (%s)\n", static_cast<unsigned long long>(*id), info->name.c_str());
    }
    return kExitOk;
  }

 private:
  std::string id_;
};

class SetClassCommand : public Command {
 public:
  CLI::App* Register(CLI::App& app) override {
    CLI::App* c = app.add_subcommand("set-class", "Change the class of a mesh (an empty class unclassifies it)");
    c->add_option("id", id_, "Mesh id or name")->required();
    c->add_option("class", class_, "New leaf class (an existing class unless --create-class; \"\" unclassifies)")
        ->required();
    AddFlags(c, &options_);
    AddJsonFlag(c);
    return c;
  }
  int Run(const Context& ctx) override {
    Result<std::unique_ptr<Database>> db = OpenExisting(ctx);
    if (!db.ok()) return Fail(db.status());
    Result<MeshId> id = ResolveMesh(**db, id_);
    if (!id.ok()) return Fail(id.status());
    SetClassOptions o = options_;
    o.write.sync = true;
    if (Status s = (*db)->SetClass(*id, class_, o); !s.ok()) return Fail(s);
    Result<MeshInfo> info = (*db)->Get(*id);
    if (!info.ok()) return Fail(info.status());
    if (JsonMode()) {
      PrintJson(frontend::MeshSummaryJson(*info));
    } else if (class_.empty()) {
      std::printf("mesh %llu is now unclassified\n", static_cast<unsigned long long>(*id));
    } else {
      std::printf("mesh %llu is now in class '%s'\n", static_cast<unsigned long long>(*id), class_.c_str());
    }
    return kExitOk;
  }

 private:
  std::string id_, class_;
  SetClassOptions options_;
};

class ListCommand : public Command {
 public:
  CLI::App* Register(CLI::App& app) override {
    CLI::App* c = app.add_subcommand("list", "List the stored meshes");
    AddFlags(c, &options_);
    AddJsonFlag(c, "Print a JSON array");
    return c;
  }
  int Run(const Context& ctx) override {
    Result<std::unique_ptr<Database>> db = OpenReader(ctx);
    if (!db.ok()) return Fail(db.status());
    Result<std::vector<MeshInfo>> meshes = (*db)->List(options_);
    if (!meshes.ok()) return Fail(meshes.status());
    if (JsonMode()) {
      PrintJson(frontend::ToJson(*meshes));
      return kExitOk;
    }
    std::printf("%8s  %-24s %-24s %10s %10s\n", "id", "name", "class", "vertices", "triangles");
    for (const MeshInfo& m : *meshes) {
      std::printf("%8llu  %-24s %-24s %10llu %10llu\n", static_cast<unsigned long long>(m.id), m.name.c_str(),
                  m.class_name.empty() ? "-" : m.class_name.c_str(), static_cast<unsigned long long>(m.vertex_count),
                  static_cast<unsigned long long>(m.triangle_count));
    }
    return kExitOk;
  }

 private:
  ListOptions options_;
};

class ShowCommand : public Command {
 public:
  CLI::App* Register(CLI::App& app) override {
    CLI::App* c = app.add_subcommand(
        "show", "Show what is stored about a mesh: its record, statistics, distinction, selected features, storage");
    c->add_option("id", id_, "Mesh id or name")->required();
    AddJsonFlag(c);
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
    // No distinction before a build (or for a mesh an exact build has not seen yet).
    Result<MeshDistinction> distinction = (*db)->GetDistinction(*id);
    if (!distinction.ok() && !distinction.status().IsNotFound()) return Fail(distinction.status());
    std::uint64_t total = 0;
    for (const StorageItem& item : *storage) total += item.bytes;
    if (JsonMode()) {
      nlohmann::json j = frontend::ToJson(*m);
      j["distinction"] = distinction.ok() ? frontend::MeshDistinctionSummaryJson(*distinction) : nlohmann::json(nullptr);
      nlohmann::json st = nlohmann::json::object();
      for (const StorageItem& item : *storage) st[item.what] = item.bytes;
      st["total"] = total;
      j["storage_bytes"] = st;
      PrintJson(j);
      return kExitOk;
    }
    const MeshStats& s = m->stats;
    std::printf("id           %llu\nname         %s\nclass        %s\nsource       %s (%s)\n",
                static_cast<unsigned long long>(m->id), m->name.c_str(),
                m->class_name.empty() ? "-" : m->class_name.c_str(),
                m->source_path.empty() ? "-" : m->source_path.c_str(), m->source_format.c_str());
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
    if (!distinction.ok()) {
      std::printf("distinction  none yet (run build)\n");
    } else {
      const nlohmann::json d = frontend::MeshDistinctionSummaryJson(*distinction);
      // Where it differs from the mesh's class: predicted at the build, or a pseudo-class.
      if (distinction->distinction_class != m->class_name) {
        std::printf("measured as  %s\n", distinction->distinction_class.empty()
                                              ? "- (not scored: its features selected least likely first)"
                                              : (distinction->distinction_class +
                                                 (m->class_name.empty() ? " (predicted at the build)" : ""))
                                                    .c_str());
      }
      for (const nlohmann::json& sc : d["scales"]) {
        const auto number = [](const nlohmann::json& v) { return v.is_null() ? std::string("-") : std::to_string(v.get<double>()); };
        std::string selected;
        for (const nlohmann::json& p : sc["selected"]) selected += (selected.empty() ? "" : " ") + std::to_string(p.get<int>());
        std::printf("scale %-6g mean distinction %s, mean predicted %s, selected features%s: %s\n",
                    sc["scale"].get<double>(), number(sc["mean_distinction"]).c_str(),
                    number(sc["mean_predicted"]).c_str(),
                    sc["selected_by_prediction"].get<bool>() ? " (by prediction)" : "",
                    selected.empty() ? "none" : selected.c_str());
      }
    }
    std::printf("storage      %.1f KB:", static_cast<double>(total) / 1024.0);
    for (const StorageItem& item : *storage)
      std::printf(" %s %.1f KB", item.what.c_str(), static_cast<double>(item.bytes) / 1024.0);
    std::printf(" (before RocksDB compression)\n");
    return kExitOk;
  }

 private:
  std::string id_;
};

class ClassesCommand : public Command {
 public:
  CLI::App* Register(CLI::App& app) override {
    CLI::App* c = app.add_subcommand("classes", "List the classes of the stored classification");
    c->add_option("--cla", cla_out_, "Also write the classification as a .cla file");
    AddJsonFlag(c, "Print a JSON array");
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
      const bool written = f != nullptr && std::fwrite(text.data(), 1, text.size(), f) == text.size();
      if (f != nullptr && std::fclose(f) != 0) return Fail(Status::IOError(cla_out_ + ": cannot write"));
      if (!written) return Fail(Status::IOError(cla_out_ + ": cannot write"));
    }
    if (JsonMode()) {
      PrintJson(frontend::ToJson(*classes));
      return kExitOk;
    }
    std::printf("%-28s %-20s %8s\n", "class", "parent", "members");
    for (const ClassInfo& c : *classes) {
      std::printf("%-28s %-20s %8llu\n", c.name.c_str(), c.parent.empty() ? "-" : c.parent.c_str(),
                  static_cast<unsigned long long>(c.member_count));
    }
    return kExitOk;
  }

 private:
  std::string cla_out_;
};

class CheckCommand : public Command {
 public:
  CLI::App* Register(CLI::App& app) override {
    CLI::App* c = app.add_subcommand("check", "Verify every record and every cross-reference of the store");
    AddJsonFlag(c);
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
    if (JsonMode()) {
      PrintJson(frontend::CheckJson(s, report));
    } else if (s.ok()) {
      std::printf("ok: %llu meshes, %llu classes, %llu records verified",
                  static_cast<unsigned long long>(report.meshes), static_cast<unsigned long long>(report.classes),
                  static_cast<unsigned long long>(report.records));
      if (report.deep && report.deep_recomputed) {
        std::printf("; distinction recomputed from scratch, %llu records equal",
                    static_cast<unsigned long long>(report.deep_records));
        if (report.lists_sampled > 0) {
          std::printf(" (from the stored approximate lists; %llu of them sampled, recall@R %.3f against exact)",
                      static_cast<unsigned long long>(report.lists_sampled), report.list_recall);
        }
      } else if (report.deep) {
        std::printf("; distinction not recomputed (none current: run build)");
      }
      std::printf("\n");
    } else {
      for (const std::string& p : report.problems) std::printf("problem: %s\n", p.c_str());
    }
    return s.ok() ? kExitOk : kExitFailure;
  }

 private:
  bool deep_ = false;
};

class ExportCommand : public Command {
 public:
  CLI::App* Register(CLI::App& app) override {
    CLI::App* c = app.add_subcommand(
        "export", "Write a stored mesh to a file (.off .obj .ply .stl), or its distinction heat map (.ply)");
    c->add_option("id", id_, "Mesh id or name")->required();
    c->add_option("file", file_, "Output file")->required();
    c->add_flag("--heatmap", heatmap_,
                "Write a binary PLY coloured by distinction per vertex (red distinctive, blue not); the file must "
                "end in .ply");
    c->add_option("--scale", scale_, kScaleHelp);
    AddJsonFlag(c);
    return c;
  }
  int Run(const Context& ctx) override {
    std::string ext = std::filesystem::path(file_).extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char ch) { return static_cast<char>(std::tolower(ch)); });
    if (heatmap_ && ext != ".ply") return UsageError("a heat map is written as PLY: give a file ending in .ply");
    Result<std::unique_ptr<Database>> db = OpenReader(ctx);
    if (!db.ok()) return Fail(db.status());
    Result<MeshId> id = ResolveMesh(**db, id_);
    if (!id.ok()) return Fail(id.status());
    const double scale = scale_.value_or(DefaultDisplayScale((*db)->descriptor_config().scales));
    if (heatmap_) {
      if (Status s = (*db)->ExportHeatmap(*id, scale, file_); !s.ok()) return Fail(s);
    } else {
      Result<Mesh> mesh = (*db)->GetGeometry(*id);
      if (!mesh.ok()) return Fail(mesh.status());
      if (Status s = WriteMeshFile(file_, *mesh); !s.ok()) return Fail(s);
    }
    if (JsonMode()) {
      nlohmann::json j = {{"id", *id}, {"file", file_}, {"heatmap", heatmap_}};
      if (heatmap_) j["scale"] = scale;
      PrintJson(j);
    } else if (heatmap_) {
      std::printf("wrote the distinction heat map of mesh %llu at scale %g to %s\n",
                  static_cast<unsigned long long>(*id), scale, file_.c_str());
    } else {
      std::printf("wrote mesh %llu to %s\n", static_cast<unsigned long long>(*id), file_.c_str());
    }
    return kExitOk;
  }

 private:
  std::string id_, file_;
  bool heatmap_ = false;
  std::optional<double> scale_;
};

class InfoCommand : public Command {
 public:
  CLI::App* Register(CLI::App& app) override {
    CLI::App* c = app.add_subcommand(
        "info", "Show the state of the database: counts, descriptor configuration, PCA, distinction, disk use");
    AddJsonFlag(c);
    return c;
  }
  int Run(const Context& ctx) override {
    Result<std::unique_ptr<Database>> db = OpenReader(ctx);
    if (!db.ok()) return Fail(db.status());
    Result<nlohmann::json> info = frontend::DatabaseInfoJson(**db);
    if (!info.ok()) return Fail(info.status());
    if (JsonMode()) {
      PrintJson(*info);
      return kExitOk;
    }
    const nlohmann::json& j = *info;
    const nlohmann::json& d = j["descriptors"];
    const nlohmann::json& dist = j["distinction"];
    std::string scales, types;
    for (const auto& s : d["scales"]) scales += (scales.empty() ? "" : " ") + frontend::Dump(s);
    for (const char* t : {"sd", "hsd", "fsd"}) {
      if (d[t].get<bool>()) types += (types.empty() ? "" : " ") + std::string(t);
    }
    std::printf("database     %s (shapedb %s)\n", j["path"].get<std::string>().c_str(),
                j["version"].get<std::string>().c_str());
    std::printf("meshes       %llu (%llu classified, %llu classes)\n", j["meshes"].get<unsigned long long>(),
                j["classified"].get<unsigned long long>(), j["classes"].get<unsigned long long>());
    std::printf("descriptors  %d points, scales %s, %s, frame %s, seed %llu\n", d["points"].get<int>(), scales.c_str(),
                types.c_str(), d["frame"].get<std::string>().c_str(), d["seed"].get<unsigned long long>());
    std::printf("pca          %s\n", j["pca"]["generation"].get<std::uint64_t>() == 0
                                         ? "none yet (run build)"
                                         : (std::string("generation ") + frontend::Dump(j["pca"]["generation"]) +
                                            (j["pca"]["complete"].get<bool>() ? ", complete" : ", incomplete (run build)"))
                                               .c_str());
    if (dist["generation"].get<std::uint64_t>() == 0) {
      std::printf("distinction  none yet (run build)\n");
    } else {
      const int r = dist["truncation"].get<int>();
      std::printf("distinction  generation %s, %s on %s, %s, %s, metric %s, %llu classified meshes\n",
                  frontend::Dump(dist["generation"]).c_str(),
                  dist["maintained"].get<bool>() ? "maintained" : "exact",
                  dist["descriptor"].get<std::string>().c_str(),
                  r == 0 ? "full lists"
                  : dist["approximate_lists"].get<bool>()
                      ? ("R = " + std::to_string(r) + ", lists approximate (HNSW)").c_str()
                      : ("R = " + std::to_string(r)).c_str(),
                  dist["complete"].get<bool>() ? "current" : "stale (run build)",
                  dist["metric"].get<std::string>().c_str(), dist["classified_meshes"].get<unsigned long long>());
      // Which labels the distinction was measured against.
      const auto classified_now = j["classified"].get<unsigned long long>();
      if (dist["unsupervised"].get<bool>()) {
        std::printf("labels       none at the build: unsupervised, against %llu pseudo-classes of global shape%s\n",
                    dist["pseudo_classes"].get<unsigned long long>(),
                    classified_now >= 2 ? " (meshes are classified now: build to use their classes)" : "");
      } else {
        const auto classified_then = dist["classified_meshes"].get<unsigned long long>();
        const auto predicted = dist["predicted_classes"].get<unsigned long long>();
        const bool partly = classified_then < j["meshes"].get<unsigned long long>();
        const std::string others =
            predicted > 0 ? ", " + std::to_string(predicted) +
                                " unclassified ones against the class their lists predicted at the build" +
                                (classified_then + predicted < j["meshes"].get<unsigned long long>()
                                     ? ", the rest selecting their least likely features"
                                     : "")
            : partly ? ", the others in the lists unscored, selecting their least likely features"
                     : "";
        std::printf("labels       %s: against the classes of %llu meshes%s\n", partly ? "partly labeled" : "labeled",
                    classified_then, others.c_str());
      }
    }
    std::printf("disk         %.1f MB\n", static_cast<double>(j["disk_bytes"].get<std::uint64_t>()) / (1024.0 * 1024.0));
    return kExitOk;
  }
};

class BackupCommand : public Command {
 public:
  CLI::App* Register(CLI::App& app) override {
    CLI::App* c = app.add_subcommand(
        "backup", "Write a consistent copy of the database into a new directory while readers go on");
    c->add_option("dir", dir_, "New directory for the copy (must not exist)")->required();
    AddJsonFlag(c);
    return c;
  }
  int Run(const Context& ctx) override {
    Result<std::unique_ptr<Database>> db = OpenExisting(ctx);
    if (!db.ok()) return Fail(db.status());
    if (Status s = (*db)->Backup(dir_); !s.ok()) return Fail(s);
    if (JsonMode()) {
      PrintJson({{"backup", dir_}});
    } else {
      std::printf("backed up %s to %s\n", ctx.db.c_str(), dir_.c_str());
    }
    return kExitOk;
  }

 private:
  std::string dir_;
};

class CompactCommand : public Command {
 public:
  CLI::App* Register(CLI::App& app) override {
    CLI::App* c = app.add_subcommand("compact", "Compact the store, reclaiming the space of removed records");
    AddJsonFlag(c);
    return c;
  }
  int Run(const Context& ctx) override {
    Result<std::unique_ptr<Database>> db = OpenExisting(ctx);
    if (!db.ok()) return Fail(db.status());
    const std::uint64_t before = frontend::DirectoryBytes(ctx.db);
    if (Status s = (*db)->Compact(); !s.ok()) return Fail(s);
    const std::uint64_t after = frontend::DirectoryBytes(ctx.db);
    if (JsonMode()) {
      PrintJson({{"disk_bytes_before", before}, {"disk_bytes_after", after}});
    } else {
      std::printf("compacted %s: %.1f MB -> %.1f MB on disk\n", ctx.db.c_str(),
                  static_cast<double>(before) / (1024.0 * 1024.0), static_cast<double>(after) / (1024.0 * 1024.0));
    }
    return kExitOk;
  }
};

}  // namespace

std::vector<std::unique_ptr<Command>> MakeCommands() {
  std::vector<std::unique_ptr<Command>> c;
  c.push_back(std::make_unique<InitCommand>());
  c.push_back(std::make_unique<InsertCommand>());
  c.push_back(std::make_unique<ImportCommand>());
  c.push_back(std::make_unique<ImportFolderCommand>());
  c.push_back(std::make_unique<ImportClassificationCommand>());
  c.push_back(std::make_unique<RemoveCommand>());
  c.push_back(std::make_unique<SetClassCommand>());
  c.push_back(std::make_unique<ListCommand>());
  c.push_back(std::make_unique<ShowCommand>());
  c.push_back(std::make_unique<ClassesCommand>());
  c.push_back(std::make_unique<CheckCommand>());
  c.push_back(std::make_unique<ExportCommand>());
  c.push_back(std::make_unique<InfoCommand>());
  c.push_back(std::make_unique<BackupCommand>());
  c.push_back(std::make_unique<CompactCommand>());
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
