// Check of the analysis families: distinction, RTD and feature records decode, belong to a
// stored mesh and fit the configuration; when the last distinction build is complete, every
// mesh has all three at every scale with its generation, and every scale its likelihood model.
#include <algorithm>
#include <map>
#include <set>

#include "storage/distinction_codec.h"
#include "storage/store.h"

namespace shapedb::storage {

Status Store::CheckDistinctionFamilies(const Snapshot* snap, const std::vector<MeshId>& meshes,
                                       const std::function<bool(MeshId)>& elsewhere,
                                       const std::function<void(std::string)>& problem, CheckReport* report) const {
  const auto exists = [&](MeshId id) { return std::binary_search(meshes.begin(), meshes.end(), id); };
  const auto listable = [&](MeshId id) { return exists(id) || (elsewhere && elsewhere(id)); };
  SHAPEDB_ASSIGN_OR_RETURN(std::optional<std::string> raw_config, GetRaw(snap, Family::kModels, kDescriptorConfigKey));
  if (!raw_config) return Status::OK();  // reported by the descriptor check
  Result<DescriptorConfig> config = DecodeDescriptorConfig(*raw_config);
  if (!config.ok()) return Status::OK();
  const std::size_t scales = config->options.scales.size();
  const auto points = static_cast<std::size_t>(config->options.points);

  DistinctionState state;
  SHAPEDB_ASSIGN_OR_RETURN(std::optional<std::string> raw_state, GetRaw(snap, Family::kModels, kDistinctionStateKey));
  if (raw_state) {
    Result<DistinctionState> s = DecodeDistinctionState(*raw_state);
    if (!s.ok())
      problem("models['distinction/state']: " + s.status().ToString());
    else
      state = *s;
    ++report->records;
  }
  for (std::size_t k = 0; k < scales; ++k) {
    SHAPEDB_ASSIGN_OR_RETURN(std::optional<std::string> raw,
                             GetRaw(snap, Family::kModels, LikelihoodKey(static_cast<std::uint8_t>(k))));
    if (!raw) {
      if (state.complete) problem("models: likelihood model of scale index " + std::to_string(k) + " is missing");
      continue;
    }
    Result<LikelihoodModel> m = DecodeLikelihood(*raw);
    if (!m.ok()) problem("models['" + LikelihoodKey(static_cast<std::uint8_t>(k)) + "']: " + m.status().ToString());
    ++report->records;
  }

  struct Family3 {
    Family family;
    const char* name;
  };
  const Family3 families[] = {
      {Family::kDistinction, "distinction"}, {Family::kRtd, "rtd"}, {Family::kFeatures, "features"}};
  std::map<int, std::set<std::pair<MeshId, int>>> present;  // family -> (mesh, scale) of current generation
  for (const Family3& f : families) {
    SHAPEDB_RETURN_IF_ERROR(ForEachRaw(snap, f.family, [&](std::string_view key, std::string_view value) {
      std::uint8_t scale = 0;
      MeshId id = 0;
      if (!ParseScaleMeshKey(key, &scale, &id)) {
        problem(std::string(f.name) + ": malformed key");
        return Status::OK();
      }
      const std::string where =
          std::string(f.name) + "[scale " + std::to_string(scale) + ", mesh " + std::to_string(id) + "]";
      if (!exists(id)) problem(where + ": orphaned (no mesh record)");
      if (scale >= scales) problem(where + ": scale index beyond the configuration's " + std::to_string(scales));
      std::uint64_t generation = 0;
      std::string shape_problem;
      if (f.family == Family::kDistinction) {
        Result<DistinctionRecord> r = DecodeDistinction(value);
        if (!r.ok()) {
          problem(where + ": " + r.status().ToString());
          return Status::OK();
        }
        generation = r->generation;
        if (r->scores.size() != points) shape_problem = std::to_string(r->scores.size()) + " scores";
      } else if (f.family == Family::kRtd) {
        Result<RtdRecord> r = DecodeRtd(value);
        if (!r.ok()) {
          problem(where + ": " + r.status().ToString());
          return Status::OK();
        }
        generation = r->generation;
        const std::size_t rows = r->distances.size() / r->ranks.size();
        if (rows != points && rows != 0) shape_problem = std::to_string(rows) + " rows of distances";
      } else {
        Result<FeatureRecord> r = DecodeFeatures(value);
        if (!r.ok()) {
          problem(where + ": " + r.status().ToString());
          return Status::OK();
        }
        generation = r->generation;
        for (int i : r->indices) {
          if (i < 0 || static_cast<std::size_t>(i) >= points) shape_problem = "feature index " + std::to_string(i);
        }
      }
      ++report->records;
      if (!shape_problem.empty())
        problem(where + ": " + shape_problem + " do not fit " + std::to_string(points) + " points");
      if (generation == state.generation) present[static_cast<int>(f.family)].insert({id, scale});
      return Status::OK();
    }));
  }
  // Maintained R-lists: one per point, naming stored descriptors of other meshes.
  SHAPEDB_RETURN_IF_ERROR(ForEachRaw(snap, Family::kReverse, [&](std::string_view key, std::string_view value) {
    std::uint8_t scale = 0;
    MeshId id = 0;
    std::uint32_t point = 0;
    if (!ParseScaleMeshPointKey(key, &scale, &id, &point)) {
      problem("reverse: malformed key");
      return Status::OK();
    }
    const std::string where = "reverse[scale " + std::to_string(scale) + ", mesh " + std::to_string(id) + ", point " +
                              std::to_string(point) + "]";
    ++report->records;
    if (!exists(id)) problem(where + ": orphaned (no mesh record)");
    if (scale >= scales || point >= points) problem(where + ": beyond the configuration's scales or points");
    if (!state.maintained) problem(where + ": an R-list is stored but distinction is not maintained");
    Result<RListRecord> r = DecodeRList(value);
    if (!r.ok()) {
      problem(where + ": " + r.status().ToString());
      return Status::OK();
    }
    // Lists keep up to R / 2 spare entries beyond R.
    if (r->list.size() > state.truncation + state.truncation / 2) {
      problem(where + ": longer than R + R / 2 = " + std::to_string(state.truncation + state.truncation / 2));
    }
    // Lists are current only while maintained distinction is complete: after an interrupted
    // build or a change that made distinction stale they may name removed meshes, and the
    // next build replaces them.
    for (const auto& [mesh, p] : r->list) {
      if (mesh == id || p >= points || (state.complete && !listable(mesh))) {
        problem(where + ": entry (mesh " + std::to_string(mesh) + ", point " + std::to_string(p) +
                ") names no other stored descriptor");
        break;
      }
    }
    return Status::OK();
  }));
  if (!state.complete) return Status::OK();
  for (MeshId id : meshes) {
    for (const Family3& f : families) {
      for (std::size_t k = 0; k < scales; ++k) {
        if (!present[static_cast<int>(f.family)].contains({id, static_cast<int>(k)})) {
          problem("meshes[" + std::to_string(id) + "]: " + f.name + " of generation " +
                  std::to_string(state.generation) + " at scale index " + std::to_string(k) + " is missing");
        }
      }
    }
  }
  return Status::OK();
}

}  // namespace shapedb::storage
