// One libFuzzer executable per target: HMT_FUZZ_TARGET names it (tests/fuzz/CMakeLists.txt).
#include "targets.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  hmt::fuzz::HMT_FUZZ_TARGET(data, size);
  return 0;
}
