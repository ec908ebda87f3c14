#include "api/descriptor_build.h"

#include <algorithm>
#include <array>

#include "api/wire.h"
#include "engine/common/parallel.h"
#include "engine/common/stopwatch.h"
#include "engine/descriptors/pca.h"
#include "engine/descriptors/region_descriptors.h"
#include "shapedb/fields.h"

namespace shapedb {
namespace {

using storage::DescriptorKind;

constexpr std::array<DescriptorType, 3> kTypes = {DescriptorType::kSd, DescriptorType::kHsd, DescriptorType::kFsd};
constexpr std::array<DescriptorKind, 3> kGlobalKinds = {DescriptorKind::kGhsd, DescriptorKind::kD2,
                                                        DescriptorKind::kShells};

DescriptorMatrix Row(const Eigen::VectorXf& v) { return v.transpose(); }

// Compressed FSDs (435 coordinates per region) are most of a mesh's bytes; float16 keeps
// them to ~0.44 MB per mesh at a relative precision of 1e-3, far below descriptor noise.
// The smaller SD and HSD coordinates stay float32.
bool StoredAsHalf(DescriptorType t) { return t == DescriptorType::kFsd; }

// The positions in `chosen` of the meshes this shard holds, and those meshes.
std::pair<std::vector<std::uint64_t>, std::vector<MeshId>> HeldAmong(const Shards& shards,
                                                                     const std::vector<MeshId>& chosen) {
  std::pair<std::vector<std::uint64_t>, std::vector<MeshId>> out;
  for (std::size_t i = 0; i < chosen.size(); ++i) {
    if (!shards.Owns(chosen[i])) continue;
    out.first.push_back(i);
    out.second.push_back(chosen[i]);
  }
  return out;
}

// Root's fit rows from every shard's part (per type: positions in the chosen meshes, then per
// scale their rows), in the order of the chosen meshes.
Result<FitRows> AssembleFitRows(const std::vector<std::string>& parts, std::size_t scales, int points,
                                std::size_t hsd_meshes, std::size_t fsd_meshes) {
  FitRows out;
  out.hsd_meshes = hsd_meshes;
  out.fsd_meshes = fsd_meshes;
  out.hsd.resize(scales);
  out.fsd.resize(scales);
  for (std::size_t k = 0; k < scales; ++k) {
    out.hsd[k].resize(static_cast<Eigen::Index>(hsd_meshes) * points, engine::kHsdDim);
    out.fsd[k].resize(static_cast<Eigen::Index>(fsd_meshes) * points, engine::kFsdDim);
  }
  SHAPEDB_RETURN_IF_ERROR(ForEachPart(parts, [&](std::size_t, ByteReader& r) -> Status {
    for (std::vector<DescriptorMatrix>* rows : {&out.hsd, &out.fsd}) {
      std::vector<std::uint64_t> at;
      SHAPEDB_RETURN_IF_ERROR(r.GetVector(&at));
      for (std::size_t k = 0; k < scales; ++k) {
        DescriptorMatrix part;
        SHAPEDB_RETURN_IF_ERROR(GetMatrix(&r, &part));
        DescriptorMatrix& whole = (*rows)[k];
        if (part.rows() != static_cast<Eigen::Index>(at.size()) * points || part.cols() != whole.cols()) {
          return Status::Corruption("a shard's fit rows have the wrong shape");
        }
        for (std::size_t i = 0; i < at.size(); ++i) {
          if (static_cast<Eigen::Index>(at[i] + 1) * points > whole.rows())
            return Status::Corruption("a shard's fit rows are misplaced");
          whole.middleRows(static_cast<Eigen::Index>(at[i]) * points, points) =
              part.middleRows(static_cast<Eigen::Index>(i) * points, points);
        }
      }
    }
    return Status::OK();
  }));
  return out;
}

std::string EncodeBases(const PcaSet& set) {
  ByteWriter w;
  w.PutString(storage::EncodePcaState(set.state));
  w.Put<std::uint64_t>(set.bases.size());
  for (const auto& [key, rec] : set.bases) w.PutString(storage::EncodePca(rec));
  return w.Take();
}

Result<std::shared_ptr<PcaSet>> DecodeBases(const std::string& bytes) {
  ByteReader r(bytes);
  auto set = std::make_shared<PcaSet>();
  std::string part;
  SHAPEDB_RETURN_IF_ERROR(r.GetString(&part));
  SHAPEDB_ASSIGN_OR_RETURN(set->state, storage::DecodePcaState(part));
  std::uint64_t n = 0;
  SHAPEDB_RETURN_IF_ERROR(r.Get(&n));
  for (std::uint64_t i = 0; i < n; ++i) {
    SHAPEDB_RETURN_IF_ERROR(r.GetString(&part));
    SHAPEDB_ASSIGN_OR_RETURN(storage::PcaRecord rec, storage::DecodePca(part));
    const std::pair<int, int> key{static_cast<int>(rec.type), static_cast<int>(rec.scale_index)};
    set->bases.emplace(key, std::move(rec));
  }
  return set;
}

// A new generation of bases fitted on the stored meshes `ids` (every shard's, in id order),
// written with an incomplete state (inserts store no compressed descriptors until the build
// completes). On shards, each reads the rows of the meshes it holds, shard 0 fits the bases on
// all of them in one database's order, and every shard writes them.
Result<std::shared_ptr<PcaSet>> FitBases(storage::Store* store, const storage::DescriptorConfig& config,
                                         const PcaSet& current, const std::vector<MeshId>& ids,
                                         const BuildOptions& options, Shards& shards) {
  const int points = config.options.points;
  const std::vector<MeshId> hsd_meshes = PickFitMeshes(ids, points, options.max_fit_rows);
  const std::vector<MeshId> fsd_meshes = PickFitMeshes(ids, points, options.max_fsd_fit_rows);
  std::shared_ptr<PcaSet> next;
  if (shards.single()) {
    SHAPEDB_ASSIGN_OR_RETURN(const FitRows rows, ReadFitRows(*store, config, hsd_meshes, fsd_meshes));
    SHAPEDB_ASSIGN_OR_RETURN(next, FitBasesOnRows(config, current.state.generation + 1, rows));
  } else {
    const auto [hsd_at, hsd_held] = HeldAmong(shards, hsd_meshes);
    const auto [fsd_at, fsd_held] = HeldAmong(shards, fsd_meshes);
    Result<FitRows> mine = ReadFitRows(*store, config, hsd_held, fsd_held);
    SHAPEDB_RETURN_IF_ERROR(shards.Agree(mine.status()));
    ByteWriter w;
    w.PutVector(hsd_at);
    for (const DescriptorMatrix& m : mine->hsd) PutMatrix(&w, m);
    w.PutVector(fsd_at);
    for (const DescriptorMatrix& m : mine->fsd) PutMatrix(&w, m);
    *mine = FitRows();  // the rows travel; this shard's copy is not needed again
    const std::vector<std::string> parts = shards.Gather(w.Take(), 0);
    Result<std::string> fitted = std::string();
    if (shards.index() == 0) {
      fitted = [&]() -> Result<std::string> {
        SHAPEDB_ASSIGN_OR_RETURN(const FitRows rows, AssembleFitRows(parts, config.options.scales.size(), points,
                                                                     hsd_meshes.size(), fsd_meshes.size()));
        SHAPEDB_ASSIGN_OR_RETURN(std::shared_ptr<PcaSet> set,
                                 FitBasesOnRows(config, current.state.generation + 1, rows));
        return EncodeBases(*set);
      }();
    }
    SHAPEDB_RETURN_IF_ERROR(shards.Agree(fitted.status()));
    Result<std::shared_ptr<PcaSet>> decoded = DecodeBases(shards.Broadcast(*fitted, 0));
    SHAPEDB_RETURN_IF_ERROR(shards.Agree(decoded.status()));
    next = std::move(*decoded);
  }
  SHAPEDB_RETURN_IF_ERROR(shards.Agree(WriteBases(store, *next)));
  return next;
}

}  // namespace

std::vector<MeshId> PickFitMeshes(const std::vector<MeshId>& ids, int points, int max_rows) {
  const std::size_t want =
      std::min(ids.size(), std::max<std::size_t>(2, static_cast<std::size_t>((max_rows + points - 1) / points)));
  std::vector<MeshId> chosen;
  for (std::size_t i = 0; i < want; ++i) chosen.push_back(ids[i * ids.size() / want]);
  return chosen;
}

Result<FitRows> ReadFitRows(const storage::Store& store, const storage::DescriptorConfig& config,
                            const std::vector<MeshId>& hsd_meshes, const std::vector<MeshId>& fsd_meshes) {
  const std::size_t scales = config.options.scales.size();
  const int points = config.options.points;
  FitRows out;
  out.hsd_meshes = hsd_meshes.size();
  out.fsd_meshes = fsd_meshes.size();
  std::vector<DescriptorMatrix>& hsd_rows = out.hsd;
  std::vector<DescriptorMatrix>& fsd_rows = out.fsd;
  hsd_rows.resize(scales);
  fsd_rows.resize(scales);
  for (std::size_t k = 0; k < scales; ++k) {
    hsd_rows[k].resize(static_cast<Eigen::Index>(hsd_meshes.size()) * points, engine::kHsdDim);
  }
  for (std::size_t i = 0; i < hsd_meshes.size(); ++i) {
    for (std::size_t k = 0; k < scales; ++k) {
      SHAPEDB_ASSIGN_OR_RETURN(
          storage::DescriptorBlock b,
          store.ReadDescriptor(nullptr, DescriptorKind::kRawHsd, static_cast<std::uint8_t>(k), hsd_meshes[i]));
      hsd_rows[k].middleRows(static_cast<Eigen::Index>(i) * points, points) = b.values;
    }
  }
  for (std::size_t k = 0; k < scales; ++k) {
    fsd_rows[k].resize(static_cast<Eigen::Index>(fsd_meshes.size()) * points, engine::kFsdDim);
  }
  // FSDs are never stored raw: the fit rows are described again from the geometry.
  DescriptorOptions fsd_only = config.options;
  fsd_only.sd = fsd_only.hsd = false;
  fsd_only.fsd = true;
  SHAPEDB_RETURN_IF_ERROR(engine::ParallelForStatus(0, fsd_meshes.size(), [&](std::size_t i) -> Status {
    SHAPEDB_ASSIGN_OR_RETURN(const Mesh mesh, store.ReadGeometry(nullptr, fsd_meshes[i]));
    SHAPEDB_ASSIGN_OR_RETURN(const ShapeDescription d, Describe(mesh, fsd_only));
    for (std::size_t k = 0; k < scales; ++k) {
      fsd_rows[k].middleRows(static_cast<Eigen::Index>(i) * points, points) = d.fsd[k];
    }
    return Status::OK();
  }));
  return out;
}

int CompressedDimension(DescriptorType type) {
  const DescriptorType sized_as = type == DescriptorType::kFsd ? DescriptorType::kHsd : type;
  return engine::DefaultPcaComponents(DescriptorDimension(sized_as));
}

Result<storage::PcaRecord> FitBasis(DescriptorType type, std::size_t scale_index, const DescriptorMatrix& data,
                                    std::uint64_t generation, std::uint64_t fitted_meshes) {
  engine::PcaOptions po;
  po.components = std::min<int>(CompressedDimension(type), static_cast<int>(data.rows()));
  po.seed = generation * 31 + scale_index * 3 + static_cast<std::uint64_t>(type);
  SHAPEDB_ASSIGN_OR_RETURN(engine::PcaModel model, engine::FitPca(data, po));
  storage::PcaRecord rec;
  rec.generation = generation;
  rec.type = type;
  rec.scale_index = static_cast<std::uint8_t>(scale_index);
  rec.model = std::move(model);
  rec.fitted_rows = static_cast<std::uint64_t>(data.rows());
  rec.fitted_meshes = fitted_meshes;
  return rec;
}

Result<std::shared_ptr<PcaSet>> FitBasesOnRows(const storage::DescriptorConfig& config, std::uint64_t generation,
                                               const FitRows& rows) {
  const std::size_t scales = config.options.scales.size();
  if (rows.hsd.size() != scales || rows.fsd.size() != scales) return Status::Internal("fit rows for every scale");
  auto next = std::make_shared<PcaSet>();
  next->state.generation = generation;
  next->state.complete = false;
  next->state.started_unix_ms = engine::NowUnixMs();
  for (std::size_t k = 0; k < scales; ++k) {
    const DescriptorMatrix sd_rows = SdOfHsd(rows.hsd[k]);
    for (DescriptorType t : kTypes) {
      const DescriptorMatrix& data = t == DescriptorType::kSd    ? sd_rows
                                     : t == DescriptorType::kHsd ? rows.hsd[k]
                                                                 : rows.fsd[k];
      SHAPEDB_ASSIGN_OR_RETURN(
          storage::PcaRecord rec,
          FitBasis(t, k, data, generation, t == DescriptorType::kFsd ? rows.fsd_meshes : rows.hsd_meshes));
      next->bases.emplace(std::make_pair(static_cast<int>(t), static_cast<int>(k)), std::move(rec));
    }
  }
  return next;
}

namespace {

// p's descriptors of type t at scale index k, compressed with basis as the store keeps them.
Status CompressInto(PreparedMesh* p, const storage::PcaRecord& basis, DescriptorType t, std::size_t k) {
  SHAPEDB_ASSIGN_OR_RETURN(DescriptorMatrix c, StoredCompression(basis, t, p->description, k));
  p->compressed[{static_cast<int>(t), static_cast<int>(k)}] = std::move(c);
  return Status::OK();
}

// p's compressed descriptors of type t at every scale, with set's bases of that type.
Status CompressType(PreparedMesh* p, const PcaSet& set, DescriptorType t, std::size_t scales) {
  for (std::size_t k = 0; k < scales; ++k) {
    const storage::PcaRecord* basis = set.Find(t, k);
    if (basis == nullptr) return Status::Internal("no basis to compress with");
    SHAPEDB_RETURN_IF_ERROR(CompressInto(p, *basis, t, k));
  }
  return Status::OK();
}

}  // namespace

Result<ImportBases> FitImportBases(const storage::DescriptorConfig& config, std::uint64_t generation,
                                   std::size_t count, const PrepareFiles& prepare) {
  ImportBases out;
  const BuildOptions fit;  // the rows a build with default options fits on
  const int points = config.options.points;
  const std::size_t scales = config.options.scales.size();
  std::vector<MeshId> positions(count);
  for (std::size_t i = 0; i < count; ++i) positions[i] = i;
  const std::vector<MeshId> fsd_at = PickFitMeshes(positions, points, fit.max_fsd_fit_rows);
  const std::vector<MeshId> hsd_at = PickFitMeshes(positions, points, fit.max_fit_rows);
  const auto describe = [&](const std::vector<MeshId>& at) {
    std::vector<std::size_t> todo;
    for (MeshId a : at) {
      if (out.prepared.find(a) == out.prepared.end()) todo.push_back(a);
    }
    std::vector<Result<PreparedMesh>> done = prepare(todo);
    for (std::size_t i = 0; i < todo.size(); ++i) out.prepared.emplace(todo[i], std::move(done[i]));
  };
  const auto described = [&](const std::vector<MeshId>& at) {
    std::vector<PreparedMesh*> ok;
    for (MeshId a : at) {
      const auto it = out.prepared.find(a);
      if (it != out.prepared.end() && it->second.ok()) ok.push_back(&*it->second);
    }
    return ok;
  };
  // The FSD bases first, on their fewer meshes: a raw FSD (4352 values a region and scale, ~9
  // MB a mesh at the default 128 points and 4 scales) is held only for the FSD fit, and every
  // other sampled mesh's FSD is compressed as soon as it is described and then dropped.
  describe(fsd_at);
  const std::vector<PreparedMesh*> fsd_meshes = described(fsd_at);
  if (fsd_meshes.size() < 2) return out;
  auto set = std::make_shared<PcaSet>();
  set->state.generation = generation;
  set->state.started_unix_ms = engine::NowUnixMs();
  for (std::size_t k = 0; k < scales; ++k) {
    DescriptorMatrix rows(static_cast<Eigen::Index>(fsd_meshes.size()) * points, engine::kFsdDim);
    for (std::size_t i = 0; i < fsd_meshes.size(); ++i) {
      rows.middleRows(static_cast<Eigen::Index>(i) * points, points) = fsd_meshes[i]->description.fsd[k];
    }
    SHAPEDB_ASSIGN_OR_RETURN(storage::PcaRecord rec,
                             FitBasis(DescriptorType::kFsd, k, rows, generation, fsd_meshes.size()));
    set->bases.emplace(std::make_pair(static_cast<int>(DescriptorType::kFsd), static_cast<int>(k)), std::move(rec));
  }
  const auto compress_fsd = [&](PreparedMesh* p) -> Status {
    SHAPEDB_RETURN_IF_ERROR(CompressType(p, *set, DescriptorType::kFsd, scales));
    p->description.fsd.clear();
    p->description.fsd.shrink_to_fit();
    return Status::OK();
  };
  for (PreparedMesh* p : fsd_meshes) SHAPEDB_RETURN_IF_ERROR(compress_fsd(p));
  // The SD and HSD bases' other meshes, a few at a time.
  constexpr std::size_t kGroup = 16;
  std::vector<MeshId> rest;
  for (MeshId a : hsd_at) {
    if (out.prepared.find(a) == out.prepared.end()) rest.push_back(a);
  }
  for (std::size_t start = 0; start < rest.size(); start += kGroup) {
    const std::vector<MeshId> group(rest.begin() + static_cast<std::ptrdiff_t>(start),
                                    rest.begin() + static_cast<std::ptrdiff_t>(std::min(rest.size(), start + kGroup)));
    describe(group);
    for (PreparedMesh* p : described(group)) SHAPEDB_RETURN_IF_ERROR(compress_fsd(p));
  }
  const std::vector<PreparedMesh*> hsd_meshes = described(hsd_at);
  if (hsd_meshes.size() < 2) return out;
  for (std::size_t k = 0; k < scales; ++k) {
    // As a build reads them: rounded to float16 as stored.
    DescriptorMatrix rows(static_cast<Eigen::Index>(hsd_meshes.size()) * points, engine::kHsdDim);
    for (std::size_t i = 0; i < hsd_meshes.size(); ++i) {
      rows.middleRows(static_cast<Eigen::Index>(i) * points, points) = RoundToHalf(hsd_meshes[i]->description.hsd[k]);
    }
    for (DescriptorType t : {DescriptorType::kSd, DescriptorType::kHsd}) {
      SHAPEDB_ASSIGN_OR_RETURN(
          storage::PcaRecord rec,
          FitBasis(t, k, t == DescriptorType::kSd ? SdOfHsd(rows) : rows, generation, hsd_meshes.size()));
      set->bases.emplace(std::make_pair(static_cast<int>(t), static_cast<int>(k)), std::move(rec));
    }
  }
  std::size_t fitted_on = 0;
  for (auto& [at, p] : out.prepared) {
    if (!p.ok()) continue;
    ++fitted_on;
    for (DescriptorType t : {DescriptorType::kSd, DescriptorType::kHsd}) {
      SHAPEDB_RETURN_IF_ERROR(CompressType(&*p, *set, t, scales));
    }
    p->compressed_generation = generation;
  }
  out.fitted_on = fitted_on;
  out.bases = std::move(set);
  return out;
}

Status WriteBases(storage::Store* store, const PcaSet& bases) {
  storage::Store::Batch batch;
  for (const auto& [key, rec] : bases.bases) batch.PutPca(rec);
  batch.PutPcaState(bases.state);
  return store->Write(batch, true);
}

DescriptorMatrix SdOfHsd(const DescriptorMatrix& hsd) {
  DescriptorMatrix sd(hsd.rows(), engine::kSdDim);
  for (int s = 0; s < engine::kShellCount; ++s) sd.col(s) = hsd.col(s * engine::kBandwidth);
  return sd;
}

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

Status Compress(PreparedMesh* p, const PcaSet* pca) {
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
      if (basis != nullptr) SHAPEDB_RETURN_IF_ERROR(CompressInto(p, *basis, t, k));
    }
  }
  p->compressed_generation = pca->state.generation;
  return Status::OK();
}

