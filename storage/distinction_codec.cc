#include "storage/distinction_codec.h"

#include <algorithm>
#include <cmath>

#include "engine/distinction/metrics.h"
#include "storage/capnp_util.h"
#include "storage/keys.h"

namespace shapedb::storage {
namespace {

template <typename T>
bool ReadVector(capnp::Data::Reader data, std::vector<T>* out) {
  if (data.size() % sizeof(T) != 0) return false;
  out->resize(data.size() / sizeof(T));
  return CopyBytes(data, out->data(), out->size());
}

}  // namespace

std::string ScaleMeshKey(std::uint8_t scale, std::uint64_t mesh) {
  std::string k(1, static_cast<char>(scale));
  AppendBigEndian64(&k, mesh);
  return k;
}

bool ParseScaleMeshKey(std::string_view key, std::uint8_t* scale, std::uint64_t* mesh) {
  if (key.size() != 9) return false;
  *scale = static_cast<std::uint8_t>(key[0]);
  *mesh = ReadBigEndian64(key.substr(1));
  return true;
}

std::string ScaleMeshPointKey(std::uint8_t scale, std::uint64_t mesh, std::uint32_t point) {
  std::string k = ScaleMeshKey(scale, mesh);
  k.push_back(static_cast<char>((point >> 8) & 0xff));
  k.push_back(static_cast<char>(point & 0xff));
  return k;
}

bool ParseScaleMeshPointKey(std::string_view key, std::uint8_t* scale, std::uint64_t* mesh, std::uint32_t* point) {
  if (key.size() != 11 || !ParseScaleMeshKey(key.substr(0, 9), scale, mesh)) return false;
  *point = (static_cast<std::uint32_t>(static_cast<unsigned char>(key[9])) << 8) | static_cast<unsigned char>(key[10]);
  return true;
}

std::string LikelihoodKey(std::uint8_t scale) { return "likelihood/" + std::to_string(scale); }

double LikelihoodModel::Predict(double p) const {
  if (bin_means.empty()) return 0.0;
  const auto bin =
      static_cast<std::size_t>(std::upper_bound(bin_edges.begin(), bin_edges.end(), p) - bin_edges.begin());
  return bin_means[std::min(bin, bin_means.size() - 1)];
}

std::string EncodeDistinction(const DistinctionRecord& r) {
  capnp::MallocMessageBuilder message;
  auto b = message.initRoot<sc::DistinctionRecord>();
  b.setSchemaVersion(sc::CURRENT_SCHEMA_VERSION);
  b.setGeneration(r.generation);
  b.setScores(Bytes(r.scores.data(), r.scores.size()));
  b.setLikelihood(Bytes(r.likelihood.data(), r.likelihood.size()));
  b.setPredicted(Bytes(r.predicted.data(), r.predicted.size()));
  return ToBytes(message);
}

Result<DistinctionRecord> DecodeDistinction(std::string_view bytes) {
  DistinctionRecord r;
  SHAPEDB_RETURN_IF_ERROR(Decode<sc::DistinctionRecord>(bytes, "distinction", [&](sc::DistinctionRecord::Reader in) {
    r.generation = in.getGeneration();
    if (!ReadVector(in.getScores(), &r.scores) || !ReadVector(in.getLikelihood(), &r.likelihood) ||
        !ReadVector(in.getPredicted(), &r.predicted) || r.scores.size() != r.likelihood.size() ||
        r.scores.size() != r.predicted.size()) {
      return Status::Corruption("distinction record arrays are malformed or of different lengths");
    }
    return Status::OK();
  }));
  return r;
}

std::string EncodeRtd(const RtdRecord& r) {
  capnp::MallocMessageBuilder message;
  auto b = message.initRoot<sc::RtdRecord>();
  b.setSchemaVersion(sc::CURRENT_SCHEMA_VERSION);
  b.setGeneration(r.generation);
  auto ranks = b.initRanks(static_cast<unsigned>(r.ranks.size()));
  for (unsigned i = 0; i < ranks.size(); ++i) ranks.set(i, static_cast<std::uint32_t>(r.ranks[i]));
  b.setDistances(Bytes(r.distances.data(), r.distances.size()));
  return ToBytes(message);
}

Result<RtdRecord> DecodeRtd(std::string_view bytes) {
  RtdRecord r;
  SHAPEDB_RETURN_IF_ERROR(Decode<sc::RtdRecord>(bytes, "rtd", [&](sc::RtdRecord::Reader in) {
    r.generation = in.getGeneration();
    for (std::uint32_t v : in.getRanks()) r.ranks.push_back(static_cast<int>(v));
    if (!ReadVector(in.getDistances(), &r.distances) || r.ranks.empty() || r.distances.size() % r.ranks.size() != 0) {
      return Status::Corruption("rtd record distances do not fill whole rows of ranks");
    }
    for (std::size_t i = 1; i < r.ranks.size(); ++i) {
      if (r.ranks[i] <= r.ranks[i - 1]) return Status::Corruption("rtd record ranks are not increasing");
    }
    return Status::OK();
  }));
  return r;
}

std::string EncodeFeatures(const FeatureRecord& r) {
  capnp::MallocMessageBuilder message;
  auto b = message.initRoot<sc::FeatureRecord>();
  b.setSchemaVersion(sc::CURRENT_SCHEMA_VERSION);
  b.setGeneration(r.generation);
  auto idx = b.initIndices(static_cast<unsigned>(r.indices.size()));
  for (unsigned i = 0; i < idx.size(); ++i) idx.set(i, static_cast<std::uint16_t>(r.indices[i]));
  b.setMinLength(r.min_length);
  b.setByPrediction(r.by_prediction);
  return ToBytes(message);
}

Result<FeatureRecord> DecodeFeatures(std::string_view bytes) {
  FeatureRecord r;
  SHAPEDB_RETURN_IF_ERROR(Decode<sc::FeatureRecord>(bytes, "features", [&](sc::FeatureRecord::Reader in) {
    r.generation = in.getGeneration();
    for (std::uint16_t v : in.getIndices()) r.indices.push_back(v);
    r.min_length = in.getMinLength();
    r.by_prediction = in.getByPrediction();
    return Status::OK();
  }));
  return r;
}

std::string EncodeLikelihood(const LikelihoodModel& m) {
  const auto d = static_cast<std::size_t>(m.gaussian.mean.size());
  capnp::MallocMessageBuilder message(static_cast<unsigned>(d * d + d + 256));
  auto b = message.initRoot<sc::LikelihoodRecord>();
  b.setSchemaVersion(sc::CURRENT_SCHEMA_VERSION);
  b.setGeneration(m.generation);
  b.setDim(static_cast<std::uint32_t>(d));
  b.setMean(Bytes(m.gaussian.mean.data(), d));
  b.setCovariance(Bytes(m.gaussian.covariance.data(), d * d));
  b.setRegularization(m.gaussian.regularization);
  b.setBinEdges(Bytes(m.bin_edges.data(), m.bin_edges.size()));
  b.setBinMeans(Bytes(m.bin_means.data(), m.bin_means.size()));
  b.setBinCounts(Bytes(m.bin_counts.data(), m.bin_counts.size()));
  return ToBytes(message);
}

Result<LikelihoodModel> DecodeLikelihood(std::string_view bytes) {
  LikelihoodModel m;
  SHAPEDB_RETURN_IF_ERROR(Decode<sc::LikelihoodRecord>(bytes, "likelihood", [&](sc::LikelihoodRecord::Reader in) {
    m.generation = in.getGeneration();
    const std::uint32_t d = in.getDim();
    if (d == 0 || d > 4096) return Status::Corruption("likelihood record has an impossible dimension");
    if (in.getCovariance().size() != std::uint64_t{d} * d * sizeof(m.gaussian.covariance(0, 0))) {
      return Status::Corruption("likelihood record arrays are malformed");
    }
    m.gaussian.mean.resize(d);
    m.gaussian.covariance.resize(d, d);
    if (!CopyBytes(in.getMean(), m.gaussian.mean.data(), d) ||
        !CopyBytes(in.getCovariance(), m.gaussian.covariance.data(), static_cast<std::size_t>(d) * d) ||
        !ReadVector(in.getBinEdges(), &m.bin_edges) || !ReadVector(in.getBinMeans(), &m.bin_means) ||
        !ReadVector(in.getBinCounts(), &m.bin_counts) || m.bin_means.size() != m.bin_edges.size() + 1 ||
        m.bin_counts.size() != m.bin_means.size() || !std::is_sorted(m.bin_edges.begin(), m.bin_edges.end())) {
      return Status::Corruption("likelihood record arrays are malformed");
    }
    m.gaussian.regularization = in.getRegularization();
    if (Status s = engine::FinishGaussian(&m.gaussian); !s.ok())
      return Status::Corruption("likelihood record: " + s.message());
    return Status::OK();
  }));
  return m;
}

namespace {

void PutVarint(std::uint64_t v, std::string* out) {
  while (v >= 0x80) {
    out->push_back(static_cast<char>((v & 0x7f) | 0x80));
    v >>= 7;
  }
  out->push_back(static_cast<char>(v));
}

// Reads one varint of at most 10 bytes from [*p, end); false when truncated or too long.
bool GetVarint(const std::uint8_t** p, const std::uint8_t* end, std::uint64_t* v) {
  *v = 0;
  for (int shift = 0; shift < 64 && *p < end; shift += 7) {
    const std::uint8_t byte = *(*p)++;
    if (shift == 63 && byte > 1) return false;  // beyond 64 bits
    *v |= static_cast<std::uint64_t>(byte & 0x7f) << shift;
    if ((byte & 0x80) == 0) return true;
  }
  return false;
}

// R-list entries as LEB128 varints, mesh then point.
std::string PackEntries(const std::vector<std::pair<std::uint64_t, std::uint32_t>>& entries) {
  std::string packed;
  packed.reserve(entries.size() * 4);
  for (const auto& [mesh, point] : entries) {
    PutVarint(mesh, &packed);
    PutVarint(point, &packed);
  }
  return packed;
}

Status UnpackEntries(capnp::Data::Reader packed, const char* what,
                     std::vector<std::pair<std::uint64_t, std::uint32_t>>* out) {
  const std::uint8_t* p = packed.begin();
  std::size_t i = 0;
  while (p < packed.end()) {
    std::uint64_t mesh = 0, point = 0;
    if (!GetVarint(&p, packed.end(), &mesh) || !GetVarint(&p, packed.end(), &point)) {
      return Status::Corruption(std::string(what) + " entry " + std::to_string(i) + " is truncated or overlong");
    }
    if (point > 0xffff)
      return Status::Corruption(std::string(what) + " entry " + std::to_string(i) + " names point " +
                                std::to_string(point));
    out->emplace_back(mesh, static_cast<std::uint32_t>(point));
    ++i;
  }
  return Status::OK();
}

// A first segment that holds the whole small message (root, struct, its Data field): the
// default of 1,024 zeroed words cost more than the encoding itself, hundreds of thousands of
// times per maintained write.
capnp::uint SegmentFor(std::size_t data_bytes) { return static_cast<capnp::uint>(16 + data_bytes / 8); }

}  // namespace

std::string EncodeRList(const RListRecord& r) {
  const std::string packed = PackEntries(r.list);
  capnp::MallocMessageBuilder message(SegmentFor(packed.size()));
  auto b = message.initRoot<sc::RListRecord>();
  b.setSchemaVersion(sc::CURRENT_SCHEMA_VERSION);
  b.setGeneration(r.generation);
  b.setPacked(capnp::Data::Reader(reinterpret_cast<const capnp::byte*>(packed.data()), packed.size()));
  return ToBytes(message);
}

Result<RListRecord> DecodeRList(std::string_view bytes) {
  if (bytes.starts_with(kFailedRListMerge)) {
    return Status::Corruption("r-list edits did not apply: " + std::string(bytes.substr(kFailedRListMerge.size())));
  }
  RListRecord r;
  SHAPEDB_RETURN_IF_ERROR(Decode<sc::RListRecord>(bytes, "r-list", [&](sc::RListRecord::Reader in) {
    r.generation = in.getGeneration();
    std::vector<std::uint64_t> meshes;
    std::vector<std::uint16_t> points;
    if (!ReadVector(in.getMeshes(), &meshes) || !ReadVector(in.getPoints(), &points) ||
        meshes.size() != points.size()) {
      return Status::Corruption("r-list record entries are malformed or of different lengths");
    }
    const capnp::Data::Reader packed = in.getPacked();
    if (packed.size() > 0 && !meshes.empty())
      return Status::Corruption("r-list record holds both encodings of its entries");
    for (std::size_t i = 0; i < meshes.size(); ++i) r.list.emplace_back(meshes[i], points[i]);
    return UnpackEntries(packed, "r-list record", &r.list);
  }));
  return r;
}

std::string EncodeRListEdit(const RListEdit& e) {
  const std::string packed = PackEntries(e.inserted);
  capnp::MallocMessageBuilder message(SegmentFor(packed.size()));
  auto b = message.initRoot<sc::RListEdit>();
  b.setSchemaVersion(sc::CURRENT_SCHEMA_VERSION);
  b.setGeneration(e.generation);
  b.setPosition(e.position);
  b.setErase(e.erase);
  b.setInserted(capnp::Data::Reader(reinterpret_cast<const capnp::byte*>(packed.data()), packed.size()));
  b.setLength(e.length);
  return ToBytes(message);
}

Result<RListEdit> DecodeRListEdit(std::string_view bytes) {
  RListEdit e;
  SHAPEDB_RETURN_IF_ERROR(Decode<sc::RListEdit>(bytes, "r-list edit", [&](sc::RListEdit::Reader in) {
    e.generation = in.getGeneration();
    e.position = in.getPosition();
    e.erase = in.getErase();
    e.length = in.getLength();
    return UnpackEntries(in.getInserted(), "r-list edit", &e.inserted);
  }));
  return e;
}

Status ApplyRListEdit(const RListEdit& edit, RListRecord* list) {
  auto& entries = list->list;
  if (edit.generation != list->generation) {
    return Status::Corruption("r-list edit of generation " + std::to_string(edit.generation) +
                              " applied to a list of generation " + std::to_string(list->generation));
  }
  // In 64 bits: position + erase cannot wrap.
  if (std::uint64_t{edit.position} + edit.erase > entries.size()) {
    return Status::Corruption("r-list edit erases entries " + std::to_string(edit.position) + " to " +
                              std::to_string(std::uint64_t{edit.position} + edit.erase) + " of a list of " +
                              std::to_string(entries.size()));
  }
  const std::size_t after = entries.size() - edit.erase + edit.inserted.size();
  if (edit.length > after) {
    return Status::Corruption("r-list edit keeps " + std::to_string(edit.length) + " entries of " +
                              std::to_string(after));
  }
  const auto at = entries.begin() + edit.position;
  entries.insert(entries.erase(at, at + edit.erase), edit.inserted.begin(), edit.inserted.end());
  entries.resize(edit.length);
  return Status::OK();
}

const std::string& DistinctionState::PredictedClassOf(std::uint64_t mesh) const {
  static const std::string kNone;
  const auto it = std::lower_bound(predicted_classes.begin(), predicted_classes.end(), mesh,
                                   [](const auto& entry, std::uint64_t id) { return entry.first < id; });
  return it != predicted_classes.end() && it->first == mesh ? it->second : kNone;
}

std::string EncodeDistinctionState(const DistinctionState& s) {
  capnp::MallocMessageBuilder message;
  auto b = message.initRoot<sc::DistinctionState>();
  b.setSchemaVersion(sc::CURRENT_SCHEMA_VERSION);
  b.setGeneration(s.generation);
  b.setComplete(s.complete);
  b.setMetric(Text(s.metric));
  b.setTruncation(s.truncation);
  b.setDescriptorType(s.descriptor_type);
  b.setPcaGeneration(s.pca_generation);
  b.setClassifiedMeshes(s.classified_meshes);
  b.setBuiltUnixMs(s.built_unix_ms);
  b.setSeconds(s.seconds);
  b.setMaintained(s.maintained);
  b.setMinLength(s.min_length);
  b.setMaxFeatures(s.max_features);
  b.setPseudoClasses(Bytes(s.pseudo_classes.data(), static_cast<std::size_t>(s.pseudo_classes.size())));
  b.setPseudoClassColumns(static_cast<std::uint32_t>(s.pseudo_classes.cols()));
  b.setListsUnclassified(s.lists_unclassified);
  auto meshes = b.initPredictedMeshes(static_cast<unsigned>(s.predicted_classes.size()));
  auto classes = b.initPredictedClasses(static_cast<unsigned>(s.predicted_classes.size()));
  for (std::size_t i = 0; i < s.predicted_classes.size(); ++i) {
    meshes.set(static_cast<unsigned>(i), s.predicted_classes[i].first);
    classes.set(static_cast<unsigned>(i), Text(s.predicted_classes[i].second));
  }
  b.setApproximateListsFrom(s.approximate_lists_from);
  b.setListSearchBreadth(s.list_search_breadth);
  b.setListSearchStride(s.list_search_stride);
  b.setScoreGains(s.score_gains);
  return ToBytes(message);
}

Result<DistinctionState> DecodeDistinctionState(std::string_view bytes) {
  DistinctionState s;
  SHAPEDB_RETURN_IF_ERROR(
      Decode<sc::DistinctionState>(bytes, "distinction state", [&](sc::DistinctionState::Reader in) {
        s.generation = in.getGeneration();
        s.complete = in.getComplete();
        s.metric = Str(in.getMetric());
        s.truncation = in.getTruncation();
        s.descriptor_type = in.getDescriptorType();
        s.pca_generation = in.getPcaGeneration();
        s.classified_meshes = in.getClassifiedMeshes();
        s.built_unix_ms = in.getBuiltUnixMs();
        s.seconds = in.getSeconds();
        s.maintained = in.getMaintained();
        s.min_length = in.getMinLength();
        s.max_features = in.getMaxFeatures();
        s.lists_unclassified = in.getListsUnclassified();
        const std::size_t cols = in.getPseudoClassColumns(), size = in.getPseudoClasses().size();
        if (size > 0) {
          if (cols == 0 || size % (cols * sizeof(float)) != 0) {
            return Status::Corruption("distinction state's pseudo-class centroids are malformed");
          }
          s.pseudo_classes.resize(static_cast<Eigen::Index>(size / (cols * sizeof(float))),
                                  static_cast<Eigen::Index>(cols));
          if (!CopyBytes(in.getPseudoClasses(), s.pseudo_classes.data(), static_cast<std::size_t>(s.pseudo_classes.size())))
            return Status::Corruption("distinction state's pseudo-class centroids are malformed");
        }
        const auto meshes = in.getPredictedMeshes();
        const auto classes = in.getPredictedClasses();
        if (meshes.size() != classes.size()) {
          return Status::Corruption("distinction state's predicted classes are malformed");
        }
        for (unsigned i = 0; i < meshes.size(); ++i) {
          if ((i > 0 && meshes[i] <= meshes[i - 1]) || classes[i].size() == 0) {
            return Status::Corruption("distinction state's predicted classes are malformed");
          }
          s.predicted_classes.emplace_back(meshes[i], Str(classes[i]));
        }
        if (!s.predicted_classes.empty() && s.pseudo_classes.rows() > 0) {
          return Status::Corruption("distinction state predicts classes without labels");
        }
        if (s.maintained && s.truncation == 0)
          return Status::Corruption("distinction state is maintained without a truncation R");
        s.approximate_lists_from = in.getApproximateListsFrom();
        s.list_search_breadth = in.getListSearchBreadth();
        s.list_search_stride = in.getListSearchStride();
        if (s.list_search_breadth > 0 && (!s.maintained || s.list_search_stride == 0))
          return Status::Corruption("distinction state's approximate lists are malformed");
        s.score_gains = in.getScoreGains();
        if (s.score_gains) {
          const Result<engine::DistinctionMetric> metric = engine::ParseMetric(s.metric);
          if (!s.maintained || !metric.ok() || !engine::ScoreIsGainOverIdeal(*metric))
            return Status::Corruption("distinction state keeps score gains of a metric or mode without them");
        }
        if (s.descriptor_type != 1 && s.descriptor_type != 2) {
          return Status::Corruption("distinction state names descriptor type " + std::to_string(s.descriptor_type) +
                                    " (1 HSD or 2 FSD)");
        }
        return Status::OK();
      }));
  return s;
}

}  // namespace shapedb::storage
