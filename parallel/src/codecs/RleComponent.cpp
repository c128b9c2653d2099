// rle-component (thesis fig. 3.9): the r, g, b and a planes, each
// run-length coded on its own; then the depth coder.

#include "ColourDepthCodec.h"
#include "Planes.h"
#include "Rle.h"

namespace parallel::codecs {

namespace {

void appendColour(const std::uint8_t* rgba, std::size_t n, std::vector<std::byte>& out) {
  std::uint8_t* planes = scratch(Scratch::planes, 4 * n);
  splitPlanes(rgba, n, planes);
  appendPlaneRuns(planes, n, out);
}

terrain::Result<void> readColour(std::span<const std::byte>& in, std::uint8_t* rgba, std::size_t n) {
  std::uint8_t* planes = scratch(Scratch::planes, 4 * n);
  if (auto runs = readPlaneRuns(in, planes, n, "colour"); !runs) {
    return runs;
  }
  mergePlanes(planes, n, rgba);
  return {};
}

} // namespace

const Codec& rleComponentCodec() {
  static const ColourDepthCodec codec(CodecId::rleComponent, "rle-component", {appendColour, readColour});
  return codec;
}

} // namespace parallel::codecs
