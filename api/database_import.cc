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
#include "api/descriptor_build.h"
#include "api/wire.h"
#include "engine/common/stopwatch.h"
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
  // Every shard reads the same files (they share the file system): one that cannot is every
  // shard's failure.
  Result<Classification> read = ReadClassificationFile(cla_path);
  std::error_code ec;
  if (read.ok() && !fs::is_directory(model_dir, ec)) read = Status::NotFound(model_dir + ": no such directory");
  SHAPEDB_RETURN_IF_ERROR(shards_->Agree(read.status()));
  const Classification cla = std::move(read).value();

  // Merge the .cla's hierarchy into the stored one first, so every mesh's class exists.
  SHAPEDB_RETURN_IF_ERROR(MergeClasses(cla));

  std::vector<ImportJob> jobs;
  ImportReport report;
  // Which models are stored already (on any shard), when asked to skip them.
  std::vector<std::string> names;
  if (options.skip_existing) {
    for (const ClassNode& c : cla.classes) {
      for (const std::string& model : c.models) {
        for (const std::string& name : MeshNamesOfModel(model)) names.push_back(name);
      }
    }
  }
  SHAPEDB_ASSIGN_OR_RETURN(const std::vector<std::optional<MeshId>> stored_names, LookupNames(names));
  std::size_t next_name = 0;
  for (const ClassNode& c : cla.classes) {
    for (const std::string& model : c.models) {
      if (options.skip_existing) {
        bool stored = false;
        for (std::size_t n = 0; n < MeshNamesOfModel(model).size(); ++n) stored = stored || stored_names[next_name++];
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

namespace {

// Whitespace and control characters in a name taken from a path become '_' (names have none).
std::string CleanName(std::string name) {
  for (char& c : name) {
    if (std::isspace(static_cast<unsigned char>(c)) || std::iscntrl(static_cast<unsigned char>(c))) c = '_';
  }
  return name;
}

// The classes the folders of `relative` paths (files under an imported folder) name: each
// folder a class, below the folder that holds it; parents first. InvalidArgument when two
// folders of one name sit under different parents.
Result<Classification> FolderClasses(const std::vector<fs::path>& relative) {
  Classification cla;
  std::map<std::string, std::string> parent_of;  // class -> parent, as first seen
  std::map<std::string, std::string> first_folder;
  for (const fs::path& file : relative) {
    std::string parent, folder;
    for (const fs::path& part : file.parent_path()) {
      const std::string name = CleanName(part.string());
      if (!folder.empty()) folder += '/';
      folder += part.string();
      const auto [it, added] = parent_of.emplace(name, parent);
      if (added) {
        cla.classes.push_back(ClassNode{name, parent, {}});
        first_folder[name] = folder;
      } else if (it->second != parent) {
        return Status::InvalidArgument("folders " + first_folder[name] + " and " + folder + " both name class '" +
                                       name + "' under different parents; nothing was imported");
      }
      parent = name;
    }
  }
  SHAPEDB_RETURN_IF_ERROR(ValidateClassification(cla));
  return cla;
}

}  // namespace

Result<ImportReport> DatabaseImpl::ImportFolder(const std::string& folder, const ImportFolderOptions& folder_options) {
  SHAPEDB_RETURN_IF_ERROR(Writable());
  SHAPEDB_RETURN_IF_ERROR(fields::Validate(folder_options));
  const ImportOptions& options = folder_options.import;
  // Every shard lists the same folder (they share the file system).
  std::vector<fs::path> files;
  fs::path root;
  SHAPEDB_RETURN_IF_ERROR(shards_->Agree([&]() -> Status {
    std::error_code ec;
    if (!fs::is_directory(folder, ec)) return Status::NotFound(folder + ": no such directory");
    root = fs::absolute(folder, ec);
    if (ec) return Status::IOError(folder + ": " + ec.message());
    // Every file the readers know, in path order (so names and ids do not depend on the order
    // the file system lists them in).
    fs::recursive_directory_iterator it(root, fs::directory_options::skip_permission_denied, ec), end;
    if (ec) return Status::IOError(folder + ": " + ec.message());
    for (; it != end; it.increment(ec)) {
      if (ec) return Status::IOError(folder + ": listing: " + ec.message());
      std::error_code file_ec;
      if (it->is_regular_file(file_ec) && IsMeshFileName(it->path().string())) files.push_back(it->path());
    }
    return Status::OK();
  }()));
  std::sort(files.begin(), files.end());
  std::map<std::string, int> stems;
  for (const fs::path& f : files) ++stems[f.stem().string()];
  std::vector<fs::path> relative;
  for (const fs::path& f : files) relative.push_back(f.lexically_relative(root));
  if (folder_options.classes_from_folders) {
    // The folders' classes exist before any of their meshes is stored (naming them so is
    // creating them explicitly); a clash fails the import before anything is stored.
    SHAPEDB_ASSIGN_OR_RETURN(const Classification classes, FolderClasses(relative));
    SHAPEDB_RETURN_IF_ERROR(MergeClasses(classes));
  }
  std::vector<ImportJob> candidates;
  for (std::size_t i = 0; i < files.size(); ++i) {
    const fs::path& f = files[i];
    std::string name = f.stem().string();
    if (stems[name] > 1) name = (relative[i].parent_path() / f.stem()).generic_string();
    const std::string class_name = folder_options.classes_from_folders && relative[i].has_parent_path()
                                       ? CleanName(relative[i].parent_path().filename().string())
                                       : std::string();
    candidates.push_back(ImportJob{relative[i].generic_string(), CleanName(std::move(name)), class_name, f.string()});
  }
  std::vector<std::string> names;
  if (options.skip_existing) {
    for (const ImportJob& job : candidates) names.push_back(job.name);
  }
  SHAPEDB_ASSIGN_OR_RETURN(const std::vector<std::optional<MeshId>> existing, LookupNames(names));
  std::vector<ImportJob> jobs;
  ImportReport report;
  for (std::size_t i = 0; i < candidates.size(); ++i) {
    if (options.skip_existing && existing[i]) {
      ++report.skipped_existing;
      continue;
    }
    jobs.push_back(std::move(candidates[i]));
  }
  SHAPEDB_RETURN_IF_ERROR(RunImport(jobs, options, &report));
  return report;
}

Status DatabaseImpl::RunImport(const std::vector<ImportJob>& jobs, const ImportOptions& options, ImportReport* report) {
  const std::uint64_t total = jobs.size();
  const auto progress = [&](std::uint64_t done) { return !options.progress || options.progress(done, total); };
  // Cancelled on one shard (where a program watches) is cancelled on every shard.
  if (!shards_->Agree(progress(0) ? Status::OK() : Status::Cancelled("import cancelled")).ok()) {
    return Status::Cancelled("import cancelled");
  }
  tbb::task_arena arena(options.threads > 0 ? options.threads : tbb::task_arena::automatic);
  const auto prepare = [&](const ImportJob& job) -> Result<PreparedMesh> {
    SHAPEDB_ASSIGN_OR_RETURN(ImportedMesh imported, ReadMeshFile(job.path, options_.read));
    InsertOptions o;
    o.name = job.name;
    o.class_name = job.class_name;
    o.source_path = AbsoluteSourcePath(job.path);
    return Prepare(std::move(imported.mesh), imported.info.dropped_degenerate, &imported.info, o);
  };
  // The files an import-fitted basis was fitted on, already described (and compressed).
  std::map<std::size_t, Result<PreparedMesh>> held;
  const PrepareFiles describe = [&](const std::vector<std::size_t>& at) {
    std::vector<std::optional<Result<PreparedMesh>>> done(at.size());
    arena.execute([&] {
      tbb::parallel_for<std::size_t>(0, at.size(), [&](std::size_t i) { done[i] = prepare(jobs[at[i]]); });
    });
    std::vector<Result<PreparedMesh>> out;
    out.reserve(at.size());
    for (std::optional<Result<PreparedMesh>>& d : done) out.push_back(std::move(*d));
    return out;
  };
  SHAPEDB_RETURN_IF_ERROR(FitBasesOnImport(jobs.size(), options, describe, &held, report));
  for (std::size_t start = 0; start < jobs.size(); start += kImportGroupSize) {
    const std::size_t end = std::min(jobs.size(), start + kImportGroupSize);
    // Each shard prepares the files whose ids map to it were every one of them to succeed
    // (all of them with one shard); the ids are fixed once every shard knows which failed.
    MeshId next = 0;
    {
      std::lock_guard<std::mutex> lock(write_mu_);
      next = next_id_;
    }
    std::vector<std::optional<Result<PreparedMesh>>> prepared(end - start);
    const std::shared_ptr<const PcaSet> bases = pca_.Get();
    for (std::size_t i = start; i < end && !held.empty(); ++i) {
      const auto h = held.find(i);
      if (h == held.end()) continue;
      // A described file is used as it is, unless other bases replaced the ones it was
      // compressed with (its raw FSDs are gone): then it is described again.
      const bool current = !h->second.ok() || !bases->state.complete ||
                           h->second->compressed_generation == bases->state.generation;
      if (current) prepared[i - start] = std::move(h->second);
      held.erase(h);
    }
    arena.execute([&] {
      tbb::parallel_for(start, end, [&](std::size_t i) {
        if (shards_->Owns(next + (i - start)) && !prepared[i - start]) prepared[i - start] = prepare(jobs[i]);
      });
    });
    // Every job's outcome, from the shard that prepared it.
    std::vector<Status> outcome(end - start);
    for (std::size_t i = start; i < end; ++i) {
      if (prepared[i - start]) outcome[i - start] = prepared[i - start]->status();
    }
    SHAPEDB_ASSIGN_OR_RETURN(outcome, OutcomesEverywhere(next, outcome));
    std::vector<PreparedMesh> ready;
    Status again = Status::OK();
    MeshId id = next;
    for (std::size_t i = start; i < end; ++i) {
      if (!outcome[i - start].ok()) {
        report->failures.push_back({jobs[i].key, outcome[i - start]});
        continue;
      }
      InsertOptions o;
      o.name = jobs[i].name;
      o.class_name = jobs[i].class_name;
      if (!shards_->Owns(id++)) {
        ready.push_back(HeldElsewhere(o));
        continue;
      }
      std::optional<Result<PreparedMesh>>& p = prepared[i - start];
      // An earlier failure moved this file's id to this shard: prepared here now.
      if (!p) p = prepare(jobs[i]);
      if (!p->ok()) {
        again = p->status().WithContext(jobs[i].key);
        break;
      }
      ready.push_back(std::move(*p).value());
    }
    SHAPEDB_RETURN_IF_ERROR(shards_->Agree(again));
    if (!ready.empty()) {
      const std::size_t n = ready.size();
      Result<std::vector<MeshId>> ids = CommitMeshes(std::move(ready), false);
      if (!ids.ok()) return ids.status();
      report->inserted += n;
    }
    if (!shards_->Agree(progress(end) ? Status::OK() : Status::Cancelled("cancelled")).ok()) {
      return Status::Cancelled("import cancelled after " + std::to_string(end) + " of " + std::to_string(total) +
                               " files (every committed mesh is complete; rerun to continue)");
    }
  }
  if (options.sync) SHAPEDB_RETURN_IF_ERROR(shards_->Agree(store_->SyncWal()));
  return Status::OK();
}

Status DatabaseImpl::FitBasesOnImport(std::size_t jobs, const ImportOptions& options, const PrepareFiles& describe,
                                      std::map<std::size_t, Result<PreparedMesh>>* held, ImportReport* report) {
  if (options.fit_bases_from <= 0 || jobs < static_cast<std::size_t>(options.fit_bases_from) || !shards_->single()) {
    return Status::OK();
  }
  const std::shared_ptr<const PcaSet> current = pca_.Get();
  if (current->state.complete) return Status::OK();
  SHAPEDB_ASSIGN_OR_RETURN(const bool has_meshes, store_->HasMeshes(nullptr));
  if (has_meshes) return Status::OK();
  SHAPEDB_ASSIGN_OR_RETURN(ImportBases fitted,
                           FitImportBases(config_, current->state.generation + 1, jobs, describe));
  *held = std::move(fitted.prepared);
  if (!fitted.bases) return Status::OK();
  // Complete from the start (no stored mesh lacks their compression), written before the first
  // mesh, under the writer lock: a mesh another thread stored meanwhile leaves the fit to the
  // build (the held meshes are then stored uncompressed, as without bases).
  std::lock_guard<std::mutex> lock(write_mu_);
  if (pca_.Get()->state.complete) return Status::OK();
  SHAPEDB_ASSIGN_OR_RETURN(const bool stored_meanwhile, store_->HasMeshes(nullptr));
  if (stored_meanwhile) return Status::OK();
  fitted.bases->state.complete = true;
  fitted.bases->state.completed_unix_ms = engine::NowUnixMs();
  SHAPEDB_RETURN_IF_ERROR(WriteBases(store_.get(), *fitted.bases));
  pca_.Publish(fitted.bases);
  report->bases_fitted_on = fitted.fitted_on;
  return Status::OK();
}

Result<std::vector<Status>> DatabaseImpl::OutcomesEverywhere(MeshId first, const std::vector<Status>& mine) const {
  if (shards_->single()) return mine;
  ByteWriter w;
  for (std::size_t i = 0; i < mine.size(); ++i) {
    if (shards_->Owns(first + i)) PutStatus(&w, mine[i]);
  }
  std::vector<Status> all(mine.size());
  SHAPEDB_RETURN_IF_ERROR(ForEachPart(shards_->AllGather(w.Take()), [&](std::size_t s, ByteReader& r) -> Status {
    for (std::size_t i = 0; i < all.size(); ++i) {
      if (shards_->OwnerOf(first + i) == s) SHAPEDB_RETURN_IF_ERROR(GetStatus(&r, &all[i]));
    }
    return Status::OK();
  }));
  return all;
}

}  // namespace shapedb
