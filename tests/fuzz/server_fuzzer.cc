// libFuzzer harness: ServerRoutes (see fuzz_targets.h).
#include "tests/fuzz/fuzz_targets.h"

extern "C" int LLVMFuzzerTestOneInput(const unsigned char* data, unsigned long size) {
  shapedb::fuzz::ServerRoutes(data, size);
  return 0;
}
