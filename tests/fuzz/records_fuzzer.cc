// libFuzzer harness: RecordDecoders (see fuzz_targets.h).
#include "tests/fuzz/fuzz_targets.h"

extern "C" int LLVMFuzzerTestOneInput(const unsigned char* data, unsigned long size) {
  shapedb::fuzz::RecordDecoders(data, size);
  return 0;
}
