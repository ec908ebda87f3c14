// The Database facade: validates input, computes what a mesh needs (engine/) and commits it
// in one atomic batch (storage/). One writer at a time; readers use snapshots and never wait.
#pragma once

#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "shapedb/database.h"
#include "storage/store.h"

namespace shapedb {

// A mesh ready to commit: validated geometry and its record without an id yet.
struct PreparedMesh {
  Mesh mesh;
  MeshInfo info;
};

class DatabaseImpl final : public Database {
 public:
  DatabaseImpl(std::string path, Options options, std::unique_ptr<storage::Store> store,
               MeshId next_id);

  Result<MeshId> Insert(const Mesh& mesh, const InsertOptions& options) override;
  Result<MeshId> InsertFile(const std::string& path, const InsertOptions& options) override;
  Status Remove(MeshId id, const WriteOptions& options) override;
  Status SetClass(MeshId id, std::string_view class_name, const WriteOptions& options) override;

  Result<MeshInfo> Get(MeshId id) const override;
  Result<Mesh> GetGeometry(MeshId id) const override;
  Result<MeshId> FindByName(std::string_view name) const override;
  Result<std::vector<MeshInfo>> List() const override;
  Result<std::vector<ClassInfo>> Classes() const override;
  Result<Classification> GetClassification() const override;

  Result<ClassificationReport> ImportClassification(const Classification& cla,
                                                    const WriteOptions& options) override;
  Result<ImportReport> ImportCollection(const std::string& cla_path, const std::string& model_dir,
                                        const ImportOptions& options) override;

  Status Check(CheckReport* report) const override;
  const std::string& path() const override { return path_; }

 private:
  // Validates and measures a mesh outside the writer lock (the expensive part of an insert).
  static Result<PreparedMesh> Prepare(Mesh mesh, std::uint64_t dropped, const ImportInfo* import,
                                      const InsertOptions& options);
  // Commits prepared meshes in one atomic batch, assigning consecutive ids; fails as a whole.
  Result<std::vector<MeshId>> CommitMeshes(std::vector<PreparedMesh> meshes, bool sync);
  // Adds to batch a top-level class record for class_name if it does not exist yet.
  // Requires write_mu_.
  Status EnsureClass(storage::Store::Batch* batch, const std::string& class_name,
                     std::vector<std::string>* created);
  Result<std::uint32_t> NextClassOrder() const;

  const std::string path_;
  const Options options_;
  std::unique_ptr<storage::Store> store_;
  mutable std::mutex write_mu_;
  MeshId next_id_;  // guarded by write_mu_
};

// Names are unique keys and appear in .cla files, so they must be non-empty and free of
// whitespace and control characters.
[[nodiscard]] Status ValidateName(std::string_view name, const char* what);

}  // namespace shapedb
