// Store commands: init, insert, import, import-folder, remove, set-class, list, show, classes, check,
// export, info, backup, compact.
#include "cli/commands.h"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <filesystem>
#include <cstdio>
#include <iostream>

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

void DistinctionFlags::Register(CLI::App* c, const std::string& group) {
  registered_.clear();
  registered_.push_back(c->add_option("--metric", options.distinction_metric, "Distinction metric")
      ->check(CLI::IsMember(DistinctionMetricNames()))
      ->capture_default_str());
  registered_.push_back(c->add_option("--max-features", options.max_features, "Selected features per mesh and scale (0: as the spacing allows)")
      ->check(AtLeast(0))
      ->capture_default_str());
  registered_.push_back(c->add_option("--min-length", options.min_length,
                "Spacing of the selected features, as a multiple of the mesh's mean distance to its centre")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str());
  registered_.push_back(c->add_option("--truncation", options.truncation,
                "Score only the first R meshes of each retrieval list (default: the database's R when its mode is "
                "kept, 128 when maintained, the full lists when exact)")
                             ->check(AtLeast(0)));
  CLI::Option* m = c->add_flag("--maintained", maintained,
                               "Keep R-truncated distinction exact through every later insert, remove and "
                               "reclassification, so every mesh is a query target from its insert on (the mode of a "
                               "first build)");
  registered_.push_back(m);
  registered_.push_back(
      c->add_flag("--exact", exact, "Exact batch distinction over full lists; later writes mark it stale until the next build")
          ->excludes(m));
  registered_.push_back(
      c->add_option("--descriptor", descriptor, frontend::BuildDescriptorHelp())
          ->check(CLI::IsMember(frontend::kBuildDescriptorNames)));
  if (!group.empty()) {
    for (CLI::Option* o : registered_) o->group(group);
  }
}

bool DistinctionFlags::Given() const {
  return std::any_of(registered_.begin(), registered_.end(), [](const CLI::Option* o) { return o->count() > 0; });
}

BuildOptions DistinctionFlags::Get() const {
  BuildOptions o = options;
  o.mode = maintained ? BuildMode::kMaintained : exact ? BuildMode::kExact : BuildMode::kKeep;
  o.descriptor = frontend::BuildDescriptorOf(descriptor);
  return o;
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

namespace {

// The classes a write may put a mesh in: existing ones, or (with --create-class) a new one.
Status CheckClassExists(const Database& db, const std::string& class_name, bool create) {
  if (class_name.empty() || create) return Status::OK();
  SHAPEDB_ASSIGN_OR_RETURN(const std::vector<ClassInfo> classes, db.Classes());
  for (const ClassInfo& c : classes) {
    if (c.name == class_name) return Status::OK();
  }
  return Status::NotFound("no class '" + class_name +
                          "' (see 'shapedb classes'; --create-class creates it at the top level)");
}

}  // namespace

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
    c->add_option("--points", points_, "Sample points per mesh (16 to 4096)")->check(CLI::Range(16, 4096));
    c->add_option("--scale", scales_, "Region radius as a multiple of R (repeatable; default 0.25 0.5 1 2)");
    c->add_option("--seed", seed_, "Sampling seed");
    c->add_option("--frame", frame_, "Axes of the spherical grids: principal-axes or grid (the file's own)")
        ->check(CLI::IsMember({"principal-axes", "grid"}));
    AddJsonFlag(c);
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
    if (JsonMode()) {
      Result<nlohmann::json> info = frontend::DatabaseInfoJson(**db);
      if (!info.ok()) return Fail(info.status());
      PrintJson(*info);
    } else {
      std::printf("created an empty database in %s (%d points per mesh)\n", ctx.db.c_str(), points_);
    }
    return kExitOk;
  }

 private:
  int points_ = 128;
  std::vector<double> scales_;
  std::uint64_t seed_ = 0;
  std::string frame_ = "principal-axes";
};

