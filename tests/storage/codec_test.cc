#include "storage/codec.h"
#include "storage/capnp_util.h"
#include "storage/descriptor_codec.h"
#include "storage/distinction_codec.h"

#include <capnp/message.h>
#include <capnp/serialize.h>

#include <gtest/gtest.h>

#include "engine/common/random.h"
#include "storage/schema/records.capnp.h"
#include "tests/test_util.h"

namespace shapedb::storage {
namespace {

MeshInfo SampleInfo() {
  MeshInfo m;
  m.id = 258;
  m.name = "m1231";
  m.source_path = "/data/m1231.off";
  m.class_name = "biplane";
  m.stats = ComputeMeshStats(testing::UnitCube()).value();
  m.stats.center = Eigen::Vector3d(1, 2, 3);
  m.vertex_count = 8;
  m.triangle_count = 12;
  m.dropped_degenerate = 2;
  m.source_format = "off";
  m.inserted_unix_ms = 1234567;
  return m;
}

TEST(CodecTest, MeshRecordRoundTrips) {
  const MeshInfo m = SampleInfo();
  Result<MeshInfo> back = DecodeMesh(EncodeMesh(m));
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  EXPECT_EQ(back->id, m.id);
  EXPECT_EQ(back->name, m.name);
  EXPECT_EQ(back->source_path, m.source_path);
  EXPECT_EQ(back->class_name, m.class_name);
  EXPECT_EQ(back->stats.area, m.stats.area);
  EXPECT_EQ(back->stats.center, m.stats.center);
  EXPECT_EQ(back->stats.radius, m.stats.radius);
  EXPECT_EQ(back->stats.axes, m.stats.axes);
  EXPECT_EQ(back->stats.axis_variances, m.stats.axis_variances);
  EXPECT_EQ(back->stats.bbox_min, m.stats.bbox_min);
  EXPECT_EQ(back->stats.bbox_max, m.stats.bbox_max);
  EXPECT_EQ(back->vertex_count, m.vertex_count);
  EXPECT_EQ(back->triangle_count, m.triangle_count);
  EXPECT_EQ(back->dropped_degenerate, m.dropped_degenerate);
  EXPECT_EQ(back->source_format, m.source_format);
  EXPECT_EQ(back->inserted_unix_ms, m.inserted_unix_ms);
}

TEST(CodecTest, GeometryMetaAndClassRoundTrip) {
  const Mesh cube = testing::UnitCube();
  Result<Mesh> g = DecodeGeometry(EncodeGeometry(cube));
  ASSERT_TRUE(g.ok());
  EXPECT_EQ(g->V, cube.V);
  EXPECT_EQ(g->F, cube.F);
  DatabaseMeta meta{CurrentSchemaVersion(), "shapedb", 77, 5, "0.1.0"};
  Result<DatabaseMeta> mb = DecodeMeta(EncodeMeta(meta));
  ASSERT_TRUE(mb.ok());
  EXPECT_EQ(mb->next_mesh_id, 77u);
  EXPECT_EQ(mb->format, "shapedb");
  Result<ClassRecord> c = DecodeClass(EncodeClass({"biplane", "airplane", 3}));
  ASSERT_TRUE(c.ok());
  EXPECT_EQ(c->name, "biplane");
  EXPECT_EQ(c->parent, "airplane");
  EXPECT_EQ(c->order, 3u);
}

TEST(CodecTest, EveryRecordCarriesTheSchemaVersion) {
  const std::string bytes = EncodeClass({"a", "", 0});
  kj::Array<capnp::word> words = kj::heapArray<capnp::word>(bytes.size() / 8);
  std::memcpy(words.begin(), bytes.data(), bytes.size());
  capnp::FlatArrayMessageReader reader(words.asPtr());
  EXPECT_EQ(reader.getRoot<schema::ClassRecord>().getSchemaVersion(), CurrentSchemaVersion());
}

TEST(CodecTest, NewerSchemaVersionIsNotSupported) {
  capnp::MallocMessageBuilder message;
  auto b = message.initRoot<schema::ClassRecord>();
  b.setSchemaVersion(static_cast<std::uint16_t>(CurrentSchemaVersion() + 1));
  b.setName("a");
  const kj::Array<capnp::word> words = capnp::messageToFlatArray(message);
  const std::string bytes(reinterpret_cast<const char*>(words.asBytes().begin()), words.asBytes().size());
  EXPECT_EQ(DecodeClass(bytes).status().code(), Status::Code::kNotSupported);
  capnp::MallocMessageBuilder empty;
  empty.initRoot<schema::ClassRecord>();
  const kj::Array<capnp::word> w2 = capnp::messageToFlatArray(empty);
  EXPECT_TRUE(DecodeClass(std::string(reinterpret_cast<const char*>(w2.asBytes().begin()), w2.asBytes().size()))
                  .status()
                  .IsCorruption());
}

TEST(CodecTest, DescriptorConfigKeepsItsFrameAndOldConfigsReadAsGrid) {
  for (DescriptorFrame frame : {DescriptorFrame::kGrid, DescriptorFrame::kPrincipalAxes}) {
    DescriptorConfig c;
    c.options.frame = frame;
    c.options.points = 64;
    const DescriptorConfig back = DecodeDescriptorConfig(EncodeDescriptorConfig(c)).value();
    EXPECT_EQ(back.options.frame, frame);
    EXPECT_EQ(back.options.points, 64);
  }
  // A config written before the frame existed has no frame: its descriptors were computed on
  // the file's own axes.
  const auto written = [](const char* frame) {
    capnp::MallocMessageBuilder message;
    auto b = message.initRoot<schema::DescriptorConfig>();
    b.setSchemaVersion(static_cast<std::uint16_t>(CurrentSchemaVersion()));
    b.setPoints(128);
    b.initScales(1).set(0, 1.0);
    b.setSigmaVoxels(2.0);
    b.setShells(32);
    b.setBandwidth(16);
    if (frame != nullptr) b.setFrame(frame);
    const kj::Array<capnp::word> words = capnp::messageToFlatArray(message);
    return std::string(reinterpret_cast<const char*>(words.asBytes().begin()), words.asBytes().size());
  };
  EXPECT_EQ(DecodeDescriptorConfig(written(nullptr)).value().options.frame, DescriptorFrame::kGrid);
  EXPECT_EQ(DecodeDescriptorConfig(written("principal-axes")).value().options.frame, DescriptorFrame::kPrincipalAxes);
  const Status unknown = DecodeDescriptorConfig(written("diagonal")).status();
  EXPECT_EQ(unknown.code(), Status::Code::kNotSupported);
  EXPECT_NE(unknown.message().find("diagonal"), std::string::npos);
}

TEST(CodecTest, MalformedBytesAreCorruption) {
  EXPECT_TRUE(DecodeMesh("").status().IsCorruption());
  EXPECT_TRUE(DecodeMesh("abc").status().IsCorruption());
  EXPECT_TRUE(DecodeMesh(std::string(16, '\xff')).status().IsCorruption());
  const std::string good = EncodeMesh(SampleInfo());
  EXPECT_TRUE(DecodeMesh(good.substr(0, good.size() - 8)).status().IsCorruption());
  // A segment table claiming a huge segment.
  std::string huge(16, '\0');
  huge[4] = '\xff';
  huge[5] = '\xff';
  huge[6] = '\xff';
  huge[7] = '\x7f';
  EXPECT_TRUE(DecodeGeometry(huge).status().IsCorruption());
}

TEST(CodecTest, GeometryWithAnIndexBeyondItsVerticesIsCorruption) {
  Mesh bad = testing::UnitCube();
  bad.F(3, 1) = 8;
  Result<Mesh> g = DecodeGeometry(EncodeGeometry(bad));
  ASSERT_FALSE(g.ok());
  EXPECT_TRUE(g.status().IsCorruption());
  EXPECT_NE(g.status().message().find("triangle index 8 beyond its 8 vertices"), std::string::npos);
}

// Regressions found by the record fuzzer: a header's sizes are checked against the bytes
// present before anything is allocated or scanned.
TEST(CodecTest, AbsurdDescriptorAndPcaSizesAreCorruptionWithoutAllocating) {
  {
    capnp::MallocMessageBuilder m;
    auto b = m.initRoot<schema::DescriptorRecord>();
    b.setSchemaVersion(schema::CURRENT_SCHEMA_VERSION);
    b.setRows(0);
    b.setCols(0xFFFFFFFFu);  // a 0 x 4e9 matrix: once took minutes to check for NaN
    EXPECT_TRUE(DecodeDescriptorBlock(ToBytes(m)).status().IsCorruption());
    b.setRows(1u << 20);
    b.setCols(4096);  // 16 GB of floats with no data behind them
    EXPECT_TRUE(DecodeDescriptorBlock(ToBytes(m)).status().IsCorruption());
  }
  {
    capnp::MallocMessageBuilder m;
    auto b = m.initRoot<schema::PcaRecord>();
    b.setSchemaVersion(schema::CURRENT_SCHEMA_VERSION);
    b.setInputDim(100000);
    b.setOutputDim(100000);  // 40 GB of components requested by 40 bytes
    EXPECT_TRUE(DecodePca(ToBytes(m)).status().IsCorruption());
  }
}

// Random damage to valid records never crashes a decoder: each either decodes or reports
// Corruption/NotSupported.
TEST(CodecTest, RListRecordAndMaintainedStateRoundTrip) {
  storage::RListRecord r;
  r.generation = 7;
  r.list = {{3, 0}, {1ull << 40, 65535}, {9, 12}, {~0ull, 127}, {127, 128}};
  const Result<storage::RListRecord> back = storage::DecodeRList(storage::EncodeRList(r));
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  EXPECT_EQ(back->generation, 7u);
  EXPECT_EQ(back->list, r.list);
  EXPECT_TRUE(storage::DecodeRList(storage::EncodeRList({})).ok());

  std::uint8_t scale = 0;
  std::uint64_t mesh = 0;
  std::uint32_t point = 0;
  ASSERT_TRUE(storage::ParseScaleMeshPointKey(storage::ScaleMeshPointKey(3, 1234567, 300), &scale, &mesh, &point));
  EXPECT_EQ(scale, 3);
  EXPECT_EQ(mesh, 1234567u);
  EXPECT_EQ(point, 300u);
  EXPECT_FALSE(storage::ParseScaleMeshPointKey(storage::ScaleMeshKey(3, 1), &scale, &mesh, &point));
  // Per-descriptor keys of one mesh sort by point, after the mesh's per-mesh key.
  EXPECT_LT(storage::ScaleMeshPointKey(0, 5, 2), storage::ScaleMeshPointKey(0, 5, 256));
  EXPECT_LT(storage::ScaleMeshPointKey(0, 5, 255), storage::ScaleMeshPointKey(0, 6, 0));

  storage::DistinctionState s;
  s.maintained = true;
  s.truncation = 32;
  s.min_length = 0.25;
  s.max_features = 9;
  EXPECT_FALSE(s.lists_every_mesh());  // a state stored before issue 36 lists classified meshes only
  s.lists_unclassified = true;
  const Result<storage::DistinctionState> sb = storage::DecodeDistinctionState(storage::EncodeDistinctionState(s));
  ASSERT_TRUE(sb.ok());
  EXPECT_TRUE(sb->maintained);
  EXPECT_EQ(sb->truncation, 32u);
  EXPECT_EQ(sb->min_length, 0.25);
  EXPECT_EQ(sb->max_features, 9u);
  EXPECT_TRUE(sb->lists_unclassified);
  EXPECT_TRUE(sb->lists_every_mesh());
  s.truncation = 0;  // maintained lists need an R
  EXPECT_TRUE(storage::DecodeDistinctionState(storage::EncodeDistinctionState(s)).status().IsCorruption());
}

// The classes a build predicted for unclassified meshes round-trip and are found by mesh; a
// list out of order, an empty class or predictions beside pseudo-classes are Corruption.
TEST(CodecTest, PredictedClassesRoundTripAndAreValidated) {
  storage::DistinctionState s;
  s.lists_unclassified = true;
  s.predicted_classes = {{3, "chair"}, {7, "mug"}, {12, "chair"}};
  const Result<storage::DistinctionState> back = storage::DecodeDistinctionState(storage::EncodeDistinctionState(s));
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  EXPECT_EQ(back->predicted_classes, s.predicted_classes);
  EXPECT_EQ(back->PredictedClassOf(7), "mug");
  EXPECT_EQ(back->PredictedClassOf(12), "chair");
  EXPECT_EQ(back->PredictedClassOf(4), "");
  EXPECT_EQ(back->PredictedClassOf(99), "");
  storage::DistinctionState bad = s;
  bad.predicted_classes = {{7, "mug"}, {3, "chair"}};
  EXPECT_TRUE(storage::DecodeDistinctionState(storage::EncodeDistinctionState(bad)).status().IsCorruption());
  bad.predicted_classes = {{3, ""}};
  EXPECT_TRUE(storage::DecodeDistinctionState(storage::EncodeDistinctionState(bad)).status().IsCorruption());
  bad = s;
  bad.pseudo_classes = engine::RowMatrixXf::Zero(2, 3);
  EXPECT_TRUE(storage::DecodeDistinctionState(storage::EncodeDistinctionState(bad)).status().IsCorruption());
}

TEST(CodecTest, ApproximateListsRoundTripAndAreValidated) {
  storage::DistinctionState s;
  s.maintained = true;
  s.truncation = 128;
  s.approximate_lists_from = 4096;
  s.list_search_breadth = 1024;
  s.list_search_stride = 8;
  const Result<storage::DistinctionState> back = storage::DecodeDistinctionState(storage::EncodeDistinctionState(s));
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  EXPECT_EQ(back->approximate_lists_from, 4096u);
  EXPECT_EQ(back->list_search_breadth, 1024u);
  EXPECT_EQ(back->list_search_stride, 8u);
  EXPECT_TRUE(back->approximate_lists());
  // A state stored before approximate lists reads as exact.
  storage::DistinctionState old;
  old.maintained = true;
  old.truncation = 128;
  EXPECT_FALSE(storage::DecodeDistinctionState(storage::EncodeDistinctionState(old)).value().approximate_lists());
  storage::DistinctionState bad = s;
  bad.list_search_stride = 0;
  EXPECT_TRUE(storage::DecodeDistinctionState(storage::EncodeDistinctionState(bad)).status().IsCorruption());
  bad = s;
  bad.maintained = false;
  bad.truncation = 0;
  EXPECT_TRUE(storage::DecodeDistinctionState(storage::EncodeDistinctionState(bad)).status().IsCorruption());
}

TEST(CodecTest, ScoreGainsRoundTripAndAreValidated) {
  storage::DistinctionState s;
  s.maintained = true;
  s.truncation = 128;
  s.score_gains = true;
  const Result<storage::DistinctionState> back = storage::DecodeDistinctionState(storage::EncodeDistinctionState(s));
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  EXPECT_TRUE(back->score_gains);
  // A state stored before it keeps normalized scores.
  storage::DistinctionState old = s;
  old.score_gains = false;
  EXPECT_FALSE(storage::DecodeDistinctionState(storage::EncodeDistinctionState(old)).value().score_gains);
  // Gains only where lists are maintained, and of a metric that has one.
  storage::DistinctionState bad = s;
  bad.metric = "tier1";
  EXPECT_TRUE(storage::DecodeDistinctionState(storage::EncodeDistinctionState(bad)).status().IsCorruption());
  bad = s;
  bad.maintained = false;
  bad.truncation = 0;
  EXPECT_TRUE(storage::DecodeDistinctionState(storage::EncodeDistinctionState(bad)).status().IsCorruption());
}

TEST(CodecTest, RListEntriesOfDifferentLengthsAreCorruption) {
  capnp::MallocMessageBuilder message;
  auto b = message.initRoot<schema::RListRecord>();
  b.setSchemaVersion(static_cast<std::uint16_t>(CurrentSchemaVersion()));
  const std::uint64_t meshes[2] = {1, 2};
  const std::uint16_t points[1] = {0};
  b.setMeshes(capnp::Data::Reader(reinterpret_cast<const capnp::byte*>(meshes), sizeof(meshes)));
  b.setPoints(capnp::Data::Reader(reinterpret_cast<const capnp::byte*>(points), sizeof(points)));
  const kj::Array<capnp::word> words = capnp::messageToFlatArray(message);
  const std::string bytes(reinterpret_cast<const char*>(words.begin()), words.size() * sizeof(capnp::word));
  EXPECT_TRUE(storage::DecodeRList(bytes).status().IsCorruption());
}

namespace {
std::string RawRList(const std::vector<std::uint64_t>& meshes, const std::vector<std::uint16_t>& points,
                     const std::string& packed) {
  capnp::MallocMessageBuilder message;
  auto b = message.initRoot<schema::RListRecord>();
  b.setSchemaVersion(static_cast<std::uint16_t>(CurrentSchemaVersion()));
  b.setMeshes(capnp::Data::Reader(reinterpret_cast<const capnp::byte*>(meshes.data()), meshes.size() * 8));
  b.setPoints(capnp::Data::Reader(reinterpret_cast<const capnp::byte*>(points.data()), points.size() * 2));
  b.setPacked(capnp::Data::Reader(reinterpret_cast<const capnp::byte*>(packed.data()), packed.size()));
  const kj::Array<capnp::word> words = capnp::messageToFlatArray(message);
  return std::string(reinterpret_cast<const char*>(words.begin()), words.size() * sizeof(capnp::word));
}
}  // namespace

// Lists are written packed (varints, ~3 bytes an entry for a PSB-sized database); records of
// the first encoding (u64 meshes, u16 points) still read; damaged varints are corruption.
TEST(CodecTest, RListPackedEntriesAreCompactAndCheckedAndTheFirstEncodingStillReads) {
  storage::RListRecord r;
  for (std::uint32_t i = 0; i < 128; ++i) r.list.emplace_back(1000 + 7 * i, i % 128);
  EXPECT_LT(storage::EncodeRList(r).size(), 128u * 3 + 64);
  const Result<storage::RListRecord> old = storage::DecodeRList(RawRList({5, 6}, {1, 300}, ""));
  ASSERT_TRUE(old.ok()) << old.status().ToString();
  EXPECT_EQ(old->list, (std::vector<std::pair<std::uint64_t, std::uint32_t>>{{5, 1}, {6, 300}}));
  EXPECT_TRUE(storage::DecodeRList(RawRList({5}, {1}, std::string("\x05\x01", 2))).status().IsCorruption());  // both
  EXPECT_TRUE(storage::DecodeRList(RawRList({}, {}, std::string("\x05", 1))).status().IsCorruption());      // no point
  EXPECT_TRUE(storage::DecodeRList(RawRList({}, {}, std::string("\x05\x80", 2))).status().IsCorruption());  // truncated
  EXPECT_TRUE(storage::DecodeRList(RawRList({}, {}, std::string("\x05\x80\x80\x04", 4)))
                  .status()
                  .IsCorruption());  // point 65536
  EXPECT_TRUE(storage::DecodeRList(RawRList({}, {}, std::string(11, '\xff') + "\x01\x01"))
                  .status()
                  .IsCorruption());  // overlong
  EXPECT_TRUE(storage::DecodeRList(RawRList({}, {}, std::string(9, '\xff') + "\x02\x01"))
                  .status()
                  .IsCorruption());  // > 64 bits
  const Result<storage::RListRecord> max =
      storage::DecodeRList(RawRList({}, {}, std::string(9, '\xff') + std::string("\x01\x00", 2)));
  ASSERT_TRUE(max.ok()) << max.status().ToString();
  EXPECT_EQ(max->list.front().first, ~0ull);
}

// An R-list edit (the merge operand maintained writes use) round-trips, applies as its schema
// comment says, and one that does not fit its list is Corruption and leaves the list alone.
TEST(CodecTest, RListEditsRoundTripApplyAndRefuseWhatDoesNotFit) {
  RListEdit e;
  e.generation = 4;
  e.position = 2;
  e.erase = 1;
  e.inserted = {{77, 3}, {1ull << 50, 65535}};
  e.length = 5;
  const Result<RListEdit> back = DecodeRListEdit(EncodeRListEdit(e));
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  EXPECT_EQ(back->generation, 4u);
  EXPECT_EQ(back->position, 2u);
  EXPECT_EQ(back->erase, 1u);
  EXPECT_EQ(back->inserted, e.inserted);
  EXPECT_EQ(back->length, 5u);
  RListEdit one;  // what an insert writes: one entry in, the list cut to its spare limit
  one.inserted = {{900, 17}};
  one.position = 60;
  one.length = 192;
  EXPECT_LT(EncodeRListEdit(one).size(), 64u);

  const RListRecord base{4, {{1, 0}, {2, 0}, {3, 0}, {4, 0}, {5, 0}}};
  RListRecord list = base;
  ASSERT_TRUE(ApplyRListEdit(e, &list).ok());
  EXPECT_EQ(list.list, (std::vector<std::pair<std::uint64_t, std::uint32_t>>{
                           {1, 0}, {2, 0}, {77, 3}, {1ull << 50, 65535}, {4, 0}}));
  EXPECT_EQ(list.generation, 4u);
  RListEdit erase_last{4, 4, 1, {}, 4};
  list = base;
  ASSERT_TRUE(ApplyRListEdit(erase_last, &list).ok());
  EXPECT_EQ(list.list.size(), 4u);
  EXPECT_EQ(list.list.back().first, 4u);

  const RListEdit bad[] = {
      {5, 0, 0, {}, 5},            // another generation
      {4, 5, 1, {}, 4},            // erases past the end
      {4, 4, 0xffffffffu, {}, 0},  // erase count that would wrap in 32 bits
      {4, 0, 0, {{9, 9}}, 7},      // keeps more than it has
  };
  for (const RListEdit& b : bad) {
    list = base;
    const Status s = ApplyRListEdit(b, &list);
    EXPECT_TRUE(s.IsCorruption()) << s.ToString();
    EXPECT_EQ(list.list, base.list);
  }
  EXPECT_TRUE(DecodeRListEdit("").status().IsCorruption());
  const Result<RListRecord> failed = DecodeRList(std::string(kFailedRListMerge) + "edit 3: no list");
  EXPECT_TRUE(failed.status().IsCorruption());
  EXPECT_NE(failed.status().message().find("edit 3: no list"), std::string::npos) << failed.status().ToString();
}

TEST(CodecTest, RandomDamageNeverCrashes) {
  const std::vector<std::string> records = {EncodeMesh(SampleInfo()), EncodeGeometry(testing::UnitCube()),
                                            EncodeClass({"biplane", "airplane", 3}),
                                            EncodeMeta({1, "shapedb", 5, 6, "x"})};
  engine::Rng rng(1);
  int corrupted = 0;
  for (int iter = 0; iter < 20000; ++iter) {
    std::string bytes = records[static_cast<std::size_t>(iter) % records.size()];
    const int flips = static_cast<int>(rng.UniformInt(1, 8));
    for (int k = 0; k < flips; ++k) {
      bytes[static_cast<std::size_t>(rng.UniformInt(0, static_cast<std::int64_t>(bytes.size()) - 1))] ^=
          static_cast<char>(1 << rng.UniformInt(0, 7));
    }
    if (rng.Uniform() < 0.2)
      bytes.resize(static_cast<std::size_t>(rng.UniformInt(0, static_cast<std::int64_t>(bytes.size()))));
    const Status statuses[] = {DecodeMesh(bytes).status(), DecodeGeometry(bytes).status(), DecodeClass(bytes).status(),
                               DecodeMeta(bytes).status()};
    for (const Status& s : statuses) {
      EXPECT_TRUE(s.ok() || s.IsCorruption() || s.code() == Status::Code::kNotSupported) << s.ToString();
      corrupted += s.IsCorruption() ? 1 : 0;
    }
  }
  EXPECT_GT(corrupted, 1000);
}

}  // namespace
}  // namespace shapedb::storage
