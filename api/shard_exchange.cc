#include "api/shard_exchange.h"

#include <algorithm>

#include "api/wire.h"
#include "engine/common/parallel.h"

namespace shapedb {
namespace {

// A shard's part of a write: the batch, as one atomic store write (one shard) or in the steps
// of a commit across shards.
class StoreWrite final : public ShardWrite {
 public:
  StoreWrite(storage::Store* store, const storage::Store::Batch* batch) : store_(store), batch_(batch) {}
  Status Direct(bool sync) override { return batch_->empty() ? Status::OK() : store_->Write(*batch_, sync); }
  Status Prepare(std::uint64_t generation) override {
    storage::Store::Batch pending;
    pending.PutPending(generation, *batch_);
    return store_->Write(pending, /*sync=*/true);
  }
  Status Apply(std::uint64_t generation) override {
    // The batch as it was prepared, the pending record gone and the generation applied: all in
    // one atomic write, so that a replay after a failure applies it once.
    SHAPEDB_ASSIGN_OR_RETURN(storage::Store::Batch apply, storage::Store::Batch::Decode(batch_->Encode()));
    apply.DeletePending();
    apply.PutAppliedGeneration(generation);
    return store_->Write(apply, /*sync=*/true);
  }

 private:
  storage::Store* store_;
  const storage::Store::Batch* batch_;
};

}  // namespace

Status CommitEverywhere(Shards& shards, storage::Store* store, const storage::Store::Batch& batch, bool sync) {
  // Shards commit together, or none of them when every part is empty.
  if (!shards.single() && shards.Sum(batch.empty() ? 0 : 1) == 0) return Status::OK();
  StoreWrite write(store, &batch);
  return shards.Commit(write, sync);
}

Result<std::vector<std::pair<MeshId, std::string>>> AllClassified(
    Shards& shards, const std::vector<std::pair<MeshId, std::string>>& mine) {
  if (shards.single()) return mine;
  ByteWriter w;
  w.Put<std::uint64_t>(mine.size());
  for (const auto& [id, cls] : mine) {
    w.Put(id);
    w.PutString(cls);
  }
  std::vector<std::pair<MeshId, std::string>> all;
  const Status decoded = ForEachPart(shards.AllGather(w.Take()), [&](std::size_t, ByteReader& r) -> Status {
    std::uint64_t n = 0;
    SHAPEDB_RETURN_IF_ERROR(r.Get(&n));
    for (std::uint64_t i = 0; i < n; ++i) {
      std::pair<MeshId, std::string> m;
      SHAPEDB_RETURN_IF_ERROR(r.Get(&m.first));
      SHAPEDB_RETURN_IF_ERROR(r.GetString(&m.second));
      all.push_back(std::move(m));
    }
    return Status::OK();
  });
  SHAPEDB_RETURN_IF_ERROR(shards.Agree(decoded));
  std::sort(all.begin(), all.end());
  return all;
}

Status ForEachRemoteBlock(Shards& shards, const std::vector<MeshId>& ids,
                          const std::vector<std::vector<std::vector<float>>>& rows, const TakeBlock& take) {
  if (shards.single()) return Status::OK();
  ByteWriter w;
  w.PutVector(ids);
  w.Put<std::uint64_t>(rows.size());
  for (const auto& per_scale : rows) {
    for (const std::vector<float>& r : per_scale) w.PutVector(r);
  }
  std::string block = w.Take();
  for (std::uint32_t step = 1; step < shards.count(); ++step) {
    block = shards.RingShift(block);
    std::vector<MeshId> their_ids;
    std::vector<std::vector<std::vector<float>>> their_rows;
    Status got = [&]() -> Status {
      ByteReader r(block);
      SHAPEDB_RETURN_IF_ERROR(r.GetVector(&their_ids));
      std::uint64_t scales = 0;
      SHAPEDB_RETURN_IF_ERROR(r.Get(&scales));
      if (scales != rows.size()) return Status::Corruption("the shards keep lists at different scales");
      their_rows.assign(scales, std::vector<std::vector<float>>(their_ids.size()));
      for (auto& per_scale : their_rows) {
        for (std::vector<float>& v : per_scale) SHAPEDB_RETURN_IF_ERROR(r.GetVector(&v));
      }
      return Status::OK();
    }();
    if (got.ok()) {
      got = engine::ParallelForStatus(0, their_rows.size(),
                                      [&](std::size_t k) { return take(k, their_ids, their_rows[k]); });
    }
    SHAPEDB_RETURN_IF_ERROR(shards.Agree(got));
  }
  return Status::OK();
}

Result<std::vector<std::vector<std::vector<index::MeshNeighbor>>>> SearchAgainEverywhere(
    Shards& shards, const std::vector<std::unique_ptr<index::RListMaintainer>>& scales,
    const std::vector<std::vector<index::Label>>& again) {
  // Every shard's short lists with their descriptors, to every shard.
  ByteWriter w;
  for (std::size_t k = 0; k < scales.size(); ++k) {
    w.PutVector(again[k]);
    const int d = scales[k]->dimension();
    for (const index::Label& x : again[k]) {
      const float* row = scales[k]->Descriptor(x);
      w.PutVector(row == nullptr ? std::vector<float>() : std::vector<float>(row, row + d));
    }
  }
  // Per asking shard and scale: the labels and their descriptors.
  struct Asked {
    std::vector<std::vector<index::Label>> labels;
    std::vector<std::vector<std::vector<float>>> rows;
  };
  std::vector<Asked> asked(shards.count());
  Status decoded = ForEachPart(shards.AllGather(w.Take()), [&](std::size_t s, ByteReader& r) -> Status {
    asked[s].labels.resize(scales.size());
    asked[s].rows.resize(scales.size());
    for (std::size_t k = 0; k < scales.size(); ++k) {
      SHAPEDB_RETURN_IF_ERROR(r.GetVector(&asked[s].labels[k]));
      asked[s].rows[k].resize(asked[s].labels[k].size());
      for (std::vector<float>& row : asked[s].rows[k]) {
        SHAPEDB_RETURN_IF_ERROR(r.GetVector(&row));
        if (row.size() != static_cast<std::size_t>(scales[k]->dimension())) {
          return Status::Corruption("a list searched again has no descriptor of the scale's dimension");
        }
      }
    }
    return Status::OK();
  });
  SHAPEDB_RETURN_IF_ERROR(shards.Agree(decoded));
  // This shard's nearest meshes to every one of them, by asking shard, scale and label.
  ByteWriter answer;
  for (const Asked& a : asked) {
    for (std::size_t k = 0; k < scales.size(); ++k) {
      std::vector<float> rows;
      std::vector<std::uint64_t> exclude;
      for (std::size_t i = 0; i < a.labels[k].size(); ++i) {
        rows.insert(rows.end(), a.rows[k][i].begin(), a.rows[k][i].end());
        exclude.push_back(a.labels[k][i].mesh);
      }
      for (const auto& list : scales[k]->NearestHere(rows, exclude, scales[k]->capacity())) answer.PutVector(list);
    }
  }
  // This shard's lists: the nearest of every shard's nearest (each mesh is on one shard).
  const std::uint32_t me = shards.index();
  std::vector<std::vector<std::vector<index::MeshNeighbor>>> lists(scales.size());
  for (std::size_t k = 0; k < scales.size(); ++k) lists[k].resize(again[k].size());
  const Status merged = ForEachPart(shards.AllGather(answer.Take()), [&](std::size_t, ByteReader& r) -> Status {
    std::vector<index::MeshNeighbor> part;
    for (std::uint32_t s = 0; s < shards.count(); ++s) {
      for (std::size_t k = 0; k < scales.size(); ++k) {
        for (std::size_t i = 0; i < asked[s].labels[k].size(); ++i) {
          SHAPEDB_RETURN_IF_ERROR(r.GetVector(&part));
          if (s == me) lists[k][i].insert(lists[k][i].end(), part.begin(), part.end());
        }
      }
    }
    return Status::OK();
  });
  SHAPEDB_RETURN_IF_ERROR(shards.Agree(merged));
  for (std::size_t k = 0; k < scales.size(); ++k) {
    for (auto& list : lists[k]) {
      std::sort(list.begin(), list.end());
      list.resize(std::min(list.size(), scales[k]->capacity()));
    }
  }
  return lists;
}

}  // namespace shapedb
