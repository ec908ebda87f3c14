// The describing half of the Database: descriptor records, PCA bases and Build.
#include <algorithm>
#include <chrono>
#include <cmath>

#include <tbb/parallel_for.h>

#include "api/database_impl.h"
#include "engine/descriptors/pca.h"
#include "storage/keys.h"

namespace shapedb {
namespace {

using storage::DescriptorKind;

constexpr DescriptorType kTypes[] = {DescriptorType::kSd, DescriptorType::kHsd, DescriptorType::kFsd};
constexpr DescriptorKind kGlobalKinds[] = {DescriptorKind::kGhsd, DescriptorKind::kD2, DescriptorKind::kShells};

std::int64_t NowUnixMs() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}

double Since(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

// The l = 0 column of every shell of an HSD matrix: the SD.
DescriptorMatrix SdOfHsd(const DescriptorMatrix& hsd) {
  DescriptorMatrix sd(hsd.rows(), 32);
  for (int s = 0; s < 32; ++s) sd.col(s) = hsd.col(s * 16);
  return sd;
}

DescriptorMatrix Row(const Eigen::VectorXf& v) { return v.transpose(); }

// Compressed FSDs (435 coordinates per region) are most of a mesh's bytes; float16 keeps
// them to ~0.44 MB per mesh at a relative precision of 1e-3, far below descriptor noise.
// The smaller SD and HSD coordinates stay float32.
bool StoredAsHalf(DescriptorType t) { return t == DescriptorType::kFsd; }

}  // namespace

DescriptorMatrix RoundToHalf(const DescriptorMatrix& m) {
  DescriptorMatrix out(m.rows(), m.cols());
  for (Eigen::Index i = 0; i < m.size(); ++i) out.data()[i] = static_cast<float>(Eigen::half(m.data()[i]));
  return out;
}

Result<DescriptorMatrix> StoredCompression(const storage::PcaRecord& basis, DescriptorType t, const ShapeDescription& d,
                                           std::size_t k) {
  const std::vector<DescriptorMatrix>& input = t == DescriptorType::kFsd ? d.fsd : d.hsd;
  if (k >= input.size() || input[k].size() == 0) {
    return Status::FailedPrecondition(std::string("the mesh has no ") + (t == DescriptorType::kFsd ? "FSD" : "HSD") +
                                      " descriptors at scale index " + std::to_string(k));
  }
  const DescriptorMatrix hsd = t == DescriptorType::kFsd ? DescriptorMatrix() : RoundToHalf(input[k]);
  const DescriptorMatrix in = t == DescriptorType::kSd ? SdOfHsd(hsd) : t == DescriptorType::kHsd ? hsd : input[k];
  const DescriptorMatrix out = basis.model.Project(in);
  return StoredAsHalf(t) ? RoundToHalf(out) : out;
}

Status DatabaseImpl::LoadDerivedState(storage::Store* store, const Options& options, storage::DescriptorConfig* config,
                                      std::shared_ptr<const PcaSet>* pca) {
  SHAPEDB_ASSIGN_OR_RETURN(std::optional<std::string> raw,
                           store->Get(nullptr, storage::Family::kModels, storage::kDescriptorConfigKey));
  if (raw) {
    SHAPEDB_ASSIGN_OR_RETURN(*config, storage::DecodeDescriptorConfig(*raw));
  } else {
    bool has_meshes = false;
    const Status scan = store->ForEachMesh(nullptr, [&](const MeshInfo&) {
      has_meshes = true;
      return Status::Cancelled("one is enough");
    });
    if (!scan.ok() && !scan.IsCancelled()) return scan;
    if (has_meshes) return Status::Corruption("the database holds meshes but no descriptor configuration");
    SHAPEDB_RETURN_IF_ERROR(ValidateDescriptorOptions(options.descriptors));
    config->options = options.descriptors;
    storage::Store::Batch b;
    b.Put(storage::Family::kModels, storage::kDescriptorConfigKey, storage::EncodeDescriptorConfig(*config));
    SHAPEDB_RETURN_IF_ERROR(store->Write(b, true));
  }
  auto set = std::make_shared<PcaSet>();
  SHAPEDB_ASSIGN_OR_RETURN(std::optional<std::string> state,
                           store->Get(nullptr, storage::Family::kModels, storage::kPcaStateKey));
  if (state) {
    SHAPEDB_ASSIGN_OR_RETURN(set->state, storage::DecodePcaState(*state));
    for (DescriptorType t : kTypes) {
      for (std::size_t k = 0; k < config->options.scales.size(); ++k) {
        SHAPEDB_ASSIGN_OR_RETURN(
            std::optional<std::string> rec,
            store->Get(nullptr, storage::Family::kModels, storage::PcaKey(t, static_cast<std::uint8_t>(k))));
        if (!rec) continue;
        SHAPEDB_ASSIGN_OR_RETURN(storage::PcaRecord r, storage::DecodePca(*rec));
        set->bases.emplace(std::make_pair(static_cast<int>(t), static_cast<int>(k)), std::move(r));
      }
    }
  }
  *pca = std::move(set);
  return Status::OK();
}

std::shared_ptr<const PcaSet> DatabaseImpl::pca() const {
  std::lock_guard<std::mutex> lock(pca_mu_);
  return pca_;
}

Status DatabaseImpl::Compress(PreparedMesh* p, const PcaSet* pca) const {
  const bool complete = pca != nullptr && pca->state.complete;
  if (!complete) {
    p->compressed.clear();
    p->compressed_generation.reset();
    return Status::OK();
  }
  if (p->compressed_generation == pca->state.generation) return Status::OK();
  p->compressed.clear();
  for (std::size_t k = 0; k < p->description.scales.size(); ++k) {
    for (DescriptorType t : kTypes) {
      const storage::PcaRecord* basis = pca->Find(t, k);
      if (basis == nullptr) continue;
      SHAPEDB_ASSIGN_OR_RETURN(DescriptorMatrix c, StoredCompression(*basis, t, p->description, k));
      p->compressed[{static_cast<int>(t), static_cast<int>(k)}] = std::move(c);
    }
  }
  p->compressed_generation = pca->state.generation;
  return Status::OK();
}

void DatabaseImpl::AddDescriptorRecords(storage::Store::Batch* batch, MeshId id, const PreparedMesh& p,
                                        const PcaSet* pca) const {
  const ShapeDescription& d = p.description;
  batch->PutSamples(id, storage::SampleRecord{d.positions, d.normals, d.mean_distance, d.radius});
  // Compress() ran with these bases (CommitMeshes sees to it).
  const bool compress = pca != nullptr && pca->state.complete && p.compressed_generation == pca->state.generation;
  for (std::size_t k = 0; k < d.scales.size(); ++k) {
    const auto scale = static_cast<std::uint8_t>(k);
    // What the store keeps is float16; compress exactly that, so a later rebuild from the
    // stored values reproduces these coordinates bit for bit.
    batch->PutDescriptor(DescriptorKind::kRawHsd, scale, id, {RoundToHalf(d.hsd[k]), true, 0});
    if (!compress) continue;
    for (DescriptorType t : kTypes) {
      const auto c = p.compressed.find({static_cast<int>(t), static_cast<int>(k)});
      if (c == p.compressed.end()) continue;
      batch->PutDescriptor(storage::PcaKind(t), scale, id, {c->second, StoredAsHalf(t), pca->state.generation});
    }
  }
  batch->PutDescriptor(DescriptorKind::kGhsd, 0, id, {Row(p.global.ghsd), false, 0});
  batch->PutDescriptor(DescriptorKind::kD2, 0, id, {Row(p.global.d2), false, 0});
  batch->PutDescriptor(DescriptorKind::kShells, 0, id, {Row(p.global.shells), false, 0});
}

void DatabaseImpl::DeleteDescriptorRecords(storage::Store::Batch* batch, MeshId id) const {
  batch->Delete(storage::Family::kSamples, storage::MeshKey(id));
  for (std::size_t k = 0; k < config_.options.scales.size(); ++k) {
    const auto scale = static_cast<std::uint8_t>(k);
    batch->DeleteDescriptor(DescriptorKind::kRawHsd, scale, id);
    for (DescriptorType t : kTypes) batch->DeleteDescriptor(storage::PcaKind(t), scale, id);
  }
  for (DescriptorKind g : kGlobalKinds) batch->DeleteDescriptor(g, 0, id);
}

Result<StoredDescriptors> DatabaseImpl::GetDescriptors(MeshId id) const {
  const auto snap = store_->GetSnapshot();
  SHAPEDB_RETURN_IF_ERROR(store_->ReadMesh(snap.get(), id).status());
  StoredDescriptors out;
  SHAPEDB_ASSIGN_OR_RETURN(storage::SampleRecord samples, store_->ReadSamples(snap.get(), id));
  out.positions = std::move(samples.positions);
  out.normals = std::move(samples.normals);
  out.mean_distance = samples.mean_distance;
  out.radius = samples.radius;
  out.scales = config_.options.scales;
  storage::PcaState state;
  SHAPEDB_ASSIGN_OR_RETURN(std::optional<std::string> raw_state,
                           store_->Get(snap.get(), storage::Family::kModels, storage::kPcaStateKey));
  if (raw_state) {
    SHAPEDB_ASSIGN_OR_RETURN(state, storage::DecodePcaState(*raw_state));
  }
  for (std::size_t k = 0; k < out.scales.size(); ++k) {
    const auto scale = static_cast<std::uint8_t>(k);
    SHAPEDB_ASSIGN_OR_RETURN(storage::DescriptorBlock hsd,
                             store_->ReadDescriptor(snap.get(), DescriptorKind::kRawHsd, scale, id));
    out.sd.push_back(SdOfHsd(hsd.values));
    out.hsd.push_back(std::move(hsd.values));
    if (!state.complete) continue;
    for (DescriptorType t : kTypes) {
      Result<storage::DescriptorBlock> c = store_->ReadDescriptor(snap.get(), storage::PcaKind(t), scale, id);
      if (!c.ok()) return c.status();
      out.compressed[static_cast<int>(t)].push_back(std::move(c->values));
    }
  }
  if (state.complete) out.pca_generation = state.generation;
  SHAPEDB_ASSIGN_OR_RETURN(storage::DescriptorBlock ghsd,
                           store_->ReadDescriptor(snap.get(), DescriptorKind::kGhsd, 0, id));
  SHAPEDB_ASSIGN_OR_RETURN(storage::DescriptorBlock d2, store_->ReadDescriptor(snap.get(), DescriptorKind::kD2, 0, id));
  SHAPEDB_ASSIGN_OR_RETURN(storage::DescriptorBlock shells,
                           store_->ReadDescriptor(snap.get(), DescriptorKind::kShells, 0, id));
  out.ghsd = ghsd.values.row(0).transpose();
  out.d2 = d2.values.row(0).transpose();
  out.shells = shells.values.row(0).transpose();
  return out;
}

Result<PcaInfo> DatabaseImpl::GetPcaInfo() const {
  const std::shared_ptr<const PcaSet> set = pca();
  PcaInfo info;
  info.generation = set->state.generation;
  info.complete = set->state.complete;
  for (const auto& [key, rec] : set->bases) {
    PcaBasisInfo b;
    b.type = rec.type;
    b.scale = config_.options.scales.at(rec.scale_index);
    b.input_dim = rec.model.input_dim();
    b.output_dim = rec.model.output_dim();
    b.explained_variance = rec.model.total_variance > 0 ? rec.model.variances.sum() / rec.model.total_variance : 0;
    b.fitted_rows = rec.fitted_rows;
    b.fitted_meshes = rec.fitted_meshes;
    info.bases.push_back(b);
  }
  return info;
}

Result<std::vector<StorageItem>> DatabaseImpl::MeshStorage(MeshId id) const {
  const auto snap = store_->GetSnapshot();
  SHAPEDB_ASSIGN_OR_RETURN(MeshInfo info, store_->ReadMesh(snap.get(), id));
  std::vector<StorageItem> out;
  const auto add = [&](const std::string& what, storage::Family f, const std::string& key) -> Status {
    SHAPEDB_ASSIGN_OR_RETURN(std::optional<std::string> v, store_->Get(snap.get(), f, key));
    if (!v) return Status::OK();
    auto it = std::find_if(out.begin(), out.end(), [&](const StorageItem& s) { return s.what == what; });
    if (it == out.end()) it = out.insert(out.end(), StorageItem{what, 0});
    it->bytes += key.size() + v->size();
    return Status::OK();
  };
  SHAPEDB_RETURN_IF_ERROR(add("record", storage::Family::kMeshes, storage::MeshKey(id)));
  SHAPEDB_RETURN_IF_ERROR(add("record", storage::Family::kNames, info.name));
  if (!info.class_name.empty())
    SHAPEDB_RETURN_IF_ERROR(add("record", storage::Family::kMembers, storage::MemberKey(info.class_name, id)));
  SHAPEDB_RETURN_IF_ERROR(add("geometry", storage::Family::kGeometry, storage::MeshKey(id)));
  SHAPEDB_RETURN_IF_ERROR(add("samples", storage::Family::kSamples, storage::MeshKey(id)));
  for (std::size_t k = 0; k < config_.options.scales.size(); ++k) {
    const auto scale = static_cast<std::uint8_t>(k);
    SHAPEDB_RETURN_IF_ERROR(
        add("raw-hsd", storage::Family::kDescriptors, storage::DescriptorKey(DescriptorKind::kRawHsd, scale, id)));
    for (DescriptorType t : kTypes) {
      const DescriptorKind kind = storage::PcaKind(t);
      SHAPEDB_RETURN_IF_ERROR(
          add(storage::KindName(kind), storage::Family::kDescriptors, storage::DescriptorKey(kind, scale, id)));
    }
  }
  for (DescriptorKind g : kGlobalKinds) {
    SHAPEDB_RETURN_IF_ERROR(add("global", storage::Family::kDescriptors, storage::DescriptorKey(g, 0, id)));
  }
  return out;
}

Result<BuildReport> DatabaseImpl::Build(const BuildOptions& options) {
  if (options.max_fit_rows < 16 || options.max_fsd_fit_rows < 16) {
    return Status::InvalidArgument("build needs at least 16 rows to fit each basis");
  }
  std::lock_guard<std::mutex> lock(write_mu_);
  // A build may replace the descriptors the maintained lists were built on.
  maintained_.reset();
  const auto fit_start = std::chrono::steady_clock::now();
  std::vector<MeshId> ids;
  SHAPEDB_RETURN_IF_ERROR(store_->ForEachMesh(nullptr, [&](const MeshInfo& m) {
    ids.push_back(m.id);
    return Status::OK();
  }));
  if (ids.size() < 2)
    return Status::FailedPrecondition("build needs at least 2 meshes, the database has " + std::to_string(ids.size()));
  const std::size_t scales = config_.options.scales.size();
  const int points = config_.options.points;
  const std::shared_ptr<const PcaSet> current = pca();
  BuildReport report;
  auto next = std::make_shared<PcaSet>();
  bool resumable = !current->state.complete && current->state.generation > 0 &&
                   current->bases.size() == static_cast<std::size_t>(kDescriptorTypeCount) * scales;
  for (const auto& [key, rec] : current->bases) resumable = resumable && rec.generation == current->state.generation;
  DescriptorOptions fsd_only = config_.options;
  fsd_only.sd = fsd_only.hsd = false;
  fsd_only.fsd = true;

  if (current->state.complete && !options.refit) {
    // The stored basis stays until an explicit refit: only meshes it has not compressed yet
    // (none, normally: inserts compress with it) are compressed below.
    *next = *current;
  } else if (resumable && !options.refit) {
    *next = *current;
    report.resumed = true;
  } else {
    next->state.generation = current->state.generation + 1;
    next->state.complete = false;
    next->state.started_unix_ms = NowUnixMs();
    // Evenly spread meshes to fit on: all of them when their rows fit the budget.
    const auto pick = [&](int max_rows) {
      const std::size_t want =
          std::min(ids.size(), std::max<std::size_t>(2, static_cast<std::size_t>((max_rows + points - 1) / points)));
      std::vector<MeshId> chosen;
      for (std::size_t i = 0; i < want; ++i) chosen.push_back(ids[i * ids.size() / want]);
      return chosen;
    };
    const std::vector<MeshId> hsd_meshes = pick(options.max_fit_rows), fsd_meshes = pick(options.max_fsd_fit_rows);
    std::vector<DescriptorMatrix> hsd_rows(scales), fsd_rows(scales);
    for (std::size_t k = 0; k < scales; ++k)
      hsd_rows[k].resize(static_cast<Eigen::Index>(hsd_meshes.size()) * points, 512);
    for (std::size_t i = 0; i < hsd_meshes.size(); ++i) {
      for (std::size_t k = 0; k < scales; ++k) {
        SHAPEDB_ASSIGN_OR_RETURN(
            storage::DescriptorBlock b,
            store_->ReadDescriptor(nullptr, DescriptorKind::kRawHsd, static_cast<std::uint8_t>(k), hsd_meshes[i]));
        hsd_rows[k].middleRows(static_cast<Eigen::Index>(i) * points, points) = b.values;
      }
    }
    for (std::size_t k = 0; k < scales; ++k)
      fsd_rows[k].resize(static_cast<Eigen::Index>(fsd_meshes.size()) * points, 4352);
    std::vector<Status> failures(fsd_meshes.size());
    tbb::parallel_for(std::size_t{0}, fsd_meshes.size(), [&](std::size_t i) {
      Result<Mesh> mesh = store_->ReadGeometry(nullptr, fsd_meshes[i]);
      Result<ShapeDescription> d = mesh.ok() ? Describe(*mesh, fsd_only) : Result<ShapeDescription>(mesh.status());
      if (!d.ok()) {
        failures[i] = d.status();
        return;
      }
      for (std::size_t k = 0; k < scales; ++k)
        fsd_rows[k].middleRows(static_cast<Eigen::Index>(i) * points, points) = d->fsd[k];
    });
    for (const Status& s : failures) SHAPEDB_RETURN_IF_ERROR(s);
    storage::Store::Batch batch;
    for (std::size_t k = 0; k < scales; ++k) {
      const DescriptorMatrix sd_rows = SdOfHsd(hsd_rows[k]);
      for (DescriptorType t : kTypes) {
        const DescriptorMatrix& data = t == DescriptorType::kSd    ? sd_rows
                                       : t == DescriptorType::kHsd ? hsd_rows[k]
                                                                   : fsd_rows[k];
        engine::PcaOptions po;
        po.components = engine::DefaultPcaComponents(DescriptorDimension(t));
        po.components = std::min<int>(po.components, static_cast<int>(data.rows()));
        po.seed = next->state.generation * 31 + k * 3 + static_cast<std::uint64_t>(t);
        SHAPEDB_ASSIGN_OR_RETURN(engine::PcaModel model, engine::FitPca(data, po));
        storage::PcaRecord rec;
        rec.generation = next->state.generation;
        rec.type = t;
        rec.scale_index = static_cast<std::uint8_t>(k);
        rec.model = std::move(model);
        rec.fitted_rows = static_cast<std::uint64_t>(data.rows());
        rec.fitted_meshes = (t == DescriptorType::kFsd ? fsd_meshes : hsd_meshes).size();
        batch.Put(storage::Family::kModels, storage::PcaKey(t, rec.scale_index), storage::EncodePca(rec));
        next->bases.emplace(std::make_pair(static_cast<int>(t), static_cast<int>(k)), std::move(rec));
      }
    }
    batch.Put(storage::Family::kModels, storage::kPcaStateKey, storage::EncodePcaState(next->state));
    SHAPEDB_RETURN_IF_ERROR(store_->Write(batch, true));
    {
      std::lock_guard<std::mutex> pl(pca_mu_);
      pca_ = next;  // incomplete: inserts store no compressed descriptors until the build ends
    }
  }
  report.fit_seconds = Since(fit_start);
  report.pca_generation = next->state.generation;

  // Compress every mesh not yet compressed with this generation, a few meshes per batch.
  const auto compress_start = std::chrono::steady_clock::now();
  const std::uint64_t generation = next->state.generation;
  std::vector<MeshId> todo;
  for (MeshId id : ids) {
    Result<storage::DescriptorBlock> last =
        store_->ReadDescriptor(nullptr, DescriptorKind::kPcaFsd, static_cast<std::uint8_t>(scales - 1), id);
    if (last.ok() && last->pca_generation == generation) continue;
    if (!last.ok() && !last.status().IsNotFound()) return last.status();
    todo.push_back(id);
  }
  const std::size_t total = ids.size();
  std::size_t done = total - todo.size();
  if (options.progress && !options.progress(done, total)) return Status::Cancelled("build cancelled");
  constexpr std::size_t kGroup = 4;
  for (std::size_t start = 0; start < todo.size(); start += kGroup) {
    const std::size_t end = std::min(todo.size(), start + kGroup);
    std::vector<Result<storage::Store::Batch>> parts;
    for (std::size_t i = start; i < end; ++i) parts.emplace_back(Status::Internal("not computed"));
    tbb::parallel_for(start, end, [&](std::size_t i) {
      const MeshId id = todo[i];
      storage::Store::Batch b;
      Result<Mesh> mesh = store_->ReadGeometry(nullptr, id);
      Result<ShapeDescription> d = mesh.ok() ? Describe(*mesh, fsd_only) : Result<ShapeDescription>(mesh.status());
      if (!d.ok()) {
        parts[i - start] = d.status().WithContext("mesh " + std::to_string(id));
        return;
      }
      for (std::size_t k = 0; k < scales; ++k) {
        const auto scale = static_cast<std::uint8_t>(k);
        Result<storage::DescriptorBlock> hsd = store_->ReadDescriptor(nullptr, DescriptorKind::kRawHsd, scale, id);
        if (!hsd.ok()) {
          parts[i - start] = hsd.status();
          return;
        }
        for (DescriptorType t : kTypes) {
          const engine::PcaModel& model = next->Find(t, k)->model;
          const DescriptorMatrix input = t == DescriptorType::kSd    ? SdOfHsd(hsd->values)
                                         : t == DescriptorType::kHsd ? hsd->values
                                                                     : d->fsd[k];
          b.PutDescriptor(storage::PcaKind(t), scale, id, {model.Project(input), StoredAsHalf(t), generation});
        }
      }
      parts[i - start] = std::move(b);
    });
    // The meshes of a group go into one atomic write.
    storage::Store::Batch batch;
    for (auto& part : parts) {
      if (!part.ok()) return part.status();
      batch.Append(std::move(part).value());
    }
    SHAPEDB_RETURN_IF_ERROR(store_->Write(batch, false));
    done += end - start;
    report.meshes_compressed += end - start;
    if (options.progress && !options.progress(done, total)) {
      return Status::Cancelled("build cancelled after " + std::to_string(done) + " of " + std::to_string(total) +
                               " meshes; run it again to resume");
    }
  }
  if (!next->state.complete) {
    auto finished = std::make_shared<PcaSet>(*next);
    finished->state.complete = true;
    finished->state.completed_unix_ms = NowUnixMs();
    storage::Store::Batch last;
    last.Put(storage::Family::kModels, storage::kPcaStateKey, storage::EncodePcaState(finished->state));
    SHAPEDB_RETURN_IF_ERROR(store_->Write(last, true));
    std::lock_guard<std::mutex> pl(pca_mu_);
    pca_ = finished;
  }
  report.compress_seconds = Since(compress_start);
  SHAPEDB_RETURN_IF_ERROR(BuildDistinction(options, &report));
  return report;
}

}  // namespace shapedb
