#include <parallel/PixelRegion.h>

#include <parallel/Codec.h>

#include "Bytes.h"
#include "Wire.h"

#include <algorithm>
#include <cassert>
#include <cstring>
#include <string>

namespace parallel {

using detail::ByteReader;
using detail::ByteWriter;
using terrain::fail;
using terrain::ScreenRect;

namespace {

constexpr std::uint16_t version = 1;
constexpr std::uint8_t depthFlag = 1;

std::size_t area(const ScreenRect& r) { return r.empty() ? 0 : std::size_t(r.x1 - r.x0) * std::size_t(r.y1 - r.y0); }

std::string describe(const ScreenRect& r) {
  return "[" + std::to_string(r.x0) + "," + std::to_string(r.x1) + ")x[" + std::to_string(r.y0) + "," +
         std::to_string(r.y1) + ")";
}

terrain::Result<void> checkSize(long long width, long long height) {
  if (width < 1 || height < 1 || width > maxImageSide || height > maxImageSide || width * height > maxImagePixels) {
    return fail("viewport " + std::to_string(width) + "x" + std::to_string(height) + " is outside 1x1 to " +
                std::to_string(maxImageSide) + " per side and " + std::to_string(maxImagePixels) + " pixels");
  }
  return {};
}

terrain::Result<void> checkRect(const ScreenRect& r, int width, int height, std::size_t index) {
  if (r.x0 < 0 || r.y0 < 0 || r.x0 > r.x1 || r.y0 > r.y1 || r.x1 > width || r.y1 > height) {
    return fail("region " + std::to_string(index) + ": rect " + describe(r) + " is not inside the " +
                std::to_string(width) + "x" + std::to_string(height) + " viewport");
  }
  return {};
}

terrain::Result<void> checkDepth(std::span<const float> depth, std::size_t index) {
  for (std::size_t i = 0; i < depth.size(); ++i) {
    if (!(depth[i] >= 0.0f)) {
      return fail("region " + std::to_string(index) + ": depth " + std::to_string(depth[i]) + " at pixel " +
                  std::to_string(i) + " is negative or NaN");
    }
  }
  return {};
}

terrain::Result<void> decodePixels(std::uint8_t codec, std::span<const std::byte> payload, PixelRegion& region,
                                   bool withDepth, std::size_t index) {
  if (codec >= codecCount) {
    return fail("region " + std::to_string(index) + ": unknown codec " + std::to_string(int(codec)) + " (0 to " +
                std::to_string(codecCount - 1) + " are known)");
  }
  if (auto decoded = codecFor(CodecId{codec}).decode(payload, region, withDepth); !decoded) {
    return fail("region " + std::to_string(index) + ": " + decoded.error());
  }
  return {};
}

} // namespace

terrain::Result<void> checkPartialImage(const PartialImage& image) {
  if (auto size = checkSize(image.width, image.height); !size) {
    return size;
  }
  for (std::size_t i = 0; i < image.regions.size(); ++i) {
    const PixelRegion& r = image.regions[i];
    if (auto rect = checkRect(r.rect, image.width, image.height, i); !rect) {
      return rect;
    }
    const std::size_t n = area(r.rect);
    if (r.rgba.size() != n * 4 || (!r.depth.empty() && r.depth.size() != n)) {
      return fail("region " + std::to_string(i) + ": " + std::to_string(r.rgba.size()) + " colour bytes and " +
                  std::to_string(r.depth.size()) + " depth values for " + std::to_string(n) + " pixels");
    }
    if (auto depth = checkDepth(r.depth, i); !depth) {
      return depth;
    }
  }
  return {};
}

std::vector<std::byte> toBytes(const PartialImage& image, const RegionEncoding& encoding) {
  std::vector<std::byte> bytes;
  detail::appendBytes(image, bytes, encoding);
  return bytes;
}

void detail::appendBytes(const PartialImage& image, std::vector<std::byte>& bytes, const RegionEncoding& encoding) {
  assert(checkPartialImage(image).ok() || (image.width == 0 && image.height == 0 && image.regions.empty()));
  std::size_t total = bytes.size() + std::size_t(detail::imageHeaderBytes);
  for (const PixelRegion& r : image.regions) {
    total += std::size_t(detail::regionHeaderBytes) + rawBytes(r);
  }
  bytes.reserve(total); // exact for `none`, and an upper bound of the others but on noise
  const Codec& codec = codecFor(encoding.codec);
  ByteWriter out(bytes);
  detail::WireHeader::put(out, detail::imageMagic, version);
  out.put(std::int32_t{image.width});
  out.put(std::int32_t{image.height});
  out.put(static_cast<std::uint32_t>(image.regions.size()));
  for (const PixelRegion& r : image.regions) {
    const bool withDepth = r.hasDepth() && !r.rect.empty();
    out.put(std::int32_t{r.rect.x0});
    out.put(std::int32_t{r.rect.y0});
    out.put(std::int32_t{r.rect.x1});
    out.put(std::int32_t{r.rect.y1});
    out.put(std::uint8_t{withDepth ? depthFlag : std::uint8_t{0}});
    out.put(encoding.codec);
    out.put(std::uint16_t{0});
    const std::size_t sizeAt = bytes.size();
    out.put(std::uint64_t{0});
    codec.encode(r, encoding.background, bytes); // an empty region has no depth (checkPartialImage)
    const auto payloadBytes = std::uint64_t(bytes.size() - sizeAt - sizeof(std::uint64_t));
    std::memcpy(bytes.data() + sizeAt, &payloadBytes, sizeof payloadBytes);
  }
  assert(encoding.codec != CodecId::none || bytes.size() == total);
}

terrain::Result<PartialImage> parsePartialImage(std::span<const std::byte> bytes) {
  ByteReader in(bytes);
  detail::WireHeader header;
  std::int32_t width = 0;
  std::int32_t height = 0;
  std::uint32_t count = 0;
  if (!header.get(in) || !in.get(width) || !in.get(height) || !in.get(count)) {
    return fail("partial image: " + std::to_string(bytes.size()) + " bytes, shorter than its header");
  }
  if (!header.is(detail::imageMagic, version)) {
    return fail("partial image: not a version " + std::to_string(version) + " partial image (magic " +
                std::to_string(header.magic) + ", version " + std::to_string(header.version) + ")");
  }
  if (width == 0 && height == 0 && count == 0 && in.remaining() == 0) {
    return PartialImage{}; // a rank without a valid viewport of its own (see toBytes)
  }
  if (auto size = checkSize(width, height); !size) {
    return fail("partial image: " + size.error());
  }
  if (count > in.remaining() / std::size_t(detail::regionHeaderBytes)) {
    return fail("partial image: " + std::to_string(count) + " regions cannot fit in " + std::to_string(in.remaining()) +
                " bytes");
  }
  PartialImage image;
  image.width = width;
  image.height = height;
  image.regions.reserve(count);
  for (std::uint32_t i = 0; i < count; ++i) {
    PixelRegion region;
    std::uint8_t flags = 0;
    std::uint8_t codec = 0;
    std::uint16_t reserved = 0;
    std::uint64_t payloadBytes = 0;
    std::span<const std::byte> payload;
    if (!in.get(region.rect.x0) || !in.get(region.rect.y0) || !in.get(region.rect.x1) || !in.get(region.rect.y1) ||
        !in.get(flags) || !in.get(codec) || !in.get(reserved) || !in.get(payloadBytes)) {
      return fail("partial image: truncated in the header of region " + std::to_string(i));
    }
    if ((flags & ~depthFlag) != 0 || reserved != 0) {
      return fail("partial image: region " + std::to_string(i) + " has unknown flags " + std::to_string(flags));
    }
    if (auto rect = checkRect(region.rect, width, height, i); !rect) {
      return fail("partial image: " + rect.error());
    }
    if (payloadBytes > in.remaining() || !in.take(std::size_t(payloadBytes), payload)) {
      return fail("partial image: region " + std::to_string(i) + " announces " + std::to_string(payloadBytes) +
                  " bytes, " + std::to_string(in.remaining()) + " are left");
    }
    const bool withDepth = (flags & depthFlag) != 0;
    if (withDepth && region.rect.empty()) {
      return fail("partial image: region " + std::to_string(i) + " is empty but has depth");
    }
    if (auto decoded = decodePixels(codec, payload, region, withDepth, i); !decoded) {
      return fail("partial image: " + decoded.error());
    }
    if (auto depth = checkDepth(region.depth, i); !depth) {
      return fail("partial image: " + depth.error());
    }
    image.regions.push_back(std::move(region));
  }
  if (in.remaining() != 0) {
    return fail("partial image: " + std::to_string(in.remaining()) + " bytes after the last region");
  }
  return image;
}

PixelRegion cropRegion(const terrain::Image& image, ScreenRect rect) {
  PixelRegion region;
  if (image.width <= 0 || image.height <= 0) {
    return region;
  }
  region.rect.x0 = std::clamp(rect.x0, 0, image.width);
  region.rect.x1 = std::clamp(rect.x1, region.rect.x0, image.width);
  region.rect.y0 = std::clamp(rect.y0, 0, image.height);
  region.rect.y1 = std::clamp(rect.y1, region.rect.y0, image.height);
  const std::size_t w = std::size_t(region.rect.x1 - region.rect.x0);
  const std::size_t n = area(region.rect);
  const bool withDepth = image.depth.size() == image.pixels() && image.pixels() > 0;
  if (n == 0 || image.rgba.size() != image.pixels() * 4) {
    region.rect = {region.rect.x0, region.rect.y0, region.rect.x0, region.rect.y0};
    return region;
  }
  region.rgba.resize(n * 4);
  if (withDepth) {
    region.depth.resize(n);
  }
  for (int y = region.rect.y0; y < region.rect.y1; ++y) {
    const std::size_t src = std::size_t(y) * std::size_t(image.width) + std::size_t(region.rect.x0);
    const std::size_t dst = std::size_t(y - region.rect.y0) * w;
    std::memcpy(region.rgba.data() + dst * 4, image.rgba.data() + src * 4, w * 4);
    if (withDepth) {
      std::memcpy(region.depth.data() + dst, image.depth.data() + src, w * sizeof(float));
    }
  }
  return region;
}

} // namespace parallel
