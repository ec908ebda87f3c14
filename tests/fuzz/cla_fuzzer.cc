// libFuzzer harness: Classification (see fuzz_targets.h).
#include "tests/fuzz/fuzz_targets.h"

extern "C" int LLVMFuzzerTestOneInput(const unsigned char* data, unsigned long size) {
  shapedb::fuzz::Classification(data, size);
  return 0;
}
