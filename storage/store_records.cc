// The store's typed records of the describing and analysis halves: descriptor configuration,
// PCA bases, distinction state, likelihood models, per-(scale, mesh) distinction, RTD and
// feature records, and R-lists. Every key of those families is built here.
#include <algorithm>
#include <array>

#include "storage/store.h"

namespace shapedb::storage {
namespace {

// Where each ScaleRecord lives, by its value.
constexpr Family kScaleRecordFamilies[] = {Family::kDistinction, Family::kRtd, Family::kFeatures};

Family FamilyOf(ScaleRecord kind) { return kScaleRecordFamilies[static_cast<std::size_t>(kind)]; }

std::string Where(std::uint8_t scale, MeshId id) {
  return " of mesh " + std::to_string(id) + " at scale index " + std::to_string(scale);
}

// Decodes an optional raw value with `decode`, naming `what` in a Corruption.
template <typename T, typename Decode>
Result<std::optional<T>> DecodeOptional(Result<std::optional<std::string>> raw, Decode decode,
                                        const std::string& what) {
  if (!raw.ok()) return raw.status();
  if (!raw->has_value()) return std::optional<T>();
  Result<T> value = decode(**raw);
  if (!value.ok()) return value.status().WithContext(what);
  return std::optional<T>(std::move(value).value());
}

}  // namespace

void Store::Batch::DeleteSamples(MeshId id) { Delete(Family::kSamples, MeshKey(id)); }
void Store::Batch::PutDescriptorConfig(const DescriptorConfig& config) {
  Put(Family::kModels, kDescriptorConfigKey, EncodeDescriptorConfig(config));
}
void Store::Batch::PutPca(const PcaRecord& basis) {
  Put(Family::kModels, PcaKey(basis.type, basis.scale_index), EncodePca(basis));
}
void Store::Batch::PutPcaState(const PcaState& state) { Put(Family::kModels, kPcaStateKey, EncodePcaState(state)); }

void Store::Batch::PutDistinctionState(const DistinctionState& state) {
  Put(Family::kModels, kDistinctionStateKey, EncodeDistinctionState(state));
}
void Store::Batch::PutLikelihood(std::uint8_t scale, const LikelihoodModel& model) {
  Put(Family::kModels, LikelihoodKey(scale), EncodeLikelihood(model));
}
void Store::Batch::PutDistinction(std::uint8_t scale, MeshId id, const DistinctionRecord& record) {
  Put(Family::kDistinction, ScaleMeshKey(scale, id), EncodeDistinction(record));
}
void Store::Batch::PutRtd(std::uint8_t scale, MeshId id, const RtdRecord& record) {
  Put(Family::kRtd, ScaleMeshKey(scale, id), EncodeRtd(record));
}
void Store::Batch::PutFeatures(std::uint8_t scale, MeshId id, const FeatureRecord& record) {
  Put(Family::kFeatures, ScaleMeshKey(scale, id), EncodeFeatures(record));
}
void Store::Batch::PutScaleRecordBytes(ScaleRecord kind, std::uint8_t scale, MeshId id, std::string_view encoded) {
  Put(FamilyOf(kind), ScaleMeshKey(scale, id), encoded);
}
void Store::Batch::DeleteScaleRecords(std::uint8_t scale, MeshId id, int points) {
  const std::string key = ScaleMeshKey(scale, id);
  for (ScaleRecord kind : {ScaleRecord::kDistinction, ScaleRecord::kRtd, ScaleRecord::kFeatures}) {
    Delete(FamilyOf(kind), key);
  }
  for (int p = 0; p < points; ++p) DeleteRList(scale, id, static_cast<std::uint32_t>(p));
}

void Store::Batch::PutRList(std::uint8_t scale, MeshId id, std::uint32_t point, const RListRecord& list) {
  Put(Family::kReverse, ScaleMeshPointKey(scale, id, point), EncodeRList(list));
}
void Store::Batch::PutRListBytes(std::uint8_t scale, MeshId id, std::uint32_t point, std::string_view encoded) {
  Put(Family::kReverse, ScaleMeshPointKey(scale, id, point), encoded);
}
void Store::Batch::MergeRListEdit(std::uint8_t scale, MeshId id, std::uint32_t point, std::string_view encoded_edit) {
  Merge(Family::kReverse, ScaleMeshPointKey(scale, id, point), encoded_edit);
}
void Store::Batch::DeleteRList(std::uint8_t scale, MeshId id, std::uint32_t point) {
  Delete(Family::kReverse, ScaleMeshPointKey(scale, id, point));
}

Result<bool> Store::HasMeshes(const Snapshot* snap) const {
  bool found = false;
  const Status scan = ForEachRaw(snap, Family::kMeshes, [&](std::string_view, std::string_view) {
    found = true;
    return Status::Cancelled("one is enough");
  });
  if (!scan.ok() && !scan.IsCancelled()) return scan;
  return found;
}

Result<std::optional<DescriptorConfig>> Store::ReadDescriptorConfig(const Snapshot* snap) const {
  return DecodeOptional<DescriptorConfig>(GetRaw(snap, Family::kModels, kDescriptorConfigKey), DecodeDescriptorConfig,
                                          "descriptor configuration");
}

Result<std::optional<PcaState>> Store::ReadPcaState(const Snapshot* snap) const {
  return DecodeOptional<PcaState>(GetRaw(snap, Family::kModels, kPcaStateKey), DecodePcaState, "PCA state");
}

Result<std::optional<PcaRecord>> Store::ReadPca(const Snapshot* snap, DescriptorType type, std::uint8_t scale) const {
  return DecodeOptional<PcaRecord>(
      GetRaw(snap, Family::kModels, PcaKey(type, scale)), DecodePca,
      std::string("PCA basis of ") + DescriptorTypeName(type) + " at scale index " + std::to_string(scale));
}

Result<std::optional<DistinctionState>> Store::ReadDistinctionState(const Snapshot* snap) const {
  return DecodeOptional<DistinctionState>(GetRaw(snap, Family::kModels, kDistinctionStateKey), DecodeDistinctionState,
                                          "distinction state");
}

Result<std::optional<LikelihoodModel>> Store::ReadLikelihood(const Snapshot* snap, std::uint8_t scale) const {
  return DecodeOptional<LikelihoodModel>(GetRaw(snap, Family::kModels, LikelihoodKey(scale)), DecodeLikelihood,
                                         "likelihood model at scale index " + std::to_string(scale));
}

Result<std::optional<std::vector<LikelihoodModel>>> Store::ReadLikelihoodModels(const Snapshot* snap,
                                                                                std::size_t scales) const {
  std::vector<LikelihoodModel> models;
  for (std::size_t k = 0; k < scales; ++k) {
    SHAPEDB_ASSIGN_OR_RETURN(std::optional<LikelihoodModel> m, ReadLikelihood(snap, static_cast<std::uint8_t>(k)));
    if (!m) return std::optional<std::vector<LikelihoodModel>>();
    models.push_back(std::move(*m));
  }
  return std::optional<std::vector<LikelihoodModel>>(std::move(models));
}

Result<std::optional<DistinctionRecord>> Store::ReadDistinction(const Snapshot* snap, std::uint8_t scale,
                                                                MeshId id) const {
  return DecodeOptional<DistinctionRecord>(ReadScaleRecordBytes(snap, ScaleRecord::kDistinction, scale, id),
                                           DecodeDistinction, "distinction" + Where(scale, id));
}

Result<std::optional<RtdRecord>> Store::ReadRtd(const Snapshot* snap, std::uint8_t scale, MeshId id) const {
  return DecodeOptional<RtdRecord>(ReadScaleRecordBytes(snap, ScaleRecord::kRtd, scale, id), DecodeRtd,
                                   "RTD" + Where(scale, id));
}

Result<std::optional<FeatureRecord>> Store::ReadFeatures(const Snapshot* snap, std::uint8_t scale, MeshId id) const {
  return DecodeOptional<FeatureRecord>(ReadScaleRecordBytes(snap, ScaleRecord::kFeatures, scale, id), DecodeFeatures,
                                       "feature selection" + Where(scale, id));
}

Result<std::optional<std::string>> Store::ReadScaleRecordBytes(const Snapshot* snap, ScaleRecord kind,
                                                               std::uint8_t scale, MeshId id) const {
  return GetRaw(snap, FamilyOf(kind), ScaleMeshKey(scale, id));
}

Result<std::optional<RListRecord>> Store::ReadRList(const Snapshot* snap, std::uint8_t scale, MeshId id,
                                                    std::uint32_t point) const {
  return DecodeOptional<RListRecord>(GetRaw(snap, Family::kReverse, ScaleMeshPointKey(scale, id, point)), DecodeRList,
                                     "R-list of point " + std::to_string(point) + Where(scale, id));
}

Status Store::ForEachRList(const Snapshot* snap, std::uint8_t scale,
                           const std::function<Status(MeshId, std::uint32_t, RListRecord&&)>& fn) const {
  return ForEachRawWithPrefix(
      snap, Family::kReverse, std::string(1, static_cast<char>(scale)),
      [&](std::string_view key, std::string_view value) -> Status {
        std::uint8_t s = 0;
        MeshId id = 0;
        std::uint32_t point = 0;
        if (!ParseScaleMeshPointKey(key, &s, &id, &point)) {
          return Status::Corruption("malformed R-list key at scale index " + std::to_string(scale));
        }
        Result<RListRecord> list = DecodeRList(value);
        if (!list.ok()) {
          return list.status().WithContext("R-list of point " + std::to_string(point) + Where(scale, id));
        }
        return fn(id, point, std::move(list).value());
      });
}

Result<std::uint64_t> Store::CountRLists(const Snapshot* snap) const {
  std::uint64_t n = 0;
  SHAPEDB_RETURN_IF_ERROR(ForEachRaw(snap, Family::kReverse, [&](std::string_view, std::string_view) {
    ++n;
    return Status::OK();
  }));
  return n;
}

Status Store::DeleteEveryRList(Batch* batch) const {
  return ForEachRaw(nullptr, Family::kReverse, [&](std::string_view key, std::string_view) {
    batch->Delete(Family::kReverse, key);
    return Status::OK();
  });
}

Status Store::DeleteClassification(Batch* batch) const {
  for (Family f : {Family::kClasses, Family::kMembers}) {
    SHAPEDB_RETURN_IF_ERROR(ForEachRaw(nullptr, f, [&](std::string_view key, std::string_view) {
      batch->Delete(f, key);
      return Status::OK();
    }));
  }
  return Status::OK();
}

Result<std::vector<StorageItem>> Store::MeshStorage(const Snapshot* snap, const MeshInfo& info,
                                                    std::size_t scales) const {
  std::vector<StorageItem> out;
  const auto add = [&](const std::string& what, Family f, const std::string& key) -> Status {
    SHAPEDB_ASSIGN_OR_RETURN(std::optional<std::string> v, GetRaw(snap, f, key));
    if (!v) return Status::OK();
    auto it = std::find_if(out.begin(), out.end(), [&](const StorageItem& s) { return s.what == what; });
    if (it == out.end()) it = out.insert(out.end(), StorageItem{what, 0});
    it->bytes += key.size() + v->size();
    return Status::OK();
  };
  const MeshId id = info.id;
  SHAPEDB_RETURN_IF_ERROR(add("record", Family::kMeshes, MeshKey(id)));
  SHAPEDB_RETURN_IF_ERROR(add("record", Family::kNames, info.name));
  if (!info.class_name.empty())
    SHAPEDB_RETURN_IF_ERROR(add("record", Family::kMembers, MemberKey(info.class_name, id)));
  SHAPEDB_RETURN_IF_ERROR(add("geometry", Family::kGeometry, MeshKey(id)));
  SHAPEDB_RETURN_IF_ERROR(add("samples", Family::kSamples, MeshKey(id)));
  constexpr std::array<DescriptorType, 3> kTypes = {DescriptorType::kSd, DescriptorType::kHsd, DescriptorType::kFsd};
  for (std::size_t k = 0; k < scales; ++k) {
    const auto scale = static_cast<std::uint8_t>(k);
    SHAPEDB_RETURN_IF_ERROR(add("raw-hsd", Family::kDescriptors, DescriptorKey(DescriptorKind::kRawHsd, scale, id)));
    for (DescriptorType t : kTypes) {
      const DescriptorKind kind = PcaKind(t);
      SHAPEDB_RETURN_IF_ERROR(add(KindName(kind), Family::kDescriptors, DescriptorKey(kind, scale, id)));
    }
  }
  for (DescriptorKind g : {DescriptorKind::kGhsd, DescriptorKind::kD2, DescriptorKind::kShells}) {
    SHAPEDB_RETURN_IF_ERROR(add("global", Family::kDescriptors, DescriptorKey(g, 0, id)));
  }
  return out;
}

}  // namespace shapedb::storage
