#include "tests/fuzz/fuzz_targets.h"

#include <cstdlib>
#include <string_view>

#include "shapedb/shapedb.h"
#include "storage/codec.h"
#include "storage/descriptor_codec.h"
#include "storage/distinction_codec.h"

namespace shapedb::fuzz {
namespace {

std::string_view View(const std::uint8_t* data, std::size_t size) {
  return std::string_view(reinterpret_cast<const char*>(data), size);
}

// A result of a parser must be internally consistent; anything else is a bug worth a crash.
void Require(bool condition) {
  if (!condition) std::abort();
}

// What every mesh a reader returns must satisfy.
void RequireUsable(const Mesh& mesh) {
  Require(mesh.V.rows() > 0 && mesh.F.rows() > 0);
  for (Eigen::Index i = 0; i < mesh.F.size(); ++i) Require(mesh.F.data()[i] >= 0 && mesh.F.data()[i] < mesh.V.rows());
  Require(mesh.V.allFinite());
  Require(ComputeMeshStats(mesh).ok());
}

bool OwnFormat(MeshFormat f) {
  switch (f) {
    case MeshFormat::kOff:
    case MeshFormat::kObj:
    case MeshFormat::kPlyAscii:
    case MeshFormat::kPlyBinary:
    case MeshFormat::kStlAscii:
    case MeshFormat::kStlBinary: return true;
    default: return false;
  }
}

}  // namespace

void MeshReaders(const std::uint8_t* data, std::size_t size) {
  ReadMeshOptions o;
  o.max_elements = 1 << 16;  // keeps hostile counts from costing the fuzzer time
  for (MeshFormat f :
       {MeshFormat::kUnknown, MeshFormat::kOff, MeshFormat::kObj, MeshFormat::kPlyBinary, MeshFormat::kStlBinary}) {
    Result<ImportedMesh> m = ParseMesh(View(data, size), "fuzz", f, o);
    if (!m.ok()) continue;
    // Sniffing (kUnknown) must never have dispatched to Assimp (see fuzz_targets.h).
    Require(OwnFormat(m->info.format));
    RequireUsable(m->mesh);
  }
}

void AssimpReaders(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return;
  static constexpr MeshFormat kFormats[] = {MeshFormat::kGltf, MeshFormat::kGlb, MeshFormat::k3mf,
                                            MeshFormat::kCollada, MeshFormat::kFbx};
  const MeshFormat format = kFormats[data[0] % 5];
  ReadMeshOptions o;
  o.max_elements = 1 << 16;
  o.max_file_bytes = 1 << 20;
  Result<ImportedMesh> m = ParseMesh(View(data + 1, size - 1), "fuzz", format, o);
  if (!m.ok()) return;
  Require(m->info.format == format);
  RequireUsable(m->mesh);
}

void Classification(const std::uint8_t* data, std::size_t size) {
  Result<shapedb::Classification> c = ParseClassification(View(data, size), "fuzz");
  if (!c.ok()) return;
  Require(ValidateClassification(*c).ok());
  Result<shapedb::Classification> back = ParseClassification(FormatClassification(*c), "again");
  Require(back.ok() && FormatClassification(*back) == FormatClassification(*c));
}

void RecordDecoders(const std::uint8_t* data, std::size_t size) {
  const std::string_view b = View(data, size);
  (void)storage::DecodeMeta(b);
  (void)storage::DecodeMesh(b);
  if (Result<Mesh> g = storage::DecodeGeometry(b); g.ok()) {
    for (Eigen::Index i = 0; i < g->F.size(); ++i) Require(g->F.data()[i] >= 0 && g->F.data()[i] < g->V.rows());
  }
  (void)storage::DecodeClass(b);
  (void)storage::DecodeDescriptorConfig(b);
  (void)storage::DecodeSamples(b);
  (void)storage::DecodeDescriptorBlock(b);
  (void)storage::DecodePca(b);
  (void)storage::DecodePcaState(b);
  (void)storage::DecodeDistinction(b);
  (void)storage::DecodeRtd(b);
  (void)storage::DecodeFeatures(b);
  (void)storage::DecodeLikelihood(b);
  (void)storage::DecodeDistinctionState(b);
  if (Result<storage::RListEdit> e = storage::DecodeRListEdit(b); e.ok()) {
    storage::RListRecord list{e->generation, {{1, 0}, {2, 1}, {3, 2}}};
    if (storage::ApplyRListEdit(*e, &list).ok()) Require(list.list.size() == e->length);
  }
  (void)storage::DecodeRList(b);
}

}  // namespace shapedb::fuzz
