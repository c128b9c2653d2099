#pragma once
// Sizes of the wire formats' fixed parts (PixelRegion.h, Compositing.h), for
// the parsers and for the compositors' plans.

#include <parallel/PixelRegion.h>

#include <cstddef>
#include <cstdint>
#include <vector>

namespace parallel::detail {

inline constexpr std::uint32_t imageMagic = 0x49505450;        // "PTPI"
inline constexpr std::uint32_t contributionMagic = 0x4d435450; // "PTCM"
inline constexpr std::uint32_t traceMagic = 0x52545450;        // "PTTR"
inline constexpr std::int64_t imageHeaderBytes = 20;
inline constexpr std::int64_t regionHeaderBytes = 28;
inline constexpr std::int64_t contributionHeaderBytes = 16; // before the error text and the image

// toBytes, appended to `out` (so that a message header and the image take one copy).
void appendBytes(const PartialImage& image, std::vector<std::byte>& out, const RegionEncoding& encoding = {});

} // namespace parallel::detail
