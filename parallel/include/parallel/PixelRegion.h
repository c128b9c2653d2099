#pragma once
// Pixel regions: how rendered pixels travel between ranks.
//
// A rank's contribution to a frame is a PartialImage: the viewport size and
// a list of rectangles of pixels, each with colour and optionally depth;
// pixels in no region are background. A full read-back is one region over
// the viewport; region-of-interest read-back makes several small ones; a
// sort-first rank sends its strip colour-only.
//
// Regions of one image may overlap: a pixel covered twice takes the nearer
// depth, the earlier region winning ties (the same rule as between ranks, see
// Compositor.h). A region without depth counts as nearest everywhere it
// covers.
//
// Wire format (native little-endian; version 1):
//   image:  u32 magic "PTPI", u16 version, u16 0, i32 width, i32 height, u32 regionCount, regions...
//   region: i32 x0, y0, x1, y1, u8 flags (bit 0: depth), u8 codec, u16 0, u64 payloadBytes, payload
// The codec byte is a CodecId (Codec.h) and the payload is that codec's code
// of the region's colour and, with the depth flag, depth; every region may
// have its own codec, and a payload needs nothing but its rect and flags to
// decode. An empty region's payload is empty. An unknown codec is an error.
//
// parsePartialImage trusts nothing: bytes come from another process, so
// every length, offset, rectangle and depth value is checked and damaged or
// truncated input is an error, never a crash or an out-of-bounds read.

#include <parallel/CodecId.h>

#include <terrain/Camera.h>
#include <terrain/Image.h>
#include <terrain/Result.h>

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

namespace parallel {

// One rectangle of a PartialImage's pixels: colour and, optionally, depth.
struct PixelRegion {
  terrain::ScreenRect rect;       // inside the viewport; may be empty
  std::vector<std::uint8_t> rgba; // rect width * height * 4, top row first
  std::vector<float> depth;       // empty: colour only; else width * height, reversed-Z (0 = sky)
  bool hasDepth() const { return !depth.empty(); }
};

// Bytes of a region's pixels uncoded: colour, and depth when it has depth.
inline std::size_t rawBytes(const PixelRegion& region) {
  return region.rgba.size() + region.depth.size() * sizeof(float);
}

struct PartialImage {
  int width = 0;
  int height = 0;
  std::vector<PixelRegion> regions; // pixels in no region are background
};

inline constexpr int maxImageSide = 32768;             // pixels, per side
inline constexpr long long maxImagePixels = 1LL << 26; // 64 Mi pixels (8192 x 8192)

// The invariants every function here relies on: 1 <= width, height <=
// maxImageSide, width * height <= maxImagePixels; every rect has x0 <= x1,
// y0 <= y1 and lies inside [0, width) x [0, height); rgba and depth have the
// sizes above; depth values are >= 0 and not NaN.
terrain::Result<void> checkPartialImage(const PartialImage& image);

// How toBytes codes the regions' pixels.
struct RegionEncoding {
  CodecId codec = CodecId::none;                        // the codec of every region
  std::array<std::uint8_t, 4> background{0, 0, 0, 255}; // the lossy codecs keep colour-only pixels of this colour exact
};

// Serialises a valid image (checkPartialImage passes), or the empty 0x0
// image with no regions, which a rank whose own viewport is bad sends so
// that it still takes part (asserted).
std::vector<std::byte> toBytes(const PartialImage& image, const RegionEncoding& encoding = {});
// Parses and checks bytes from toBytes; the image returned passes
// checkPartialImage or is the empty 0x0 image.
terrain::Result<PartialImage> parsePartialImage(std::span<const std::byte> bytes);

// The pixels of `image` inside rect (clipped to the image) as a region;
// with depth when the image has depth. For full-frame read-backs.
PixelRegion cropRegion(const terrain::Image& image, terrain::ScreenRect rect);

} // namespace parallel
