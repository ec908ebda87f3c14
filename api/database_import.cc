// Bulk import of a classified collection: models are located and parsed in parallel, then
// committed in groups, each group one atomic batch.
#include <algorithm>
#include <cctype>
#include <charconv>
#include <filesystem>
#include <map>
#include <optional>

#include <tbb/global_control.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include "api/database_impl.h"
#include "engine/mesh/readers.h"
#include "shapedb/fields.h"

namespace shapedb {
namespace {

namespace fs = std::filesystem;

// Whether the readers know path's format from its extension (the rule ReadMeshFile applies).
bool IsMeshFileName(const std::string& path) { return engine::FormatFromExtension(path) != MeshFormat::kUnknown; }

}  // namespace

std::optional<std::string> LocateModel(const fs::path& dir, const std::string& id) {
  std::vector<fs::path> candidates;
  const bool numeric = !id.empty() && std::all_of(id.begin(), id.end(), [](char c) { return c >= '0' && c <= '9'; });
  const std::string stem = "m" + id;
  if (numeric && id.size() < 18) {
    std::uint64_t number = 0;
    std::from_chars(id.data(), id.data() + id.size(), number);  // all digits and < 10^17: cannot fail
    const std::string bucket = std::to_string(number / 100);
    candidates.push_back(dir / "db" / bucket / stem / (stem + ".off"));
    candidates.push_back(dir / bucket / stem / (stem + ".off"));
  }
  for (const char* ext : {".off", ".ply", ".obj", ".stl"}) {
    candidates.push_back(dir / stem / (stem + ext));
    candidates.push_back(dir / (stem + ext));
    candidates.push_back(dir / (id + ext));
  }
  std::error_code ec;
  for (const fs::path& p : candidates) {
    if (fs::is_regular_file(p, ec)) return p.string();
  }
  return std::nullopt;
}

Result<ImportReport> DatabaseImpl::ImportCollection(const std::string& cla_path, const std::string& model_dir,
                                                    const ImportOptions& options) {
  SHAPEDB_RETURN_IF_ERROR(Writable());
  SHAPEDB_RETURN_IF_ERROR(fields::Validate(options));
  SHAPEDB_ASSIGN_OR_RETURN(Classification cla, ReadClassificationFile(cla_path));
  std::error_code ec;
  if (!fs::is_directory(model_dir, ec)) return Status::NotFound(model_dir + ": no such directory");

  // Merge the .cla's hierarchy into the stored one first, so every mesh's class exists.
  SHAPEDB_RETURN_IF_ERROR(MergeClasses(cla));

  std::vector<ImportJob> jobs;
  ImportReport report;
  for (const ClassNode& c : cla.classes) {
    for (const std::string& model : c.models) {
      if (options.skip_existing) {
        bool stored = false;
        for (const std::string& name : MeshNamesOfModel(model)) {
          SHAPEDB_ASSIGN_OR_RETURN(std::optional<MeshId> id, store_->LookupName(nullptr, name));
          stored = stored || id.has_value();
        }
        if (stored) {
          ++report.skipped_existing;
          continue;
        }
      }
      std::optional<std::string> path = LocateModel(model_dir, model);
      if (!path) {
        report.failures.push_back({model, Status::NotFound("no file for model " + model + " under " + model_dir)});
        continue;
      }
      jobs.push_back(ImportJob{model, fs::path(*path).stem().string(), c.name, *path});
    }
  }
  SHAPEDB_RETURN_IF_ERROR(RunImport(jobs, options, &report));
  return report;
}

Result<ImportReport> DatabaseImpl::ImportFolder(const std::string& folder, const ImportOptions& options) {
  SHAPEDB_RETURN_IF_ERROR(Writable());
  SHAPEDB_RETURN_IF_ERROR(fields::Validate(options));
  std::error_code ec;
  if (!fs::is_directory(folder, ec)) return Status::NotFound(folder + ": no such directory");
  const fs::path root = fs::absolute(folder, ec);
  if (ec) return Status::IOError(folder + ": " + ec.message());
  // Every file the readers know, in path order (so names and ids do not depend on the order
  // the file system lists them in).
  std::vector<fs::path> files;
  fs::recursive_directory_iterator it(root, fs::directory_options::skip_permission_denied, ec), end;
  if (ec) return Status::IOError(folder + ": " + ec.message());
  for (; it != end; it.increment(ec)) {
    if (ec) return Status::IOError(folder + ": listing: " + ec.message());
    std::error_code file_ec;
    if (it->is_regular_file(file_ec) && IsMeshFileName(it->path().string())) files.push_back(it->path());
  }
  std::sort(files.begin(), files.end());
  std::map<std::string, int> stems;
  for (const fs::path& f : files) ++stems[f.stem().string()];
  const auto clean = [](std::string name) {
    for (char& c : name) {
      if (std::isspace(static_cast<unsigned char>(c)) || std::iscntrl(static_cast<unsigned char>(c))) c = '_';
    }
    return name;
  };
  std::vector<ImportJob> jobs;
  ImportReport report;
  for (const fs::path& f : files) {
    const fs::path relative = f.lexically_relative(root);
    std::string name = f.stem().string();
    if (stems[name] > 1) name = (relative.parent_path() / f.stem()).generic_string();
    name = clean(std::move(name));
    if (options.skip_existing) {
      SHAPEDB_ASSIGN_OR_RETURN(std::optional<MeshId> existing, store_->LookupName(nullptr, name));
      if (existing) {
        ++report.skipped_existing;
        continue;
      }
    }
    jobs.push_back(ImportJob{relative.generic_string(), std::move(name), "", f.string()});
  }
  SHAPEDB_RETURN_IF_ERROR(RunImport(jobs, options, &report));
  return report;
}

Status DatabaseImpl::RunImport(const std::vector<ImportJob>& jobs, const ImportOptions& options,
                               ImportReport* report) {
  const std::uint64_t total = jobs.size();
  if (options.progress && !options.progress(0, total)) return Status::Cancelled("import cancelled");
  tbb::task_arena arena(options.threads > 0 ? options.threads : tbb::task_arena::automatic);
  for (std::size_t start = 0; start < jobs.size(); start += kImportGroupSize) {
    const std::size_t end = std::min(jobs.size(), start + kImportGroupSize);
    std::vector<std::optional<Result<PreparedMesh>>> prepared(end - start);
    arena.execute([&] {
      tbb::parallel_for(start, end, [&](std::size_t i) {
        const ImportJob& job = jobs[i];
        Result<ImportedMesh> imported = ReadMeshFile(job.path, options_.read);
        if (!imported.ok()) {
          prepared[i - start] = imported.status();
          return;
        }
        InsertOptions o;
        o.name = job.name;
        o.class_name = job.class_name;
        o.source_path = AbsoluteSourcePath(job.path);
        prepared[i - start] = Prepare(std::move(imported->mesh), imported->info.dropped_degenerate, &imported->info, o);
      });
    });
    std::vector<PreparedMesh> ready;
    for (std::size_t i = start; i < end; ++i) {
      Result<PreparedMesh>& r = *prepared[i - start];
      if (r.ok())
        ready.push_back(std::move(r).value());
      else
        report->failures.push_back({jobs[i].key, r.status()});
    }
    if (!ready.empty()) {
      const std::size_t n = ready.size();
      Result<std::vector<MeshId>> ids = CommitMeshes(std::move(ready), false);
      if (!ids.ok()) return ids.status();
      report->inserted += n;
    }
    if (options.progress && !options.progress(end, total)) {
      return Status::Cancelled("import cancelled after " + std::to_string(end) + " of " + std::to_string(total) +
                               " files (every committed mesh is complete; rerun to continue)");
    }
  }
  if (options.sync) SHAPEDB_RETURN_IF_ERROR(store_->SyncWal());
  return Status::OK();
}

}  // namespace shapedb