void AddDescriptorRecords(storage::Store::Batch* batch, MeshId id, const PreparedMesh& p, const PcaSet* pca) {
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

void DeleteDescriptorRecords(storage::Store::Batch* batch, MeshId id, const storage::DescriptorConfig& config) {
  batch->DeleteSamples(id);
  for (std::size_t k = 0; k < config.options.scales.size(); ++k) {
    const auto scale = static_cast<std::uint8_t>(k);
    batch->DeleteDescriptor(DescriptorKind::kRawHsd, scale, id);
    for (DescriptorType t : kTypes) batch->DeleteDescriptor(storage::PcaKind(t), scale, id);
  }
  for (DescriptorKind g : kGlobalKinds) batch->DeleteDescriptor(g, 0, id);
}

Status LoadDescriptorState(storage::Store* store, const Options& options, storage::DescriptorConfig* config,
                           std::shared_ptr<const PcaSet>* pca) {
  // One snapshot, so that a reader never pairs a PCA state with bases of another build.
  const auto snap = store->GetSnapshot();
  SHAPEDB_ASSIGN_OR_RETURN(std::optional<storage::DescriptorConfig> stored, store->ReadDescriptorConfig(snap.get()));
  const DescriptorOptions asked = options.descriptors.value_or(DescriptorOptions{});
  if (stored) {
    *config = std::move(*stored);
    // Options a database fixes at creation are never silently replaced by others.
    if (options.descriptors) {
      if (const std::optional<std::string_view> field = fields::FirstDifference(config->options, asked)) {
        return Status::InvalidArgument("the database was created with other descriptor options (" +
                                       std::string(*field) +
                                       " differs): open it without descriptor options to use its own");
      }
    }
  } else if (store->read_only()) {
    // A database whose first writer has not written its configuration yet: the reader
    // describes with the options it was given and writes nothing.
    SHAPEDB_RETURN_IF_ERROR(ValidateDescriptorOptions(asked));
    config->options = asked;
  } else {
    SHAPEDB_ASSIGN_OR_RETURN(const bool has_meshes, store->HasMeshes(nullptr));
    if (has_meshes) return Status::Corruption("the database holds meshes but no descriptor configuration");
    SHAPEDB_RETURN_IF_ERROR(ValidateDescriptorOptions(asked));
    config->options = asked;
    storage::Store::Batch b;
    b.PutDescriptorConfig(*config);
    SHAPEDB_RETURN_IF_ERROR(store->Write(b, true));
  }
  auto set = std::make_shared<PcaSet>();
  SHAPEDB_ASSIGN_OR_RETURN(std::optional<storage::PcaState> state, store->ReadPcaState(snap.get()));
  if (state) {
    set->state = *state;
    for (DescriptorType t : kTypes) {
      for (std::size_t k = 0; k < config->options.scales.size(); ++k) {
        SHAPEDB_ASSIGN_OR_RETURN(std::optional<storage::PcaRecord> r,
                                 store->ReadPca(snap.get(), t, static_cast<std::uint8_t>(k)));
        if (r) set->bases.emplace(std::make_pair(static_cast<int>(t), static_cast<int>(k)), std::move(*r));
      }
    }
  }
  *pca = std::move(set);
  return Status::OK();
}

Status BuildPca(storage::Store* store, const storage::DescriptorConfig& config, CurrentPca* pca,
                const BuildOptions& options, BuildReport* report, Shards& shards) {
  const engine::Stopwatch fit_time;
  std::vector<MeshId> ids;
  SHAPEDB_RETURN_IF_ERROR(shards.Agree(store->ForEachMesh(nullptr, [&](const MeshInfo& m) {
    ids.push_back(m.id);
    return Status::OK();
  })));
  // Every shard's meshes, in id order: what the bases are fitted on.
  std::vector<MeshId> all = ids;
  if (!shards.single()) {
    ByteWriter w;
    w.PutVector(ids);
    all.clear();
    SHAPEDB_RETURN_IF_ERROR(shards.Agree(ForEachPart(shards.AllGather(w.Take()), [&](std::size_t, ByteReader& r) {
      std::vector<MeshId> theirs;
      SHAPEDB_RETURN_IF_ERROR(r.GetVector(&theirs));
      all.insert(all.end(), theirs.begin(), theirs.end());
      return Status::OK();
    })));
    std::sort(all.begin(), all.end());
  }
  if (all.size() < 2) {
    return Status::FailedPrecondition("build needs at least 2 meshes, the database has " + std::to_string(all.size()));
  }
  const std::size_t scales = config.options.scales.size();
  const std::shared_ptr<const PcaSet> current = pca->Get();
  std::shared_ptr<const PcaSet> next;
  bool resumable = !current->state.complete && current->state.generation > 0 &&
                   current->bases.size() == static_cast<std::size_t>(kDescriptorTypeCount) * scales;
  for (const auto& [key, rec] : current->bases) resumable = resumable && rec.generation == current->state.generation;
  if (current->state.complete && !options.refit) {
    // The stored basis stays until an explicit refit: only meshes it has not compressed yet
    // (none, normally: inserts compress with it) are compressed below.
    next = current;
  } else if (resumable && !options.refit) {
    next = current;
    report->resumed = true;
  } else {
    SHAPEDB_ASSIGN_OR_RETURN(next, FitBases(store, config, *current, all, options, shards));
    pca->Publish(next);  // incomplete: inserts store no compressed descriptors until the build ends
  }
  report->fit_seconds = fit_time.Seconds();
  report->pca_generation = next->state.generation;

  const engine::Stopwatch compress_time;
  // Each shard compresses its own meshes (a cancellation on one stops every one after it).
  SHAPEDB_RETURN_IF_ERROR(shards.Agree(CompressMeshes(store, config, *next, ids, options, report)));
  report->meshes_compressed = shards.Sum(report->meshes_compressed);
  // The bases' state is every shard's alike, its time shard 0's.
  std::int64_t now = engine::NowUnixMs();
  if (!shards.single()) {
    ByteWriter w;
    w.Put(now);
    const std::string bytes = shards.Broadcast(w.Take(), 0);
    ByteReader r(bytes);
    SHAPEDB_RETURN_IF_ERROR(shards.Agree(r.Get(&now)));
  }
  SHAPEDB_RETURN_IF_ERROR(shards.Agree(CompleteBases(store, pca, next, now)));
  report->compress_seconds = compress_time.Seconds();
  return Status::OK();
}

Status CompressMeshes(storage::Store* store, const storage::DescriptorConfig& config, const PcaSet& bases,
                      const std::vector<MeshId>& ids, const BuildOptions& options, BuildReport* report) {
  // Compress every mesh not yet compressed with this generation, a few meshes per batch.
  const std::size_t scales = config.options.scales.size();
  const PcaSet* next = &bases;
  const std::uint64_t generation = next->state.generation;
  std::vector<MeshId> todo;
  for (MeshId id : ids) {
    Result<storage::DescriptorBlock> last =
        store->ReadDescriptor(nullptr, DescriptorKind::kPcaFsd, static_cast<std::uint8_t>(scales - 1), id);
    if (last.ok() && last->pca_generation == generation) continue;
    if (!last.ok() && !last.status().IsNotFound()) return last.status();
    todo.push_back(id);
  }
  const std::size_t total = ids.size();
  std::size_t done = total - todo.size();
  if (options.progress && !options.progress(done, total)) return Status::Cancelled("build cancelled");
  DescriptorOptions fsd_only = config.options;
  fsd_only.sd = fsd_only.hsd = false;
  fsd_only.fsd = true;
  constexpr std::size_t kGroup = 4;
  for (std::size_t start = 0; start < todo.size(); start += kGroup) {
    const std::size_t end = std::min(todo.size(), start + kGroup);
    std::vector<storage::Store::Batch> parts(end - start);
    SHAPEDB_RETURN_IF_ERROR(engine::ParallelForStatus(start, end, [&](std::size_t i) -> Status {
      const MeshId id = todo[i];
      Result<Mesh> mesh = store->ReadGeometry(nullptr, id);
      Result<ShapeDescription> d = mesh.ok() ? Describe(*mesh, fsd_only) : Result<ShapeDescription>(mesh.status());
      if (!d.ok()) return d.status().WithContext("mesh " + std::to_string(id));
      storage::Store::Batch& b = parts[i - start];
      for (std::size_t k = 0; k < scales; ++k) {
        const auto scale = static_cast<std::uint8_t>(k);
        SHAPEDB_ASSIGN_OR_RETURN(const storage::DescriptorBlock hsd,
                                 store->ReadDescriptor(nullptr, DescriptorKind::kRawHsd, scale, id));
        for (DescriptorType t : kTypes) {
          const engine::PcaModel& model = next->Find(t, k)->model;
          const DescriptorMatrix input = t == DescriptorType::kSd    ? SdOfHsd(hsd.values)
                                         : t == DescriptorType::kHsd ? hsd.values
                                                                     : d->fsd[k];
          b.PutDescriptor(storage::PcaKind(t), scale, id, {model.Project(input), StoredAsHalf(t), generation});
        }
      }
      return Status::OK();
    }));
    // The meshes of a group go into one atomic write.
    storage::Store::Batch batch;
    for (storage::Store::Batch& part : parts) batch.Append(std::move(part));
    SHAPEDB_RETURN_IF_ERROR(store->Write(batch, false));
    done += end - start;
    report->meshes_compressed += end - start;
    if (options.progress && !options.progress(done, total)) {
      return Status::Cancelled("build cancelled after " + std::to_string(done) + " of " + std::to_string(total) +
                               " meshes; run it again to resume");
    }
  }
  return Status::OK();
}

Status CompleteBases(storage::Store* store, CurrentPca* pca, const std::shared_ptr<const PcaSet>& next,
                     std::int64_t completed_unix_ms) {
  if (!next->state.complete) {
    auto finished = std::make_shared<PcaSet>(*next);
    finished->state.complete = true;
    finished->state.completed_unix_ms = completed_unix_ms;
    storage::Store::Batch last;
    last.PutPcaState(finished->state);
    SHAPEDB_RETURN_IF_ERROR(store->Write(last, true));
    pca->Publish(std::move(finished));
  }
  return Status::OK();
}

}  // namespace shapedb
