// rle64 (thesis 3.4.1): the colour as 64-bit tokens, two pixels each,
// run-length coded; an odd last pixel raw; then the depth coder.

#include "ColourDepthCodec.h"
#include "Planes.h"
#include "Rle.h"

namespace parallel::codecs {

namespace {

void appendColour(const std::uint8_t* rgba, std::size_t n, std::vector<std::byte>& out) {
  appendWordRuns(rgba, n / 2, out);
  appendRaw(rgba + (n / 2) * 8, (n % 2) * 4, out);
}

terrain::Result<void> readColour(std::span<const std::byte>& in, std::uint8_t* rgba, std::size_t n) {
  if (auto runs = readWordRuns(in, rgba, n / 2, "colour"); !runs) {
    return runs;
  }
  return readRaw(in, rgba + (n / 2) * 8, (n % 2) * 4, "odd last pixel");
}

} // namespace

const Codec& rle64Codec() {
  static const ColourDepthCodec codec(CodecId::rle64, "rle64", {appendColour, readColour});
  return codec;
}

} // namespace parallel::codecs