// The warning of a write that leaves meshes out of queries until a build.
void WarnIfNotSearchable(const Database& db, nlohmann::json* json) {
  Result<DistinctionInfo> state = db.GetDistinctionInfo();
  if (!state.ok() || state->maintained) return;
  const char* warning =
      state->generation == 0
          ? "the database has no distinction yet: meshes become query targets at its first build"
          : "distinction is exact (built with --exact): inserted meshes are no query targets until the next build "
            "(build --maintained makes every insert searchable at once)";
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
    c->add_option("--class", class_, "Leaf class of the meshes (an existing class unless --create-class)");
    c->add_flag("--create-class", create_class_, "Create the class at the top level if it does not exist");
    c->add_option("--name", name_, "Name of the mesh (one file only; default: file name without extension)");
    AddJsonFlag(c, "Print {\"inserted\": [...], \"failures\": [...]} as JSON");
    return c;
  }
  int Run(const Context& ctx) override {
    if (!name_.empty() && files_.size() != 1) return UsageError("--name needs exactly one file");
    Result<std::unique_ptr<Database>> db = OpenExisting(ctx);
    if (!db.ok()) return Fail(db.status());
    if (Status s = CheckClassExists(**db, class_, create_class_); !s.ok()) return Fail(s);
    nlohmann::json inserted = nlohmann::json::array(), failures = nlohmann::json::array();
    int rc = kExitOk;
    for (std::size_t i = 0; i < files_.size(); ++i) {
      InsertOptions o;
      o.class_name = class_;
      o.name = name_;
      o.write.sync = i + 1 == files_.size();
      Result<MeshId> id = (*db)->InsertFile(files_[i], o);
      if (!id.ok()) {
        rc = kExitFailure;
        if (JsonMode()) {
          failures.push_back({{"file", files_[i]}, {"error", frontend::ErrorJson(id.status())["error"]}});
        } else {
          (void)Fail(id.status());
        }
        continue;
      }
      Result<MeshInfo> info = (*db)->Get(*id);
      if (!info.ok()) return Fail(info.status());
      if (JsonMode()) {
        nlohmann::json j = frontend::MeshSummaryJson(*info);
        j["file"] = files_[i];
        j["vertices"] = info->vertex_count;
        j["triangles"] = info->triangle_count;
        j["dropped_degenerate"] = info->dropped_degenerate;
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
  std::string class_, name_;
  bool create_class_ = false;
};

// Shared by import and import-folder: a progress bar (not under --json), the report printed.
int PrintImport(const Result<ImportReport>& r, const char* key, const char* what) {
  if (!r.ok()) return Fail(r.status());
  if (JsonMode()) {
    PrintJson(frontend::ImportReportJson(*r, key));
  } else {
    for (const auto& [item, error] : r->failures) std::fprintf(stderr, "shapedb: %s %s: %s\n", key, item.c_str(), error.c_str());
    std::printf("imported %llu %s (%llu already present, %zu failed)\n", static_cast<unsigned long long>(r->inserted),
                what, static_cast<unsigned long long>(r->skipped_existing), r->failures.size());
  }
  return r->failures.empty() ? kExitOk : kExitFailure;
}

ImportOptions ImportOptionsWithBar(int threads, ProgressBar* bar) {
  ImportOptions o;
  o.threads = threads;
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
    c->add_option("--threads", threads_, "Parser threads (0: all cores)")->check(CLI::Range(0, 1024));
    AddJsonFlag(c, "Print the report as JSON");
    return c;
  }
  int Run(const Context& ctx) override {
    Result<std::unique_ptr<Database>> db = OpenExisting(ctx);
    if (!db.ok()) return Fail(db.status());
    ProgressBar bar("importing");
    Result<ImportReport> r = (*db)->ImportCollection(cla_, dir_, ImportOptionsWithBar(threads_, &bar));
    bar.Finish();
    return PrintImport(r, "model", "models");
  }

 private:
  std::string cla_, dir_;
  int threads_ = 0;
};

class ImportFolderCommand : public Command {
 public:
  CLI::App* Register(CLI::App& app) override {
    CLI::App* c = app.add_subcommand(
        "import-folder", "Insert every mesh file under a folder and its subfolders, unclassified (named by file)");
    c->add_option("folder", dir_, "Folder of mesh files")->required();
    c->add_option("--threads", threads_, "Parser threads (0: all cores)")->check(CLI::Range(0, 1024));
    AddJsonFlag(c, "Print the report as JSON");
    return c;
  }
  int Run(const Context& ctx) override {
    Result<std::unique_ptr<Database>> db = OpenExisting(ctx);
    if (!db.ok()) return Fail(db.status());
    ProgressBar bar("importing");
    Result<ImportReport> r = (*db)->ImportFolder(dir_, ImportOptionsWithBar(threads_, &bar));
    bar.Finish();
    return PrintImport(r, "file", "files");
  }

 private:
  std::string dir_;
  int threads_ = 0;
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
    c->add_flag("--create-class", create_class_, "Create the class at the top level if it does not exist");
    AddJsonFlag(c);
    return c;
  }
  int Run(const Context& ctx) override {
    Result<std::unique_ptr<Database>> db = OpenExisting(ctx);
    if (!db.ok()) return Fail(db.status());
    Result<MeshId> id = ResolveMesh(**db, id_);
    if (!id.ok()) return Fail(id.status());
    if (Status s = CheckClassExists(**db, class_, create_class_); !s.ok()) return Fail(s);
    WriteOptions w;
    w.sync = true;
    if (Status s = (*db)->SetClass(*id, class_, w); !s.ok()) return Fail(s);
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
  bool create_class_ = false;
};

class ListCommand : public Command {
 public:
  CLI::App* Register(CLI::App& app) override {
    CLI::App* c = app.add_subcommand("list", "List the stored meshes");
    c->add_option("--class", class_, "Only meshes of this class or of any class below it");
    AddJsonFlag(c, "Print a JSON array");
    return c;
  }
  int Run(const Context& ctx) override {
    Result<std::unique_ptr<Database>> db = OpenReader(ctx);
    if (!db.ok()) return Fail(db.status());
    std::vector<std::string> wanted;
    if (!class_.empty()) {
      Result<std::vector<ClassInfo>> classes = (*db)->Classes();
      if (!classes.ok()) return Fail(classes.status());
      Result<std::vector<std::string>> subtree = ClassSubtree(*classes, class_);
      if (!subtree.ok()) return Fail(subtree.status());
      wanted = std::move(subtree).value();
    }
    Result<std::vector<MeshInfo>> all = (*db)->List();
    if (!all.ok()) return Fail(all.status());
    nlohmann::json out = nlohmann::json::array();
    if (!JsonMode()) std::printf("%8s  %-24s %-24s %10s %10s\n", "id", "name", "class", "vertices", "triangles");
    for (const MeshInfo& m : *all) {
      if (!class_.empty() && std::find(wanted.begin(), wanted.end(), m.class_name) == wanted.end()) continue;
      if (JsonMode()) {
        out.push_back(frontend::MeshJson(m));
      } else {
        std::printf("%8llu  %-24s %-24s %10llu %10llu\n", static_cast<unsigned long long>(m.id), m.name.c_str(),
                    m.class_name.empty() ? "-" : m.class_name.c_str(), static_cast<unsigned long long>(m.vertex_count),
                    static_cast<unsigned long long>(m.triangle_count));
      }
    }
    if (JsonMode()) PrintJson(out);
    return kExitOk;
  }

 private:
  std::string class_;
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
      nlohmann::json j = frontend::MeshJson(*m);
      j["distinction"] = distinction.ok() ? frontend::MeshDistinctionJson(*distinction) : nlohmann::json(nullptr);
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
      const nlohmann::json d = frontend::MeshDistinctionJson(*distinction);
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
      PrintJson(frontend::ClassesJson(*classes));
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
    c->add_option("--scale", scale_, "Scale of the heat map, one of the database's");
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
    if (heatmap_) {
      const std::vector<double>& scales = (*db)->descriptor_config().scales;
      const auto it = std::find(scales.begin(), scales.end(), scale_);
      if (it == scales.end()) {
        std::string names;
        for (double s : scales) names += (names.empty() ? "" : ", ") + frontend::Dump(s);
        return Fail(Status::InvalidArgument("the database has no scale " + frontend::Dump(scale_) + " (its scales: " +
                                            names + ")"));
      }
      if (Status s = (*db)->ExportHeatmap(*id, static_cast<std::size_t>(it - scales.begin()), file_); !s.ok())
        return Fail(s);
    } else {
      Result<Mesh> mesh = (*db)->GetGeometry(*id);
      if (!mesh.ok()) return Fail(mesh.status());
      if (Status s = WriteMeshFile(file_, *mesh); !s.ok()) return Fail(s);
    }
    if (JsonMode()) {
      nlohmann::json j = {{"id", *id}, {"file", file_}, {"heatmap", heatmap_}};
      if (heatmap_) j["scale"] = scale_;
      PrintJson(j);
    } else if (heatmap_) {
      std::printf("wrote the distinction heat map of mesh %llu at scale %g to %s\n",
                  static_cast<unsigned long long>(*id), scale_, file_.c_str());
    } else {
      std::printf("wrote mesh %llu to %s\n", static_cast<unsigned long long>(*id), file_.c_str());
    }
    return kExitOk;
  }

 private:
  std::string id_, file_;
  bool heatmap_ = false;
  double scale_ = 1.0;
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
    for (const auto& t : d["types"]) types += (types.empty() ? "" : " ") + t.get<std::string>();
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
                  r == 0 ? "full lists" : ("R = " + std::to_string(r)).c_str(),
                  dist["complete"].get<bool>() ? "current" : "stale (run build)",
                  dist["metric"].get<std::string>().c_str(), dist["classified_meshes"].get<unsigned long long>());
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
