#include <parallel/render/FrameOptions.h>

#include <string>

namespace parallel {

terrain::Result<Benchmark> parseBenchmark(std::string_view name) {
  if (name == "none") {
    return Benchmark::none;
  }
  if (name == "no-render") {
    return Benchmark::noRender;
  }
  if (name == "transmit-only") {
    return Benchmark::transmitOnly;
  }
  return terrain::fail("unknown benchmark '" + std::string(name) + "' (expected none, no-render or transmit-only)");
}

} // namespace parallel
