// The libFuzzer entry point over the same harness (CodecFuzz.h); built with
// -DPARTERRA_LIBFUZZER=ON under clang. Seeds: tests/parallel/codec-corpus/.

#include "CodecFuzz.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  parterra::bench::runFuzzCase(
      parterra::bench::parseFuzzInput(std::span(reinterpret_cast<const std::byte*>(data), size)));
  return 0;
}
