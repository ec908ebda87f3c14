// What the write path carries: the PCA bases of one generation, and a mesh prepared for its
// insert (validated, measured, described and compressed outside the writer lock).
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <utility>

#include "shapedb/descriptors.h"
#include "shapedb/mesh.h"
#include "shapedb/types.h"
#include "storage/descriptor_codec.h"

namespace shapedb {

// The PCA bases of one generation, immutable once published.
struct PcaSet {
  storage::PcaState state;
  // (type, scale index) -> basis.
  std::map<std::pair<int, int>, storage::PcaRecord> bases;

  [[nodiscard]] const storage::PcaRecord* Find(DescriptorType type, std::size_t scale) const {
    const auto it = bases.find({static_cast<int>(type), static_cast<int>(scale)});
    return it == bases.end() ? nullptr : &it->second;
  }
};

// The database's current bases: replaced whole by a build, read by everyone. Thread-safe.
class CurrentPca {
 public:
  explicit CurrentPca(std::shared_ptr<const PcaSet> set) : set_(std::move(set)) {}
  [[nodiscard]] std::shared_ptr<const PcaSet> Get() const {
    std::lock_guard<std::mutex> lock(mu_);
    return set_;
  }
  void Publish(std::shared_ptr<const PcaSet> set) {
    std::lock_guard<std::mutex> lock(mu_);
    set_ = std::move(set);
  }

 private:
  mutable std::mutex mu_;
  std::shared_ptr<const PcaSet> set_;  // guarded by mu_
};

// A mesh ready to commit: validated geometry, its record without an id yet, and its
// descriptors.
struct PreparedMesh {
  Mesh mesh;
  MeshInfo info;
  ShapeDescription description;
  GlobalDescriptors global;
  // The compressed descriptors exactly as the store keeps them (StoredCompression), by
  // (descriptor type, scale index), computed with the PCA bases of `compressed_generation`
  // while preparing, outside the writer lock; recomputed at commit if the bases changed.
  std::map<std::pair<int, int>, DescriptorMatrix> compressed;
  std::optional<std::uint64_t> compressed_generation;  // nullopt: not compressed
  // Whether this shard holds the mesh (its id maps here) and so described it; a mesh of
  // another shard is known here by its record's name and class alone (api/shards.h).
  bool held = true;
  // The insert may create info.class_name (InsertOptions::create_class).
  bool create_class = false;
};

// The l = 0 column of every shell of an HSD matrix (#P by 512): the SD (#P by 32).
[[nodiscard]] DescriptorMatrix SdOfHsd(const DescriptorMatrix& hsd);
// Rounds every value to float16 and back: what a raw HSD becomes once stored.
[[nodiscard]] DescriptorMatrix RoundToHalf(const DescriptorMatrix& m);
// Scale k's compressed descriptors of type t of a described mesh, bit for bit what an insert
// stores (#P by the basis's output dimension): the input rounded as stored (HSD), the output
// rounded when stored as float16 (FSD). Needs d's descriptors of that type.
[[nodiscard]] Result<DescriptorMatrix> StoredCompression(const storage::PcaRecord& basis, DescriptorType t,
                                                         const ShapeDescription& d, std::size_t k);
// Fills p->compressed for every basis of a complete PCA set (clears it otherwise), unless it
// was already computed with this generation.
[[nodiscard]] Status Compress(PreparedMesh* p, const PcaSet* pca);

}  // namespace shapedb
