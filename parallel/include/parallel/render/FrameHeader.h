#pragma once
// FrameHeader: what rank 0 sends every rank before a parallel frame, as a
// typed, versioned binary message (magic "PTFH"), checked on parse: the
// frame number, camera, mode, the decomposition (strip splits or range
// bounds), the compositor and codec rank 0 picked, the codecs to probe and
// how the frame is drawn. Plain data; serialise and parse are pure.

#include <parallel/CodecId.h>
#include <parallel/Compositor.h>
#include <parallel/Mode.h>

#include <terrain/Camera.h>
#include <terrain/LodSelector.h>
#include <terrain/Result.h>

#include <cstddef>
#include <cstdint>
#include <vector>

namespace parallel {

// What a viewer switches between frames, sent in every header so that every
// rank draws the frame alike (parterra-view's keys 1, 2, 3, 4 and R).
struct DrawToggles {
  bool wireframe = false;
  bool lodColours = false;
  bool tileBounds = false;
  bool rankColours = false; // each rank tints its tiles (thesis fig. 5.12)
  bool roi = false;         // region-of-interest read-back (RunConfig::roi)
  std::uint8_t bits() const;
  static DrawToggles fromBits(std::uint8_t bits); // bits() of a DrawToggles; higher bits are ignored
  bool operator==(const DrawToggles&) const = default;
};

// What rank 0 sends every rank before a frame.
struct FrameHeader {
  std::int32_t frame = 0;
  bool stop = false; // no frame: the run ends
  terrain::Camera camera;
  Mode mode = Mode::Single;
  std::int32_t groups = 1;                        // hybrid: G groups of N / G ranks (HybridLayout); else 1
  std::vector<std::int32_t> splits;               // sort-first: N + 1 column bounds, 0 .. width; hybrid: G + 1
  std::vector<double> ranges;                     // sort-last: N + 1 range bounds, 0 .. 1; hybrid: N / G + 1
                                                  // for each group in turn (its strip's tiles)
  CompositorId compositor = CompositorId::serial; // rank 0 picks it
  CodecId codec = CodecId::none;                  // the codec of every compositing message (rank 0 picks it under auto)
  std::uint16_t probes = 0; // codec = auto: bit c: after the frame every rank tries codec c on its image
  // Radix-k: the factors of every compositing (their product the ranks of
  // one: N, or N / G in a hybrid group), rank 0's choice; empty otherwise.
  std::vector<std::int32_t> radices;
  DrawToggles toggles; // how the frame is drawn and read back
  std::vector<std::byte> serialise() const;
  // Checks every field (sizes, finite numbers, bounds in order) against the run.
  static terrain::Result<FrameHeader> parse(const std::vector<std::byte>& bytes, int ranks);
};

// The share of `set` rank `rank` draws under `header`: sort-first the
// tiles whose screen rectangle meets its strip; sort-last its range of the
// set's tiles in Z order, `tileParts` units a tile, so a range that ends
// inside a tile leaves its rank that part of the tile's triangles; hybrid
// its range of its group's strip's tiles; single the whole set. The shares
// cover the set, each tile's parts exactly once (sort-first, hybrid: once in
// each strip it meets).
std::vector<terrain::RenderTile> shareOf(const terrain::RenderingSet& set, const FrameHeader& header, int rank,
                                         int tileParts);
// The window rank `rank` of `ranks` clears, draws and reads back under
// `header`: sort-first its strip, hybrid its group's strip, else the whole
// viewport.
terrain::ScreenRect windowOf(const FrameHeader& header, int rank, int ranks);
// The tiles of `tiles` (in their order) whose screen rectangle meets the
// strip of columns [x0, x1) and rows [0, height).
std::vector<terrain::RenderTile> stripTiles(const std::vector<terrain::RenderTile>& tiles, int x0, int x1, int height);
// Hybrid: the tiles group `group`'s ranks split into ranges: its strip's
// (stripTiles), or the whole set when there is one group (as sort-last).
std::vector<terrain::RenderTile> groupTiles(const terrain::RenderingSet& set, const FrameHeader& header, int group);
// The part of `tiles` a range [from, to) (positions in [0, 1]) takes, `tileParts` units a tile.
std::vector<terrain::RenderTile> rangeOf(const std::vector<terrain::RenderTile>& tiles, double from, double to,
                                         int tileParts);
// A sort-last range bound (a position in [0, 1]) in units of an axis `length` long.
std::int64_t rangeUnit(double position, std::int64_t length);

} // namespace parallel
