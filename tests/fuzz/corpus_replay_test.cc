// Replays the fuzzing corpus (seeds and every input a fuzzer found interesting or crashing,
// kept in tests/fuzz/corpus/<target>/) through the harness entry points on every test run.
#include <filesystem>

#include <gtest/gtest.h>

#include "storage/codec.h"
#include "storage/descriptor_codec.h"
#include "storage/distinction_codec.h"
#include "tests/fuzz/fuzz_targets.h"
#include "tests/test_util.h"

namespace shapedb {
namespace {

namespace fs = std::filesystem;

std::string CorpusDir(const std::string& target) {
  return std::string(SHAPEDB_SOURCE_DIR) + "/tests/fuzz/corpus/" + target;
}

std::size_t Replay(const std::string& target, void (*entry)(const std::uint8_t*, std::size_t)) {
  std::size_t n = 0;
  for (const auto& e : fs::directory_iterator(CorpusDir(target))) {
    if (!e.is_regular_file()) continue;
    const std::string bytes = testing::ReadFile(e.path().string());
    entry(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size());
    ++n;
  }
  return n;
}

TEST(FuzzCorpusTest, MeshReaders) { EXPECT_GE(Replay("mesh", fuzz::MeshReaders), 6u); }
// The Assimp seeds are valid files; inputs on which Debian's Assimp crashes are not kept here.
TEST(FuzzCorpusTest, AssimpReaders) { EXPECT_GE(Replay("assimp", fuzz::AssimpReaders), 5u); }
TEST(FuzzCorpusTest, Classification) { EXPECT_GE(Replay("cla", fuzz::Classification), 1u); }
TEST(FuzzCorpusTest, RecordDecoders) { EXPECT_GE(Replay("records", fuzz::RecordDecoders), 8u); }
TEST(FuzzCorpusTest, ServerRoutes) { EXPECT_GE(Replay("server", fuzz::ServerRoutes), 9u); }

// Writes the binary seeds (binary meshes and one encoded record of every kind) when asked.
TEST(FuzzCorpusTest, WriteBinarySeedsWhenAsked) {
  if (std::getenv("SHAPEDB_WRITE_CORPUS") == nullptr)
    GTEST_SKIP() << "set SHAPEDB_WRITE_CORPUS=1 to regenerate the binary seeds";
  const Mesh cube = testing::UnitCube();
  ASSERT_OK(WriteMeshFile(CorpusDir("mesh") + "/cube-binary.ply", cube, MeshFormat::kPlyBinary));
  ASSERT_OK(WriteMeshFile(CorpusDir("mesh") + "/cube-binary.stl", cube, MeshFormat::kStlBinary));
  const auto put = [](const std::string& name, const std::string& bytes) {
    testing::WriteFile(CorpusDir("records") + "/" + name, bytes);
  };
  MeshInfo info;
  info.id = 3;
  info.name = "m3";
  info.class_name = "c";
  put("meta", storage::EncodeMeta({1, "shapedb", 4, 5, "0.1.0"}));
  put("mesh", storage::EncodeMesh(info));
  put("geometry", storage::EncodeGeometry(cube));
  put("class", storage::EncodeClass({"c", "p", 1}));
  put("config", storage::EncodeDescriptorConfig({}));
  storage::SampleRecord s{cube.V, cube.V, 0.5, 0.9};
  put("samples", storage::EncodeSamples(s));
  put("block", storage::EncodeDescriptorBlock({DescriptorMatrix::Ones(2, 3), true, 1}));
  put("state", storage::EncodePcaState({2, true, 3, 4}));
  put("rtd", storage::EncodeRtd({1, {1, 2, 3}, {0.1f, 0.2f, 0.3f}}));
  put("features", storage::EncodeFeatures({1, {0, 4, 2}, 0.3, false}));
  put("distinction", storage::EncodeDistinction({1, {0.5f}, {-1.0f}, {0.4f}}));
  put("dstate", storage::EncodeDistinctionState({}));
}

}  // namespace
}  // namespace shapedb
