#pragma once
// The harness of the store-reader fuzzers (parterra-store-fuzz, the seeded
// mutator, and parterra-store-libfuzzer): one input names a target, then
// holds the bytes that target reads. Each target runs a reader of untrusted
// store or path bytes; it must end in an error or in a value that holds its
// invariants. Anything else is reported and abort()s; a bad read is ASan's
// and UBSan's to find.
//
// Input: u8 target (mod storeTargetCount), then
//   tile:      u8 sample type, u8 codec (each mod 3), u8 row length - 1,
//              u8 rows - 1 (each mod 72), u32 checksum (LE), payload
//              -> terrain::decodeTile
//   index:     the bytes of tiles.idx -> decodeIndex, then checkEntry for
//              every entry, against fuzzManifest()
//   manifest:  the text of manifest.json -> manifestFromJson,
//              checkManifestGrid, checkManifestFrame; what they accept is
//              placed (GeoFrame) and flown over (the built-in Fly Over)
//   keyframes: the text of a keyframe file -> CameraPath::fromToml against
//              fuzzManifest(), with a ground height for `agl`

#include <terrain/StoreFormat.h>

#include <cstddef>
#include <cstdint>
#include <optional>
#include <random>
#include <span>
#include <string_view>
#include <vector>

namespace parterra::bench {

enum class StoreTarget : std::uint8_t { tile = 0, index = 1, manifest = 2, keyframes = 3 };
inline constexpr int storeTargetCount = 4;

std::string_view storeTargetName(StoreTarget t);
std::optional<StoreTarget> storeTargetByName(std::string_view name);

// The input of a target's bytes.
std::vector<std::byte> storeFuzzInput(StoreTarget target, std::span<const std::byte> body);

// Runs the input's reader and checks the invariants of a success; returns
// whether the reader accepted it.
bool runStoreFuzzCase(std::span<const std::byte> input);

// Valid inputs of a target (whole inputs, target byte included), for seeds.
std::vector<std::vector<std::byte>> storeSeeds(StoreTarget target, std::mt19937_64& rng);

// The store the index and keyframe targets read against: a geographic
// 100x70 raster in tiles of 16 (4 levels).
const terrain::Manifest& fuzzManifest();

// Words worth inserting into a target's text (JSON or TOML tokens, and
// numbers at the edges: NaN, infinities, 1e300, 2^31, 2^63, negatives).
std::span<const std::string_view> storeDictionary(StoreTarget target);

} // namespace parterra::bench
