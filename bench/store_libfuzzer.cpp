// The libFuzzer entry point over the store-reader harness (StoreFuzz.h);
// built with -DPARTERRA_LIBFUZZER=ON under clang. Seeds: tests/terrain/store-corpus/.

#include "StoreFuzz.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  parterra::bench::runStoreFuzzCase(std::span(reinterpret_cast<const std::byte*>(data), size));
  return 0;
}
