#pragma once
// Image codecs (thesis ch. 3.4 and 5): how one pixel region's colour and
// depth become the bytes that travel between ranks, and back. One codec per
// file in parallel/src/codecs/, behind this one interface; PixelRegion's wire
// format names the codec of every region, so the receiver needs nothing else.
//
//   none          raw rgba rows, then raw depth floats
//   rle64         64-bit tokens (two pixels at a time) run-length coded
//   rle-component each colour component (r, g, b, a) run-length coded on its own
//   rle-swizzle   the colour bits reordered into byte planes of high, middle
//                 and low bits, each plane run-length coded (fig. 3.10)
//   yuv420        lossy: Y per pixel, U and V averaged over the non-background
//                 pixels of each 2x2 block; background pixels decode exactly
//   yuv420-rle    yuv420, its planes run-length coded
//   lz4, zstd     the Debian libraries over the colour bytes (and depth bytes)
// Depth (reversed-Z floats, 0 = sky) is always lossless: raw under `none`,
// the depth coder (codecs/DepthCoder) under the RLE and YUV codecs, and the
// general compressor under lz4 and zstd.
//
// decode trusts nothing: the payload comes from another process. Every
// length and offset is checked against the region's size (known before the
// payload: the rectangle is checked first), output never grows past it, and
// damaged or truncated input is an error, never a crash or an out-of-bounds
// read.

#include <parallel/CodecId.h>
#include <parallel/PixelRegion.h>

#include <terrain/Result.h>

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string_view>
#include <vector>

namespace parallel {

// One codec. codecFor gives each as an immutable singleton: encode and decode may run on
// several threads at once (their scratch buffers are per thread).
class Codec {
public:
  virtual ~Codec() = default;
  virtual CodecId id() const = 0;
  virtual std::string_view name() const = 0;
  virtual bool lossless() const = 0;
  // Appends region's pixels (rect, rgba and, when present, depth) to out.
  // `background` is the colour of pixels nothing was drawn on (the lossy
  // codecs keep them exact: with depth they are the pixels of depth 0, else
  // those of exactly that colour).
  virtual void encode(const PixelRegion& region, std::array<std::uint8_t, 4> background,
                      std::vector<std::byte>& out) const = 0;
  // Fills region.rgba (and region.depth when withDepth) for region.rect from
  // a payload encode wrote; region.rect is already checked.
  virtual terrain::Result<void> decode(std::span<const std::byte> payload, PixelRegion& region,
                                       bool withDepth) const = 0;
};

// The codec with that wire value; every CodecId has one.
const Codec& codecFor(CodecId id);
// The names in CodecId order: none, rle64, ..., zstd.
std::vector<std::string_view> codecNames();
// An unknown name is an error listing the valid ones.
terrain::Result<CodecId> codecByName(std::string_view name);

} // namespace parallel
