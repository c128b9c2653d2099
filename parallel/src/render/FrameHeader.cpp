#include <parallel/render/FrameHeader.h>

#include <parallel/Decomposition.h>

#include <loadbalance/RenderingSet.h>

#include "../Bytes.h"

#include <algorithm>
#include <cmath>
#include <string>

namespace parallel {

namespace {

constexpr std::uint32_t kHeaderMagic = 0x50544648; // "PTFH"
constexpr std::uint8_t kToggleBits = 5;

bool finite(const glm::dvec3& v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); }

// What is wrong with a header's groups, strips and ranges for `ranks` ranks ("" if nothing).
std::string decompositionProblem(const FrameHeader& h, int ranks) {
  const int width = h.camera.width;
  if (h.mode == Mode::Hybrid) {
    if (auto layout = hybridLayout(ranks, h.groups); !layout) {
      return layout.error();
    }
  } else if (h.groups != 1) {
    return std::to_string(h.groups) + " groups in " + std::string(modeName(h.mode)) + " (expected 1)";
  }
  const int strips = h.mode == Mode::Hybrid ? h.groups : ranks;
  if (h.mode == Mode::SortFirst || h.mode == Mode::Hybrid) {
    if (h.splits.size() != std::size_t(strips) + 1 || h.splits.front() != 0 || h.splits.back() != width ||
        !std::is_sorted(h.splits.begin(), h.splits.end())) {
      return "strip bounds must be " + std::to_string(strips + 1) + " columns rising from 0 to " +
             std::to_string(width);
    }
  }
  if (composites(h.mode)) {
    // Sort-last: one partition of [0, 1] over the ranks; hybrid: one per group over its ranks.
    const int partitions = h.mode == Mode::Hybrid ? h.groups : 1;
    const auto bounds = std::size_t(ranks / partitions) + 1;
    const bool finiteRanges = std::all_of(h.ranges.begin(), h.ranges.end(), [](double v) { return std::isfinite(v); });
    bool partitioned = finiteRanges && h.ranges.size() == bounds * std::size_t(partitions);
    for (std::size_t p = 0; partitioned && p < std::size_t(partitions); ++p) {
      const auto first = h.ranges.begin() + std::ptrdiff_t(p * bounds);
      partitioned = *first == 0.0 && *(first + std::ptrdiff_t(bounds) - 1) == 1.0 &&
                    std::is_sorted(first, first + std::ptrdiff_t(bounds));
    }
    if (!partitioned) {
      return "range bounds must be " + std::string(partitions > 1 ? std::to_string(partitions) + " runs of " : "") +
             std::to_string(bounds) + " values rising from 0 to 1";
    }
  }
  return {};
}

} // namespace

std::int64_t rangeUnit(double position, std::int64_t length) {
  return std::clamp(std::int64_t(std::llround(position * double(length))), std::int64_t{0}, length);
}

std::uint8_t DrawToggles::bits() const {
  return std::uint8_t((wireframe ? 1 : 0) | (lodColours ? 2 : 0) | (tileBounds ? 4 : 0) | (rankColours ? 8 : 0) |
                      (roi ? 16 : 0));
}

DrawToggles DrawToggles::fromBits(std::uint8_t bits) {
  DrawToggles t;
  t.wireframe = (bits & 1) != 0;
  t.lodColours = (bits & 2) != 0;
  t.tileBounds = (bits & 4) != 0;
  t.rankColours = (bits & 8) != 0;
  t.roi = (bits & 16) != 0;
  return t;
}

std::vector<std::byte> FrameHeader::serialise() const {
  std::vector<std::byte> bytes;
  detail::ByteWriter w(bytes);
  w.put(kHeaderMagic);
  w.put(frame);
  w.put(std::uint8_t(stop ? 1 : 0));
  for (const glm::dvec3& v : {camera.position, camera.target, camera.up}) {
    w.put(v.x);
    w.put(v.y);
    w.put(v.z);
  }
  w.put(camera.fovY);
  w.put(std::int32_t(camera.width));
  w.put(std::int32_t(camera.height));
  w.put(camera.nearPlane);
  w.put(std::uint8_t(mode));
  w.put(groups);
  w.put(std::uint32_t(splits.size()));
  for (const std::int32_t s : splits) {
    w.put(s);
  }
  w.put(std::uint32_t(ranges.size()));
  for (const double r : ranges) {
    w.put(r);
  }
  w.put(std::uint8_t(compositor));
  w.put(std::uint8_t(codec));
  w.put(probes);
  w.put(toggles.bits());
  w.put(std::uint8_t(radices.size()));
  for (const std::int32_t k : radices) {
    w.put(k);
  }
  return bytes;
}

