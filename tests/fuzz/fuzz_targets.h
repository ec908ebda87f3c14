// Entry points shared by the libFuzzer harnesses (tests/fuzz/*_fuzzer.cc, built with clang
// and -DSHAPEDB_FUZZ=ON) and by the corpus replay test of the normal run. Each must return
// normally for every input: a crash, a sanitizer report or an exception is a bug.
#pragma once

#include <cstddef>
#include <cstdint>

namespace shapedb::fuzz {

// Every mesh reader of shapedb's own (OFF, OBJ, PLY, STL and sniffing) on the bytes, with
// small element limits. Never Assimp: ParseMesh refuses content sniffed as an Assimp format.
void MeshReaders(const std::uint8_t* data, std::size_t size);
// The Assimp readers through ParseMesh (so no file is ever opened): the first byte picks the
// format (glTF, GLB, 3MF, COLLADA, FBX, by its value modulo 5), the rest is the file. Fuzzed
// only by the long form of tests/run_reliability.sh: Debian's Assimp is not built for
// fuzzing and crashes on some malformed files.
void AssimpReaders(const std::uint8_t* data, std::size_t size);
// The .cla parser, and a round trip of whatever parses.
void Classification(const std::uint8_t* data, std::size_t size);
// Every Cap'n Proto record decoder of the store.
void RecordDecoders(const std::uint8_t* data, std::size_t size);
// The server's routes (server/routes.h) on one request decoded from the bytes, against a small
// database made on the first call (server_fuzz_target.cc): "METHOD\nPATH?QUERY\nUPLOAD NAME\n"
// and the upload's content; a first byte with its low bit set adds the writer's token.
void ServerRoutes(const std::uint8_t* data, std::size_t size);

}  // namespace shapedb::fuzz
