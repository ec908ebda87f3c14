#include "storage/descriptor_codec.h"

#include "storage/capnp_util.h"
#include "storage/keys.h"

namespace shapedb::storage {

bool IsKnownKind(std::uint8_t kind) { return kind <= 3 || (kind >= 16 && kind <= 18); }

DescriptorKind PcaKind(DescriptorType type) {
  switch (type) {
    case DescriptorType::kSd: return DescriptorKind::kPcaSd;
    case DescriptorType::kHsd: return DescriptorKind::kPcaHsd;
    case DescriptorType::kFsd: break;
  }
  return DescriptorKind::kPcaFsd;
}

const char* KindName(DescriptorKind kind) {
  switch (kind) {
    case DescriptorKind::kRawHsd: return "raw-hsd";
    case DescriptorKind::kPcaSd: return "pca-sd";
    case DescriptorKind::kPcaHsd: return "pca-hsd";
    case DescriptorKind::kPcaFsd: return "pca-fsd";
    case DescriptorKind::kGhsd: return "ghsd";
    case DescriptorKind::kD2: return "d2";
    case DescriptorKind::kShells: return "shells";
  }
  return "?";
}

std::string DescriptorPrefix(DescriptorKind kind, std::uint8_t scale) {
  std::string k;
  k.push_back(static_cast<char>(kind));
  k.push_back(static_cast<char>(scale));
  return k;
}

std::string DescriptorKey(DescriptorKind kind, std::uint8_t scale, std::uint64_t mesh) {
  std::string k = DescriptorPrefix(kind, scale);
  AppendBigEndian64(&k, mesh);
  return k;
}

bool ParseDescriptorKey(std::string_view key, std::uint8_t* kind, std::uint8_t* scale, std::uint64_t* mesh) {
  if (key.size() != 10) return false;
  *kind = static_cast<std::uint8_t>(key[0]);
  *scale = static_cast<std::uint8_t>(key[1]);
  *mesh = ReadBigEndian64(key.substr(2));
  return IsKnownKind(*kind);
}

std::string PcaKey(DescriptorType type, std::uint8_t scale) {
  return "pca/" + std::string(DescriptorTypeName(type)) + "/" + std::to_string(scale);
}

std::string EncodeDescriptorConfig(const DescriptorConfig& c) {
  capnp::MallocMessageBuilder message;
  auto b = message.initRoot<sc::DescriptorConfig>();
  b.setSchemaVersion(sc::CURRENT_SCHEMA_VERSION);
  b.setPoints(static_cast<std::uint32_t>(c.options.points));
  auto scales = b.initScales(static_cast<unsigned>(c.options.scales.size()));
  for (unsigned i = 0; i < scales.size(); ++i) scales.set(i, c.options.scales[i]);
  b.setSeed(c.options.seed);
  b.setSigmaVoxels(c.options.sigma_voxels);
  b.setShells(32);
  b.setBandwidth(16);
  b.setNormalization(Text(c.normalization));
  b.setPcaFraction(c.pca_fraction);
  b.setFrame(DescriptorFrameName(c.options.frame));
  return ToBytes(message);
}

Result<DescriptorConfig> DecodeDescriptorConfig(std::string_view bytes) {
  DescriptorConfig c;
  SHAPEDB_RETURN_IF_ERROR(Decode<sc::DescriptorConfig>(bytes, "descriptor config", [&](sc::DescriptorConfig::Reader r) {
    c.options.points = static_cast<int>(r.getPoints());
    c.options.scales.clear();
    for (double s : r.getScales()) c.options.scales.push_back(s);
    c.options.seed = r.getSeed();
    c.options.sigma_voxels = r.getSigmaVoxels();
    c.normalization = Str(r.getNormalization());
    c.pca_fraction = r.getPcaFraction();
    // Configs written before the field have none: their grids were on the file's axes.
    const std::string frame = Str(r.getFrame());
    const std::optional<DescriptorFrame> parsed = frame.empty() ? DescriptorFrame::kGrid : ParseDescriptorFrame(frame);
    if (!parsed)
      return Status::NotSupported("descriptor config names the frame '" + frame +
                                  "'; this library knows grid and principal-axes");
    c.options.frame = *parsed;
    if (r.getShells() != 32 || r.getBandwidth() != 16) {
      return Status::NotSupported("descriptor config asks for " + std::to_string(r.getShells()) +
                                  " shells and bandwidth " + std::to_string(r.getBandwidth()) +
                                  "; this library computes 32 and 16");
    }
    if (Status s = ValidateDescriptorOptions(c.options); !s.ok())
      return Status::Corruption("descriptor config: " + s.message());
    return Status::OK();
  }));
  return c;
}

namespace {

capnp::Data::Reader PointBytes(const PointMatrix& p, std::vector<float>* buffer) {
  buffer->resize(static_cast<std::size_t>(p.size()));
  for (Eigen::Index i = 0; i < p.size(); ++i) (*buffer)[static_cast<std::size_t>(i)] = static_cast<float>(p.data()[i]);
  return Bytes(buffer->data(), buffer->size());
}

bool ReadPoints(capnp::Data::Reader data, PointMatrix* out) {
  if (data.size() % (3 * sizeof(float)) != 0) return false;
  std::vector<float> buf(data.size() / sizeof(float));
  if (!CopyBytes(data, buf.data(), buf.size())) return false;
  out->resize(static_cast<Eigen::Index>(buf.size() / 3), 3);
  for (std::size_t i = 0; i < buf.size(); ++i) out->data()[i] = buf[i];
  return true;
}

}  // namespace

std::string EncodeSamples(const SampleRecord& s) {
  capnp::MallocMessageBuilder message;
  auto b = message.initRoot<sc::SampleRecord>();
  b.setSchemaVersion(sc::CURRENT_SCHEMA_VERSION);
  std::vector<float> buf;
  b.setPositions(PointBytes(s.positions, &buf));
  b.setNormals(PointBytes(s.normals, &buf));
  b.setMeanDistance(s.mean_distance);
  b.setRadius(s.radius);
  return ToBytes(message);
}

Result<SampleRecord> DecodeSamples(std::string_view bytes) {
  SampleRecord s;
  SHAPEDB_RETURN_IF_ERROR(Decode<sc::SampleRecord>(bytes, "samples", [&](sc::SampleRecord::Reader r) {
    if (!ReadPoints(r.getPositions(), &s.positions) || !ReadPoints(r.getNormals(), &s.normals) ||
        s.positions.rows() != s.normals.rows()) {
      return Status::Corruption("samples record has malformed point arrays");
    }
    s.mean_distance = r.getMeanDistance();
    s.radius = r.getRadius();
    return Status::OK();
  }));
  return s;
}

std::string EncodeDescriptorBlock(const DescriptorBlock& d) {
  const std::size_t n = static_cast<std::size_t>(d.values.size());
  capnp::MallocMessageBuilder message(static_cast<unsigned>(n * (d.half ? 2 : 4) / 8 + 32));
  auto b = message.initRoot<sc::DescriptorRecord>();
  b.setSchemaVersion(sc::CURRENT_SCHEMA_VERSION);
  b.setRows(static_cast<std::uint32_t>(d.values.rows()));
  b.setCols(static_cast<std::uint32_t>(d.values.cols()));
  b.setPcaGeneration(d.pca_generation);
  if (d.half) {
    b.setEncoding(sc::DescriptorRecord::Encoding::FLOAT16);
    std::vector<Eigen::half> h(n);
    for (std::size_t i = 0; i < n; ++i) h[i] = Eigen::half(d.values.data()[i]);
    b.setData(Bytes(h.data(), n));
  } else {
    b.setEncoding(sc::DescriptorRecord::Encoding::FLOAT32);
    b.setData(Bytes(d.values.data(), n));
  }
  return ToBytes(message);
}

Result<DescriptorBlock> DecodeDescriptorBlock(std::string_view bytes) {
  DescriptorBlock d;
  SHAPEDB_RETURN_IF_ERROR(Decode<sc::DescriptorRecord>(bytes, "descriptor", [&](sc::DescriptorRecord::Reader r) {
    const std::uint64_t rows = r.getRows(), cols = r.getCols();
    const std::uint64_t n = rows * cols;
    d.pca_generation = r.getPcaGeneration();
    const auto data = r.getData();
    // Sizes are checked against the bytes actually present before anything is allocated, so
    // a damaged header cannot ask for gigabytes (or a 0 x 4e9 matrix that takes minutes to
    // scan; both found by the record fuzzer).
    if (rows > (std::uint64_t{1} << 24) || cols > (std::uint64_t{1} << 16)) {
      return Status::Corruption("descriptor record is implausibly large");
    }
    const std::uint64_t width = r.getEncoding() == sc::DescriptorRecord::Encoding::FLOAT16 ? 2 : 4;
    if (data.size() != n * width) return Status::Corruption("descriptor record data does not match rows x cols");
    d.values.resize(static_cast<Eigen::Index>(rows), static_cast<Eigen::Index>(cols));
    if (r.getEncoding() == sc::DescriptorRecord::Encoding::FLOAT16) {
      d.half = true;
      std::vector<Eigen::half> h(n);
      if (!CopyBytes(data, h.data(), n)) return Status::Corruption("descriptor record data does not match rows x cols");
      for (std::size_t i = 0; i < n; ++i) d.values.data()[i] = static_cast<float>(h[i]);
    } else if (r.getEncoding() == sc::DescriptorRecord::Encoding::FLOAT32) {
      if (!CopyBytes(data, d.values.data(), n))
        return Status::Corruption("descriptor record data does not match rows x cols");
    } else {
      return Status::Corruption("descriptor record has an unknown encoding");
    }
    if (!d.values.allFinite()) return Status::Corruption("descriptor record holds non-finite values");
    return Status::OK();
  }));
  return d;
}

std::string EncodePca(const PcaRecord& p) {
  const engine::PcaModel& m = p.model;
  capnp::MallocMessageBuilder message(static_cast<unsigned>(m.components.size() / 2 + m.mean.size() + 64));
  auto b = message.initRoot<sc::PcaRecord>();
  b.setSchemaVersion(sc::CURRENT_SCHEMA_VERSION);
  b.setGeneration(p.generation);
  b.setDescriptorType(static_cast<std::uint8_t>(p.type));
  b.setScaleIndex(p.scale_index);
  b.setInputDim(static_cast<std::uint32_t>(m.input_dim()));
  b.setOutputDim(static_cast<std::uint32_t>(m.output_dim()));
  b.setMean(Bytes(m.mean.data(), static_cast<std::size_t>(m.mean.size())));
  b.setComponents(Bytes(m.components.data(), static_cast<std::size_t>(m.components.size())));
  b.setVariances(Bytes(m.variances.data(), static_cast<std::size_t>(m.variances.size())));
  b.setTotalVariance(m.total_variance);
  b.setFittedRows(p.fitted_rows);
  b.setFittedMeshes(p.fitted_meshes);
  return ToBytes(message);
}

Result<PcaRecord> DecodePca(std::string_view bytes) {
  PcaRecord p;
  SHAPEDB_RETURN_IF_ERROR(Decode<sc::PcaRecord>(bytes, "pca", [&](sc::PcaRecord::Reader r) {
    p.generation = r.getGeneration();
    if (r.getDescriptorType() > 2) return Status::Corruption("pca record has an unknown descriptor type");
    p.type = static_cast<DescriptorType>(r.getDescriptorType());
    p.scale_index = r.getScaleIndex();
    const std::uint32_t in = r.getInputDim(), out = r.getOutputDim();
    if (in == 0 || out == 0 || out > in || in > 100000)
      return Status::Corruption("pca record has impossible dimensions");
    if (r.getComponents().size() != std::uint64_t{in} * out * sizeof(float)) {
      return Status::Corruption("pca record arrays do not match its dimensions");
    }
    p.model.mean.resize(in);
    p.model.components.resize(out, in);
    p.model.variances.resize(out);
    if (!CopyBytes(r.getMean(), p.model.mean.data(), in) ||
        !CopyBytes(r.getComponents(), p.model.components.data(), static_cast<std::size_t>(in) * out) ||
        !CopyBytes(r.getVariances(), p.model.variances.data(), out)) {
      return Status::Corruption("pca record arrays do not match its dimensions");
    }
    p.model.total_variance = r.getTotalVariance();
    p.fitted_rows = r.getFittedRows();
    p.fitted_meshes = r.getFittedMeshes();
    return Status::OK();
  }));
  return p;
}

std::string EncodePcaState(const PcaState& s) {
  capnp::MallocMessageBuilder message;
  auto b = message.initRoot<sc::PcaState>();
  b.setSchemaVersion(sc::CURRENT_SCHEMA_VERSION);
  b.setGeneration(s.generation);
  b.setComplete(s.complete);
  b.setStartedUnixMs(s.started_unix_ms);
  b.setCompletedUnixMs(s.completed_unix_ms);
  return ToBytes(message);
}

Result<PcaState> DecodePcaState(std::string_view bytes) {
  PcaState s;
  SHAPEDB_RETURN_IF_ERROR(Decode<sc::PcaState>(bytes, "pca state", [&](sc::PcaState::Reader r) {
    s.generation = r.getGeneration();
    s.complete = r.getComplete();
    s.started_unix_ms = r.getStartedUnixMs();
    s.completed_unix_ms = r.getCompletedUnixMs();
    return Status::OK();
  }));
  return s;
}

}  // namespace shapedb::storage
