#include "CodecFuzz.h"

#include <cstdio>
#include <cstdlib>
#include <cstring>

namespace parterra::bench {

namespace {

// The one region of the wrapped image, at an odd offset in a larger viewport.
terrain::ScreenRect rectOf(const FuzzCase& c) { return {3, 1, 3 + c.width, 1 + c.height}; }

[[noreturn]] void broken(const FuzzCase& c, const char* what) {
  std::fprintf(stderr, "codec %d, %dx%d%s, %zu payload bytes: %s\n", int(c.codec), c.width, c.height,
               c.withDepth ? " with depth" : "", c.payload.size(), what);
  std::abort();
}

void put(std::vector<std::byte>& out, const void* data, std::size_t n) {
  const auto* p = static_cast<const std::byte*>(data);
  out.insert(out.end(), p, p + n);
}

} // namespace

FuzzCase parseFuzzInput(std::span<const std::byte> input) {
  FuzzCase c;
  if (input.size() < fuzzHeaderBytes) {
    return c;
  }
  c.codec = parallel::CodecId(std::uint8_t(input[0]) % parallel::codecCount);
  c.width = 1 + std::uint8_t(input[1]) % 64;
  c.height = 1 + std::uint8_t(input[2]) % 64;
  c.withDepth = (std::uint8_t(input[3]) & 1U) != 0;
  c.payload = input.subspan(fuzzHeaderBytes);
  return c;
}

std::vector<std::byte> fuzzInput(parallel::CodecId codec, int width, int height, bool withDepth,
                                 std::span<const std::byte> payload) {
  std::vector<std::byte> input{std::byte(codec), std::byte(width - 1), std::byte(height - 1),
                               std::byte(withDepth ? 1 : 0)};
  input.insert(input.end(), payload.begin(), payload.end());
  return input;
}

bool runFuzzCase(const FuzzCase& c) {
  const parallel::Codec& codec = parallel::codecFor(c.codec);
  const std::size_t n = std::size_t(c.width) * std::size_t(c.height);
  parallel::PixelRegion region;
  region.rect = rectOf(c);
  const bool accepted = codec.decode(c.payload, region, c.withDepth).ok();
  if (accepted && (region.rgba.size() != 4 * n || region.depth.size() != (c.withDepth ? n : 0))) {
    broken(c, "a decode that succeeded has the wrong size");
  }

  // The same payload as the one region of a partial image.
  std::vector<std::byte> wire;
  wire.reserve(48 + c.payload.size());
  const std::uint32_t magic = 0x49505450;
  const std::uint16_t version = 1;
  const std::uint16_t zero16 = 0;
  const std::int32_t size[2] = {70, 70};
  const std::uint32_t regions = 1;
  put(wire, &magic, 4);
  put(wire, &version, 2);
  put(wire, &zero16, 2);
  put(wire, size, 8);
  put(wire, &regions, 4);
  const terrain::ScreenRect r = rectOf(c);
  const std::int32_t rect[4] = {r.x0, r.y0, r.x1, r.y1};
  put(wire, rect, 16);
  const std::uint8_t flags[2] = {std::uint8_t(c.withDepth ? 1 : 0), std::uint8_t(c.codec)};
  put(wire, flags, 2);
  put(wire, &zero16, 2);
  const auto payloadBytes = std::uint64_t(c.payload.size());
  put(wire, &payloadBytes, 8);
  wire.insert(wire.end(), c.payload.begin(), c.payload.end());
  const auto parsed = parallel::parsePartialImage(wire);
  if (parsed.ok()) {
    if (!accepted) {
      broken(c, "the parser accepted what the codec refused");
    }
    if (!parallel::checkPartialImage(*parsed).ok() || parsed->regions.size() != 1) {
      broken(c, "a parsed image breaks its invariants");
    }
    if (parsed->regions[0].rgba != region.rgba ||
        (c.withDepth && std::memcmp(parsed->regions[0].depth.data(), region.depth.data(), n * sizeof(float)) != 0)) {
      broken(c, "the parser and the codec decode differently");
    }
  }
  return accepted;
}

} // namespace parterra::bench
