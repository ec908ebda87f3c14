// libFuzzer harness: AssimpReaders (see fuzz_targets.h). Run only by the long form of
// tests/run_reliability.sh (FUZZ_ASSIMP, FUZZ_SECONDS >= 300).
#include "tests/fuzz/fuzz_targets.h"

extern "C" int LLVMFuzzerTestOneInput(const unsigned char* data, unsigned long size) {
  shapedb::fuzz::AssimpReaders(data, size);
  return 0;
}
