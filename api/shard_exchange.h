// The exchanges of maintained distinction between the shards of a database (api/shards.h),
// shared by its load, its writes, a build and the deep check. Each is a collective; with one
// shard each is the identity or does nothing.
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "api/shards.h"
#include "api/wire.h"
#include "engine/pds/features.h"
#include "index/rlist_maintainer.h"
#include "shapedb/types.h"
#include "storage/store.h"

namespace shapedb {

// A query's features at one scale, exactly (GetFeatures derives the rest again by Finish).
void PutFeatures(ByteWriter* w, const engine::PdsFeatures& f);
[[nodiscard]] Status GetFeatures(ByteReader* r, engine::PdsFeatures* f);

// Commits a write, each shard passing its own part of it (one atomic store write with one
// shard; nothing when every part is empty): the commit point of every write of a database.
[[nodiscard]] Status CommitEverywhere(Shards& shards, storage::Store* store, const storage::Store::Batch& batch,
                                      bool sync);

// Every shard's classified meshes (mesh, class), merged in id order, on every shard.
[[nodiscard]] Result<std::vector<std::pair<MeshId, std::string>>> AllClassified(
    Shards& shards, const std::vector<std::pair<MeshId, std::string>>& mine);

// The other shards' blocks of rows, one shard's at a time round the ring: `ids` are the meshes
// this shard holds and rows[k][i] the #P by d rows of ids[i] at scale k; take(k, ids, rows)
// runs for every other shard's block at every scale (the scales in parallel). With one shard
// it never runs.
using TakeBlock = std::function<Status(std::size_t scale, const std::vector<MeshId>& ids,
                                       const std::vector<std::vector<float>>& rows)>;
[[nodiscard]] Status ForEachRemoteBlock(Shards& shards, const std::vector<MeshId>& ids,
                                        const std::vector<std::vector<std::vector<float>>>& rows,
                                        const TakeBlock& take);

// The lists a removal left short on each shard (again[k]: labels held here at scale k),
// searched again over every shard's meshes: per scale and label, its new contents (the nearest
// R + spare meshes of all shards but its own).
[[nodiscard]] Result<std::vector<std::vector<std::vector<index::MeshNeighbor>>>> SearchAgainEverywhere(
    Shards& shards, const std::vector<std::unique_ptr<index::RListMaintainer>>& scales,
    const std::vector<std::vector<index::Label>>& again);

}  // namespace shapedb

namespace shapedb {

// root's result on every shard: `local` where it is root's, elsewhere the status root got or
// the value decode(encode(value)) gives. With one shard, `local`.
template <class T, class Encode, class Decode>
[[nodiscard]] Result<T> ShareResult(Shards& shards, std::uint32_t root, Result<T> local, Encode&& encode,
                                    Decode&& decode) {
  if (shards.single()) return local;
  const bool mine = shards.index() == root;
  ByteWriter w;
  if (mine) {
    PutStatus(&w, local.status());
    if (local.ok()) w.PutString(encode(*local));
  }
  const std::string bytes = shards.Broadcast(w.Take(), root);
  if (mine) return local;
  ByteReader r(bytes);
  Status sent;
  SHAPEDB_RETURN_IF_ERROR(GetStatus(&r, &sent));
  SHAPEDB_RETURN_IF_ERROR(sent);
  std::string body;
  SHAPEDB_RETURN_IF_ERROR(r.GetString(&body));
  return decode(body);
}

}  // namespace shapedb
