// The comparison of a sharded database's shards with one database of the same meshes, record
// by record (tests/mpi): what may differ is cleared (timestamps, timings, the id counter), and
// the shards' own commit records are not the database's.
#pragma once

#include <map>
#include <string>
#include <vector>

#include "storage/codec.h"
#include "storage/descriptor_codec.h"
#include "storage/distinction_codec.h"
#include "storage/keys.h"
#include "tests/store_dump.h"

namespace shapedb::testing {

// The families whose records belong to one mesh (on its shard alone), and those every shard
// holds alike.
inline bool PerMesh(const std::string& family) { return family != "meta" && family != "classes" && family != "models"; }

// A record with what may differ between two databases of the same meshes (timestamps,
// timings, the id counter) cleared.
inline std::string Normalized(const std::string& family, const std::string& key, const std::string& value) {
  if (family == "meta") {
    Result<storage::DatabaseMeta> m = storage::DecodeMeta(value);
    if (!m.ok()) return value;
    m->next_mesh_id = 0;
    m->created_unix_ms = 0;
    return storage::EncodeMeta(*m);
  }
  if (family == "meshes") {
    Result<MeshInfo> m = storage::DecodeMesh(value);
    if (!m.ok()) return value;
    m->inserted_unix_ms = 0;
    return storage::EncodeMesh(*m);
  }
  if (family == "models" && key == storage::kPcaStateKey) {
    Result<storage::PcaState> s = storage::DecodePcaState(value);
    if (!s.ok()) return value;
    s->started_unix_ms = s->completed_unix_ms = 0;
    return storage::EncodePcaState(*s);
  }
  if (family == "models" && key == storage::kDistinctionStateKey) {
    Result<storage::DistinctionState> s = storage::DecodeDistinctionState(value);
    if (!s.ok()) return value;
    s->built_unix_ms = 0;
    s->seconds = 0;
    return storage::EncodeDistinctionState(*s);
  }
  return value;
}

// Every difference between the one database and the shards, as readable lines (a few per
// family at most).
inline std::vector<std::string> Differences(const StoreDump& single, std::vector<StoreDump> shards) {
  std::vector<std::string> out;
  // A shard's own commit records are not the database's.
  for (StoreDump& s : shards) {
    s["meta"].erase(std::string(storage::kAppliedKey));
    s["meta"].erase(std::string(storage::kPendingKey));
  }
  for (const auto& [family, records] : single) {
    int reported = 0;
    const auto problem = [&](const std::string& what) {
      if (reported++ < 5) out.push_back(family + ": " + what);
    };
    if (PerMesh(family)) {
      std::map<std::string, std::pair<std::string, std::size_t>> united;  // key -> value, shard
      for (std::size_t s = 0; s < shards.size(); ++s) {
        for (const auto& [k, v] : shards[s].at(family)) {
          if (!united.emplace(k, std::make_pair(v, s)).second) problem("a key is on two shards");
        }
      }
      for (const auto& [k, v] : records) {
        const auto it = united.find(k);
        if (it == united.end()) {
          problem("a record of the one database is on no shard");
        } else if (Normalized(family, k, it->second.first) != Normalized(family, k, v)) {
          problem("a record on shard " + std::to_string(it->second.second) + " differs");
        }
      }
      if (united.size() != records.size()) {
        problem(std::to_string(united.size()) + " records on the shards, " + std::to_string(records.size()) +
                " in the one database");
      }
      continue;
    }
    for (std::size_t s = 0; s < shards.size(); ++s) {
      const auto& theirs = shards[s].at(family);
      if (theirs.size() != records.size()) problem("shard " + std::to_string(s) + " holds another number of records");
      for (const auto& [k, v] : records) {
        const auto it = theirs.find(k);
        if (it == theirs.end()) {
          problem("shard " + std::to_string(s) + " lacks a record");
        } else if (Normalized(family, k, it->second) != Normalized(family, k, v)) {
          problem("shard " + std::to_string(s) + " differs at key " + k);
        }
      }
    }
  }
  return out;
}

}  // namespace shapedb::testing
