#pragma once
// TileCodec: one tile's samples to bytes and back.
//
// Encoding: raw samples -> little-endian sample bytes (the checksum is taken
// here) -> filter -> compressor. The filter makes terrain compress well:
// integer samples are replaced by their difference to the previous sample of
// the row (the first of a row by the first of the row above), modulo 2^16;
// then the bytes are split into planes (all low bytes, then all high bytes).
// Float samples are only split into planes. Decoding inverts every step and
// checks sizes and the checksum, so a damaged payload is an error, never
// garbage heights.

#include <terrain/Result.h>
#include <terrain/StoreFormat.h>

#include <cstdint>
#include <vector>

namespace terrain {

// What encodeTile gives: the payload and the checksum its index entry records.
struct EncodedTile {
  std::vector<std::uint8_t> bytes;
  std::uint32_t checksum = 0; // CRC-32 of the raw little-endian samples
};

// `raw` holds rowLength*rows raw values (exact integers for integer types).
// Fails only when the compressor does.
Result<EncodedTile> encodeTile(const float* raw, int rowLength, int rows, SampleType type, Codec codec);

// The most bytes encodeTile can produce for rowLength*rows samples: the
// compressor's worst case. A stored size above it is a damaged index.
std::uint64_t maxEncodedBytes(int rowLength, int rows, SampleType type, Codec codec);

// Decodes into rowLength*rows raw values; `where` names the store and tile.
Result<std::vector<float>> decodeTile(const std::uint8_t* data, std::size_t bytes, int rowLength, int rows,
                                      SampleType type, Codec codec, std::uint32_t checksum, const std::string& where);

} // namespace terrain
