// shapedb simplify and shapedb icon: the applications of distinction (chapter 8).
#include <cstdio>
#include <filesystem>
#include <map>
#include <optional>

#include "cli/commands.h"

namespace shapedb::cli {
namespace {

// The mesh a command names: an existing file, else a stored mesh by id or name.
struct NamedMesh {
  bool stored = false;
  MeshId id = 0;
  Mesh mesh;  // when not stored
};

bool IsFile(const std::string& arg) {
  std::error_code ec;
  return std::filesystem::is_regular_file(arg, ec);
}

Result<NamedMesh> NameMesh(const Database* db, const std::string& arg) {
  NamedMesh out;
  if (IsFile(arg)) {
    SHAPEDB_ASSIGN_OR_RETURN(ImportedMesh m, ReadMeshFile(arg));
    out.mesh = std::move(m.mesh);
    return out;
  }
  if (db == nullptr) return Status::NotFound("no mesh file " + arg);
  Result<MeshId> id = ResolveMesh(*db, arg);
  if (!id.ok()) {
    return Status::NotFound("'" + arg + "' is neither a mesh file nor a stored mesh (" + id.status().message() + ")");
  }
  out.stored = true;
  out.id = *id;
  return out;
}

const std::map<std::string, SimplifyWeighting> kWeightings = {{"distinction", SimplifyWeighting::kDistinction},
                                                              {"none", SimplifyWeighting::kNone}};

class SimplifyCommand : public Command {
 public:
  CLI::App* Register(CLI::App& app) override {
    CLI::App* c = app.add_subcommand(
        "simplify",
        "Simplify a mesh by quadric edge collapse, sparing its distinctive regions (weighted by distinction)");
    c->add_option("mesh", mesh_, "A mesh file, or a stored mesh's id or name (an existing file wins)")->required();
    c->add_option("out", out_, "Output mesh file (.off .obj .ply .stl)")->required();
    CLI::Option* faces = c->add_option("--faces", options_.faces, "The most faces the result may have (at least 4)")
                             ->check(CLI::Range(std::uint64_t{4}, std::uint64_t{1} << 40));
    CLI::Option* ratio =
        c->add_option("--ratio", options_.ratio, "The target as a share of the mesh's faces, in (0, 1)")
            ->check(CLI::Range(0.0, 1.0));
    faces->excludes(ratio);
    c->add_option("--weighting", options_.weighting,
                  "distinction: each vertex's quadric scaled by its distinction (stored, or predicted for a file or "
                  "an unclassified mesh); none: plain quadrics (default distinction)")
        ->transform(CLI::CheckedTransformer(kWeightings, CLI::ignore_case).description(""))
        ->type_name("distinction|none")  // the help would print the enum's values as raw bytes
        ->default_str("distinction");
    c->add_option("--scale", scale_, kScaleHelp);
    AddJsonFlag(c, "Print JSON");
    return c;
  }
  int Run(const Context& ctx) override {
    if (options_.faces == 0 && options_.ratio == 0) {
      std::fprintf(stderr, "shapedb: simplify needs --faces N or --ratio R\n");
      return 2;
    }
    std::unique_ptr<Database> db;
    // A file simplified without weighting needs no database.
    if (!(IsFile(mesh_) && options_.weighting == SimplifyWeighting::kNone)) {
      Result<std::unique_ptr<Database>> opened = OpenReader(ctx);
      if (!opened.ok()) return Fail(opened.status());
      db = std::move(*opened);
      options_.scale = scale_.value_or(DefaultDisplayScale(db->descriptor_config().scales));
    }
    Result<NamedMesh> named = NameMesh(db.get(), mesh_);
    if (!named.ok()) return Fail(named.status());
    Result<SimplifyResult> r = named->stored ? Simplify(*db, named->id, options_)
                               : db          ? Simplify(*db, named->mesh, options_)
                                             : SimplifyMesh(named->mesh, {}, options_);
    if (!r.ok()) return Fail(r.status());
    if (Status s = WriteMeshFile(out_, r->mesh); !s.ok()) return Fail(s);
    const SimplifyReport& p = r->report;
    const bool weighted = options_.weighting == SimplifyWeighting::kDistinction;
    if (JsonMode()) {
      nlohmann::json j = {
          {"input_faces", p.input_faces},
          {"target_faces", p.target_faces},
          {"faces", p.output_faces},
          {"vertices", p.output_vertices},
          {"collapses", p.collapses},
          {"split_vertices", p.split_vertices},
          {"relaxed_flip_guard", p.relaxed_flip_guard},
          {"freed_seams", p.freed_seams},
          {"dropped_components", p.dropped_components},
          {"dropped_faces", p.dropped_faces},
          {"boundary_edges", {{"before", p.boundary_edges_before}, {"after", p.boundary_edges_after}}},
          {"nonmanifold_edges", {{"before", p.nonmanifold_edges_before}, {"after", p.nonmanifold_edges_after}}},
          {"weighting", weighted ? "distinction" : "none"},
          {"predicted", p.predicted},
          {"seconds", p.seconds},
          {"file", out_}};
      if (weighted) j["scale"] = options_.scale;
      PrintJson(j);
      return 0;
    }
    std::printf("simplified %s: %llu -> %llu faces (target %llu) in %.3f s, %s; wrote %s\n", mesh_.c_str(),
                static_cast<unsigned long long>(p.input_faces), static_cast<unsigned long long>(p.output_faces),
                static_cast<unsigned long long>(p.target_faces), p.seconds,
                !weighted     ? "plain quadrics"
                : p.predicted ? "weighted by predicted distinction"
                              : "weighted by distinction",
                out_.c_str());
    if (p.relaxed_flip_guard || p.freed_seams) {
      std::printf("note: to meet the target, collapses were allowed to turn faces by up to 170 degrees%s\n",
                  p.freed_seams ? " and to move non-manifold seams" : "");
    }
    if (p.dropped_components > 0) {
      std::printf("note: %llu pieces (%llu faces) that no collapse could shrink were dropped to meet the target\n",
                  static_cast<unsigned long long>(p.dropped_components),
                  static_cast<unsigned long long>(p.dropped_faces));
    }
    return 0;
  }