namespace {

// What is wrong with the header's radix-k factors, "" when nothing: they
// come with radix-k compositing alone, each at least 2, their product the
// ranks of one compositing.
std::string radicesProblem(const FrameHeader& h, int ranks) {
  const bool wanted = composites(h.mode) && h.compositor == CompositorId::radixK;
  if (h.radices.empty()) {
    return "";
  }
  if (!wanted) {
    return "radix-k factors on a frame that radix-k does not composite";
  }
  const int compositing = h.mode == Mode::Hybrid ? ranks / std::max(h.groups, 1) : ranks;
  std::int64_t product = 1;
  std::string list;
  for (const std::int32_t k : h.radices) {
    if (k < 2) {
      return "radix-k factor " + std::to_string(k) + " (expected factors >= 2)";
    }
    product *= k;
    list += (list.empty() ? "" : "x") + std::to_string(k);
    if (product > compositing) {
      break;
    }
  }
  if (product != compositing) {
    return "radix-k factors " + list + " do not multiply to the " + std::to_string(compositing) +
           " ranks of one compositing";
  }
  return "";
}

} // namespace

terrain::Result<FrameHeader> FrameHeader::parse(const std::vector<std::byte>& bytes, int ranks) {
  detail::ByteReader r(bytes);
  FrameHeader h;
  std::uint32_t magic = 0;
  std::uint8_t stop = 0, mode = 0;
  auto bad = [&](const std::string& what) {
    return terrain::fail("frame header from rank 0 (" + std::to_string(bytes.size()) + " bytes): " + what);
  };
  if (!r.get(magic) || magic != kHeaderMagic) {
    return bad("not a frame header");
  }
  bool ok = r.get(h.frame) && r.get(stop);
  for (glm::dvec3* v : {&h.camera.position, &h.camera.target, &h.camera.up}) {
    ok = ok && r.get(v->x) && r.get(v->y) && r.get(v->z);
  }
  std::int32_t width = 0, height = 0;
  ok = ok && r.get(h.camera.fovY) && r.get(width) && r.get(height) && r.get(h.camera.nearPlane) && r.get(mode) &&
       r.get(h.groups);
  if (!ok) {
    return bad("truncated");
  }
  h.stop = stop != 0;
  h.camera.width = width;
  h.camera.height = height;
  if (mode > std::uint8_t(Mode::Hybrid)) {
    return bad("unknown mode " + std::to_string(mode));
  }
  h.mode = Mode(mode);
  if (!finite(h.camera.position) || !finite(h.camera.target) || !finite(h.camera.up) || !std::isfinite(h.camera.fovY) ||
      h.camera.fovY <= 0 || h.camera.fovY >= M_PI || !std::isfinite(h.camera.nearPlane) || h.camera.nearPlane <= 0) {
    return bad("camera with a non-finite or out-of-range value");
  }
  if (width < 1 || height < 1 || width > 16384 || height > 16384) {
    return bad("viewport " + std::to_string(width) + "x" + std::to_string(height) + " outside 1..16384");
  }
  std::uint32_t n = 0;
  if (!r.get(n) || n > std::uint32_t(ranks) + 1) {
    return bad("strip count over the rank count");
  }
  h.splits.resize(n);
  for (auto& s : h.splits) {
    if (!r.get(s)) {
      return bad("truncated strips");
    }
  }
  if (!r.get(n) || n > 2 * std::uint32_t(ranks)) {
    return bad("range count over the rank count");
  }
  h.ranges.resize(n);
  for (auto& v : h.ranges) {
    if (!r.get(v)) {
      return bad("truncated ranges");
    }
  }
  std::uint8_t compositor = 0;
  if (!r.get(compositor)) {
    return bad("truncated compositor");
  }
  if (compositor >= compositorCount) {
    return bad("compositor " + std::to_string(compositor) + " (expected 0.." + std::to_string(compositorCount - 1) +
               ")");
  }
  h.compositor = CompositorId(compositor);
  std::uint8_t codec = 0;
  if (!r.get(codec) || !r.get(h.probes)) {
    return bad("truncated codec");
  }
  if (codec >= codecCount || h.probes >= (1U << codecCount)) {
    return bad("codec " + std::to_string(codec) + " or probes " + std::to_string(h.probes) + " (expected codecs 0.." +
               std::to_string(codecCount - 1) + ")");
  }
  h.codec = CodecId(codec);
  std::uint8_t toggles = 0;
  if (!r.get(toggles)) {
    return bad("truncated toggles");
  }
  if (toggles >= (1U << kToggleBits)) {
    return bad("toggles " + std::to_string(toggles) + " (expected bits 0.." + std::to_string(kToggleBits - 1) + ")");
  }
  h.toggles = DrawToggles::fromBits(toggles);
  std::uint8_t factors = 0;
  if (!r.get(factors) || factors > 32) {
    return bad("radix-k factor count missing or over 32");
  }
  h.radices.resize(factors);
  for (auto& k : h.radices) {
    if (!r.get(k)) {
      return bad("truncated radix-k factors");
    }
  }
  if (r.remaining() != 0) {
    return bad("trailing bytes");
  }
  if (h.stop) {
    return h;
  }
  if (const std::string wrong = decompositionProblem(h, ranks); !wrong.empty()) {
    return bad(wrong);
  }
  if (const std::string wrong = radicesProblem(h, ranks); !wrong.empty()) {
    return bad(wrong);
  }
  return h;
}

