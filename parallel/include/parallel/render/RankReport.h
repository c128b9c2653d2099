#pragma once
// RankReport: what one rank sends rank 0 after each parallel frame, as a
// typed, versioned binary message (magic "PTRR", version), checked on parse
// as FrameHeader is. It joins a rank's stages (RankFrame) to rank 0's
// coordination (FrameCoordinator):
//  - the rank's statistics, by layer (RankStats);
//  - its compositing messages as sent (bytes uncoded and coded) and, under
//    codec = auto, its probes of the codecs the header asked for;
//  - its balancing report (loadbalance::RankReport: times, triangles, bytes
//    and tiles loaded and, for the balancers that need it, the tiles it holds);
//  - the mesh counts of the tiles it uploaded first in this frame;
//  - with fill = "fragments", what each tile it drew whole filled;
//  - its trace (Trace.h), which the link model replays.
// Sent after the frame's compositing, so none of it is in the timed frame.
// Plain data; serialise and parse are pure and thread-safe.

#include <parallel/CodecChooser.h>
#include <parallel/CodecId.h>
#include <parallel/Trace.h>
#include <parallel/render/RankStats.h>

#include <loadbalance/Balancer.h>

#include <terrain/LodSelector.h>
#include <terrain/MeshCounts.h>
#include <terrain/Result.h>

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

namespace parallel {

// The stages a rank's share drives before compositing: its render time
// (loadbalance::RankReport::renderMs), what the balancers even out.
inline constexpr const char* kRenderStages[] = {"select", "fetch", "upload", "clear", "draw", "roi", "readback"};

// fill = "fragments": one tile a rank drew whole, the fragments that passed
// the depth test and its footprint's pixels within the rank's window.
struct FillRecord {
  std::uint64_t code = 0; // TileKey::code
  std::uint32_t fragments = 0, pixels = 0;
};

// One codec's figures coding a sample of this rank's image (the header's probes).
struct CodecProbe {
  CodecId codec = CodecId::none;
  CodingSample sample;
};

struct RankReport {
  static constexpr std::uint32_t kMagic = 0x52525450; // "PTRR"
  static constexpr std::uint16_t kVersion = 1;
  static constexpr std::uint32_t kMaxTiles = 1u << 24; // per list (held, mesh counts, fills)

  RankStats stats;
  CodingSample sent; // the frame's compositing messages as this rank sent them
  std::vector<CodecProbe> probes;
  loadbalance::RankReport balance;
  std::vector<terrain::MeshCounts::Record> meshCounts; // key and bands (full: filled in by parse from the table)
  std::vector<FillRecord> fills;
  Trace trace;

  std::vector<std::byte> serialise() const;

  // What rank 0 checks a report against.
  struct Expected {
    int rank = 0;                                // the sender, named in errors
    std::uint16_t probes = 0;                    // the header's probes: bit c, codec c may be reported, once
    const terrain::TileTable* table = nullptr;   // the store's tiles: every key reported must be one
    const terrain::MeshCounts* counts = nullptr; // plausible() of reported mesh counts
    double viewportPixels = 0;                   // a fill record's pixels at most this
  };
  // Every field checked: magic and version, sizes, finite and non-negative
  // figures, keys of tiles of the store, plausible counts and fills, sorted
  // held tiles, and the trace. Errors name the rank and the record.
  static terrain::Result<RankReport> parse(std::span<const std::byte> bytes, const Expected& expected);
};

} // namespace parallel
