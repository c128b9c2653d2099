#pragma once
// StoreValidator: the checks every reader of a tile store runs before it
// trusts a byte of it. TileStore::open is the one reader in the tree and goes
// through these; a tool that wants a store opens it with TileStore.
//
// A store is untrusted input: its files may be directories, FIFOs, devices or
// links to /dev/zero, of any size and content. A file is read only when it is
// a regular file no larger than its cap (the type is checked before it is
// opened, so a FIFO never blocks); the manifest is checked against the grid it
// describes, and each index entry against the grid and the largest payload a
// tile can take. Every failure is an error value that names the file and what
// was expected; nothing throws. Free functions without state: any thread.

#include <terrain/Result.h>
#include <terrain/StoreFormat.h>
#include <terrain/TileGrid.h>

#include <cstdint>
#include <string>
#include <vector>

namespace terrain {

// Far above any real manifest (a few KiB; sources and levels are small lists).
inline constexpr std::uint64_t kMaxManifestBytes = std::uint64_t{16} << 20;

// The bytes of `path` when it is a regular file of at most maxBytes.
Result<std::vector<std::uint8_t>> readStoreFile(const std::string& path, std::uint64_t maxBytes);

// The manifest of the store in `directory`: read under kMaxManifestBytes,
// parsed field by field (manifestFromJson) and checked against its grid and
// its frame (checkManifestGrid, checkManifestFrame).
Result<Manifest> readManifest(const std::string& directory);
// The checks against the grid: level_stats holds one entry per level, each
// matching the grid's steps, samples and tiles; the index can count the tiles.
Result<void> checkManifestGrid(const Manifest& m, const std::string& where);

// The checks of what places the samples: a geotransform that does not
// collapse them (a non-zero, finite determinant); a geographic store's
// corners and frame origin within latitude +-90 and longitude +-540; a
// positive linear unit or spacing; a non-zero height scale; metric bounds in
// order and heights within +-100 km; and every corner sample at a finite
// point within 1e9 m of the frame's origin. The key is named in the message.
Result<void> checkManifestFrame(const Manifest& m, const std::string& where);

// The index of the store in `directory`, its size checked to be exactly the
// header and one entry per tile of `grid` before it is read, and each entry
// checked with checkEntry.
Result<std::vector<TileEntry>> readIndex(const std::string& directory, const Manifest& m);
// An entry inside the grid, with a known codec, a stored size the codec can
// produce for a tile and an offset inside the largest pack the grid can have.
// The end of the actual pack is checked per read: a truncated pack fails only
// the tiles it cuts.
Result<void> checkEntry(const TileEntry& e, const Manifest& m, const std::string& where);

} // namespace terrain