std::vector<terrain::RenderTile> stripTiles(const std::vector<terrain::RenderTile>& tiles, int x0, int x1, int height) {
  std::vector<terrain::RenderTile> out;
  for (const terrain::RenderTile& t : tiles) {
    if (t.rect.x0 < x1 && t.rect.x1 > x0 && t.rect.y0 < height && t.rect.y1 > 0) {
      out.push_back(t);
    }
  }
  return out;
}

std::vector<terrain::RenderTile> rangeOf(const std::vector<terrain::RenderTile>& tiles, double from, double to,
                                         int tileParts) {
  // Ranges are over the tiles by count (the balancer weighs them), `parts`
  // units a tile: a range that ends inside a tile leaves its rank that part
  // of the tile's triangles.
  std::vector<terrain::RenderTile> out;
  const int parts = std::clamp(tileParts, 1, loadbalance::kMaxTileParts);
  const auto length = std::int64_t(tiles.size()) * parts;
  loadbalance::forEachPartIn(rangeUnit(from, length), rangeUnit(to, length), parts,
                             [&](std::size_t i, const terrain::RenderTile::Part& part) {
                               out.push_back(tiles[i]);
                               out.back().part = part;
                             });
  return out;
}

std::vector<terrain::RenderTile> groupTiles(const terrain::RenderingSet& set, const FrameHeader& h, int group) {
  if (h.groups == 1) {
    return set.tiles; // one group: sort-last's ranges over the whole set
  }
  const auto g = std::size_t(group);
  return stripTiles(set.tiles, h.splits[g], h.splits[g + 1], h.camera.height);
}

terrain::ScreenRect windowOf(const FrameHeader& h, int rank, int ranks) {
  if (h.mode != Mode::SortFirst && h.mode != Mode::Hybrid) {
    return terrain::ScreenRect{0, 0, h.camera.width, h.camera.height};
  }
  const auto strip = std::size_t(h.mode == Mode::Hybrid ? HybridLayout{ranks, h.groups}.group(rank) : rank);
  return terrain::ScreenRect{h.splits[strip], 0, h.splits[strip + 1], h.camera.height};
}

std::vector<terrain::RenderTile> shareOf(const terrain::RenderingSet& set, const FrameHeader& h, int rank,
                                         int tileParts) {
  const int height = h.camera.height;
  const auto r = std::size_t(rank);
  switch (h.mode) {
  case Mode::SortFirst: return stripTiles(set.tiles, h.splits[r], h.splits[r + 1], height);
  case Mode::SortLast: return rangeOf(set.tiles, h.ranges[r], h.ranges[r + 1], tileParts);
  case Mode::Hybrid: {
    const auto size = h.ranges.size() / std::size_t(h.groups) - 1; // ranks per group
    const std::size_t g = r / size;
    const std::size_t first = g * (size + 1) + r % size; // this rank's bound in its group's run
    return rangeOf(groupTiles(set, h, int(g)), h.ranges[first], h.ranges[first + 1], tileParts);
  }
  case Mode::Single:
  case Mode::Auto: break; // not a frame's mode (parse refuses it)
  }
  return set.tiles;
}

} // namespace parallel
