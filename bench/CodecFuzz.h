#pragma once
// The decode harness of the codec fuzzers (parterra-codec-fuzz, the seeded
// mutator, and the libFuzzer entry point): one input names a codec, a small
// rect and the depth flag, then the payload; it is decoded through the codec
// and, wrapped in a one-region partial image, through parsePartialImage.
// Decoding must end in an error or in a region that holds its invariants;
// anything else is reported and abort()s, and a bad read is ASan's to find.
//
// Input: u8 codec (mod codecCount), u8 width - 1, u8 height - 1 (each mod
// 64), u8 flags (bit 0: depth), payload.

#include <parallel/Codec.h>
#include <parallel/PixelRegion.h>

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

namespace parterra::bench {

inline constexpr std::size_t fuzzHeaderBytes = 4;

struct FuzzCase {
  parallel::CodecId codec = parallel::CodecId::none;
  int width = 1;  // 1..64
  int height = 1; // 1..64
  bool withDepth = false;
  std::span<const std::byte> payload;
};

// The case of an input (short inputs: the empty payload of a 1x1 raw region).
FuzzCase parseFuzzInput(std::span<const std::byte> input);
// The input of a case.
std::vector<std::byte> fuzzInput(parallel::CodecId codec, int width, int height, bool withDepth,
                                 std::span<const std::byte> payload);

// Decodes the case both ways and checks the invariants of a success; returns
// whether the codec accepted it.
bool runFuzzCase(const FuzzCase& c);

} // namespace parterra::bench
