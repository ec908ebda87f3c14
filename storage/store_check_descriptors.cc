// Check of the describing families: every mesh has its samples, raw HSD per scale and global
// descriptors, compressed descriptors of the current PCA generation once a build completed;
// nothing is orphaned; every record decodes with the dimensions its kind requires.
#include <algorithm>
#include <map>
#include <set>

#include "engine/descriptors/global_descriptors.h"
#include "engine/descriptors/region_descriptors.h"
#include "storage/store.h"

namespace shapedb::storage {
namespace {

int GlobalDim(DescriptorKind kind) {
  return kind == DescriptorKind::kGhsd ? engine::kHsdDim : engine::kGlobalHistogramBins;
}

}  // namespace

Status Store::CheckDescriptorFamilies(const Snapshot* snap, const std::vector<MeshId>& meshes,
                                      const std::function<void(std::string)>& problem, CheckReport* report) const {
  const auto exists = [&](MeshId id) { return std::binary_search(meshes.begin(), meshes.end(), id); };
  // models: the configuration, the PCA state and bases.
  SHAPEDB_ASSIGN_OR_RETURN(std::optional<std::string> raw_config, GetRaw(snap, Family::kModels, kDescriptorConfigKey));
  if (!raw_config) {
    problem("models: the descriptor configuration is missing");
    return Status::OK();
  }
  Result<DescriptorConfig> config = DecodeDescriptorConfig(*raw_config);
  if (!config.ok()) {
    problem("models['" + std::string(kDescriptorConfigKey) + "']: " + config.status().ToString());
    return Status::OK();
  }
  ++report->records;
  const std::size_t scales = config->options.scales.size();
  const auto points = static_cast<Eigen::Index>(config->options.points);
  PcaState state;
  std::map<std::pair<int, int>, int> output_dim;  // (type, scale) -> k
  SHAPEDB_RETURN_IF_ERROR(ForEachRaw(snap, Family::kModels, [&](std::string_view key, std::string_view value) {
    const std::string k(key);
    // Other records of this family (likelihood models, distinction state) are checked with
    // the distinction families.
    if (k == kDescriptorConfigKey || !k.starts_with("pca/")) return Status::OK();
    if (k == kPcaStateKey) {
      Result<PcaState> s = DecodePcaState(value);
      if (!s.ok())
        problem("models['pca/state']: " + s.status().ToString());
      else
        state = *s;
      ++report->records;
      return Status::OK();
    }
    Result<PcaRecord> p = DecodePca(value);
    if (!p.ok()) {
      problem("models['" + k + "']: " + p.status().ToString());
      return Status::OK();
    }
    ++report->records;
    if (k != PcaKey(p->type, p->scale_index) || p->scale_index >= scales ||
        p->model.input_dim() != DescriptorDimension(p->type)) {
      problem("models['" + k + "']: basis for " + DescriptorTypeName(p->type) + " at scale index " +
              std::to_string(p->scale_index) + " with input dimension " + std::to_string(p->model.input_dim()) +
              " does not fit its key or the configuration");
      return Status::OK();
    }
    output_dim[{static_cast<int>(p->type), p->scale_index}] = p->model.output_dim();
    return Status::OK();
  }));
  if (state.complete && output_dim.size() != static_cast<std::size_t>(kDescriptorTypeCount) * scales) {
    problem("models: PCA generation " + std::to_string(state.generation) + " is complete but has " +
            std::to_string(output_dim.size()) + " of " + std::to_string(kDescriptorTypeCount * scales) + " bases");
  }

  // samples
  std::set<MeshId> with_samples;
  SHAPEDB_RETURN_IF_ERROR(ForEachRaw(snap, Family::kSamples, [&](std::string_view key, std::string_view value) {
    MeshId id = 0;
    if (!ParseMeshKey(key, &id)) {
      problem("samples: malformed key");
      return Status::OK();
    }
    const std::string where = "samples[" + std::to_string(id) + "]";
    Result<SampleRecord> s = DecodeSamples(value);
    if (!s.ok()) {
      problem(where + ": " + s.status().ToString());
      return Status::OK();
    }
    ++report->records;
    if (!exists(id)) problem(where + ": orphaned (no mesh record)");
    if (s->positions.rows() != points) {
      problem(where + ": " + std::to_string(s->positions.rows()) + " points, the configuration says " +
              std::to_string(points));
    }
    with_samples.insert(id);
    return Status::OK();
  }));

  // descriptors
  std::map<MeshId, std::set<std::pair<int, int>>> present;  // mesh -> (kind, scale)
  SHAPEDB_RETURN_IF_ERROR(ForEachRaw(snap, Family::kDescriptors, [&](std::string_view key, std::string_view value) {
    std::uint8_t kind = 0, scale = 0;
    MeshId id = 0;
    if (!ParseDescriptorKey(key, &kind, &scale, &id)) {
      problem("descriptors: malformed key");
      return Status::OK();
    }
    const auto k = static_cast<DescriptorKind>(kind);
    const std::string where = std::string("descriptors[") + KindName(k) + ", scale " + std::to_string(scale) +
                              ", mesh " + std::to_string(id) + "]";
    Result<DescriptorBlock> b = DecodeDescriptorBlock(value);
    if (!b.ok()) {
      problem(where + ": " + b.status().ToString());
      return Status::OK();
    }
    ++report->records;
    if (!exists(id)) {
      problem(where + ": orphaned (no mesh record)");
      return Status::OK();
    }
    Eigen::Index rows = points, cols = 0;
    bool scale_ok = scale < scales;
    switch (k) {
      case DescriptorKind::kRawHsd: cols = engine::kHsdDim; break;
      case DescriptorKind::kPcaSd:
      case DescriptorKind::kPcaHsd:
      case DescriptorKind::kPcaFsd: {
        const int type = kind - 1;
        const auto it = output_dim.find({type, scale});
        cols = it == output_dim.end() ? -1 : it->second;
        if (state.complete && b->pca_generation != state.generation) {
          problem(where + ": compressed with generation " + std::to_string(b->pca_generation) + ", the current is " +
                  std::to_string(state.generation));
        }
        break;
      }
      case DescriptorKind::kGhsd:
      case DescriptorKind::kD2:
      case DescriptorKind::kShells:
        rows = 1;
        cols = GlobalDim(k);
        scale_ok = scale == 0;
        break;
    }
    if (!scale_ok) problem(where + ": scale index beyond the configuration's " + std::to_string(scales));
    if (b->values.rows() != rows || b->values.cols() != cols) {
      problem(where + ": " + std::to_string(b->values.rows()) + " x " + std::to_string(b->values.cols()) +
              ", expected " + std::to_string(rows) + " x " + std::to_string(cols));
    }
    present[id].insert({kind, scale});
    return Status::OK();
  }));

  for (MeshId id : meshes) {
    const std::string where = "meshes[" + std::to_string(id) + "]";
    if (!with_samples.contains(id)) problem(where + ": samples are missing");
    const auto& have = present[id];
    for (std::size_t s = 0; s < scales; ++s) {
      const int scale = static_cast<int>(s);
      if (!have.contains({static_cast<int>(DescriptorKind::kRawHsd), scale})) {
        problem(where + ": raw HSD at scale index " + std::to_string(s) + " is missing");
      }
      if (!state.complete) continue;
      for (int t = 0; t < kDescriptorTypeCount; ++t) {
        const int kind = static_cast<int>(PcaKind(static_cast<DescriptorType>(t)));
        if (!have.contains({kind, scale})) {
          problem(where + ": " + KindName(static_cast<DescriptorKind>(kind)) + " at scale index " + std::to_string(s) +
                  " is missing");
        }
      }
    }
    for (DescriptorKind g : {DescriptorKind::kGhsd, DescriptorKind::kD2, DescriptorKind::kShells}) {
      if (!have.contains({static_cast<int>(g), 0})) problem(where + ": " + KindName(g) + " is missing");
    }
  }
  return Status::OK();
}

}  // namespace shapedb::storage
