// One libFuzzer target per parser: MHSLAM_FUZZ_TARGET names the entry of
// fuzz_targets.h this binary drives (set by fuzz/CMakeLists.txt).
#include <cstddef>
#include <cstdint>

#include "fuzz/fuzz_targets.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  mhslam::fuzz::MHSLAM_FUZZ_TARGET(data, size);
  return 0;
}