 private:
  std::string mesh_, out_;
  std::optional<double> scale_;
  SimplifyOptions options_;
};

class IconCommand : public Command {
 public:
  CLI::App* Register(CLI::App& app) override {
    CLI::App* c = app.add_subcommand("icon", "Render a PNG icon of a mesh's most distinctive region");
    c->add_option("mesh", mesh_, "A mesh file, or a stored mesh's id or name (an existing file wins)")->required();
    c->add_option("out", out_, "Output PNG file")->required();
    c->add_option("--size", options_.size, "Pixels on a side (default 256)")->check(CLI::Range(16, 4096));
    c->add_flag("--heatmap", options_.heatmap, "Colour the surface by distinction (red distinctive, blue not)");
    c->add_flag("--whole", options_.whole,
                "The whole mesh (the thumbnail's view) instead of its most distinctive region");
    c->add_option("--scale", scale_, kScaleHelp);
    AddJsonFlag(c, "Print JSON");
    return c;
  }
  int Run(const Context& ctx) override {
    Result<std::unique_ptr<Database>> db = OpenReader(ctx);
    if (!db.ok()) return Fail(db.status());
    options_.scale = scale_.value_or(DefaultDisplayScale((*db)->descriptor_config().scales));
    Result<NamedMesh> named = NameMesh(db->get(), mesh_);
    if (!named.ok()) return Fail(named.status());
    IconReport report;
    const Status s = named->stored ? WriteIcon(**db, named->id, out_, options_, &report)
                                   : WriteIcon(**db, named->mesh, out_, options_, &report);
    if (!s.ok()) return Fail(s);
    if (JsonMode()) {
      nlohmann::json j = {{"file", out_}, {"size", options_.size}, {"whole", options_.whole}};
      if (!options_.whole) {
        const auto vec = [](const Eigen::Vector3d& v) { return nlohmann::json::array({v.x(), v.y(), v.z()}); };
        j["region"] = {
            {"center", vec(report.region_center)}, {"radius", report.region_radius}, {"rank", report.region_rank}};
        j["view_direction"] = vec(report.view_direction);
        j["visible_fraction"] = report.visible_fraction;
        j["predicted"] = report.predicted;
        j["scale"] = options_.scale;
      }
      PrintJson(j);
      return 0;
    }
    if (options_.whole) {
      std::printf("wrote the whole-object icon of %s to %s\n", mesh_.c_str(), out_.c_str());
    } else {
      std::printf(
          "wrote the icon of %s to %s: the region of radius %.4g around (%.4g, %.4g, %.4g), %.0f%% of it in "
          "view%s%s\n",
          mesh_.c_str(), out_.c_str(), report.region_radius, report.region_center.x(), report.region_center.y(),
          report.region_center.z(), 100 * report.visible_fraction, report.predicted ? " (predicted distinction)" : "",
          report.region_rank > 0 ? (" (region " + std::to_string(report.region_rank + 1) +
                                    " by distinction: those before it are hidden from every view)")
                                       .c_str()
                                 : "");
    }
    return 0;
  }

 private:
  std::string mesh_, out_;
  std::optional<double> scale_;
  IconOptions options_;
};

}  // namespace

std::unique_ptr<Command> MakeSimplifyCommand() { return std::make_unique<SimplifyCommand>(); }
std::unique_ptr<Command> MakeIconCommand() { return std::make_unique<IconCommand>(); }

}  // namespace shapedb::cli
