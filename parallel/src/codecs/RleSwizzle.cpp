// rle-swizzle (thesis fig. 3.10): the colour bits reordered so that byte
// plane 0 holds the two highest bits of r, g, b and a, plane 1 the next two,
// down to plane 3 with the lowest; each plane run-length coded (smooth colour
// gives long runs in the high planes); then the depth coder.

#include "ColourDepthCodec.h"
#include "Planes.h"
#include "Rle.h"

namespace parallel::codecs {

namespace {

// The swizzle is a transpose of 4x4 groups of 2 bits (component c, bit group
// k from the top -> byte k, position c), so the same tables undo it:
// swizzled = table[0][r] | table[1][g] | table[2][b] | table[3][a] and
// rgba = table[0][plane 0] | ... | table[3][plane 3] (both little-endian words).
constexpr std::array<std::array<std::uint32_t, 256>, 4> swizzleTables = [] {
  std::array<std::array<std::uint32_t, 256>, 4> t{};
  for (std::uint32_t c = 0; c < 4; ++c) {
    for (std::uint32_t v = 0; v < 256; ++v) {
      std::uint32_t word = 0;
      for (std::uint32_t k = 0; k < 4; ++k) {
        word |= ((v >> (6 - 2 * k)) & 3U) << (8 * k + 6 - 2 * c);
      }
      t[c][v] = word;
    }
  }
  return t;
}();

inline std::uint32_t swizzle(std::uint8_t b0, std::uint8_t b1, std::uint8_t b2, std::uint8_t b3) {
  return swizzleTables[0][b0] | swizzleTables[1][b1] | swizzleTables[2][b2] | swizzleTables[3][b3];
}

void appendColour(const std::uint8_t* rgba, std::size_t n, std::vector<std::byte>& out) {
  std::uint8_t* planes = scratch(Scratch::planes, 4 * n);
  for (std::size_t i = 0; i < n; ++i) {
    const std::uint32_t s = swizzle(rgba[4 * i], rgba[4 * i + 1], rgba[4 * i + 2], rgba[4 * i + 3]);
    planes[i] = std::uint8_t(s);
    planes[n + i] = std::uint8_t(s >> 8);
    planes[2 * n + i] = std::uint8_t(s >> 16);
    planes[3 * n + i] = std::uint8_t(s >> 24);
  }
  appendPlaneRuns(planes, n, out);
}

terrain::Result<void> readColour(std::span<const std::byte>& in, std::uint8_t* rgba, std::size_t n) {
  std::uint8_t* planes = scratch(Scratch::planes, 4 * n);
  if (auto runs = readPlaneRuns(in, planes, n, "bit"); !runs) {
    return runs;
  }
  for (std::size_t i = 0; i < n; ++i) {
    const std::uint32_t v = swizzle(planes[i], planes[n + i], planes[2 * n + i], planes[3 * n + i]);
    std::memcpy(rgba + 4 * i, &v, 4);
  }
  return {};
}

} // namespace

const Codec& rleSwizzleCodec() {
  static const ColourDepthCodec codec(CodecId::rleSwizzle, "rle-swizzle", {appendColour, readColour});
  return codec;
}

} // namespace parallel::codecs
