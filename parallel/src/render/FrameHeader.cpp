#include <parallel/render/FrameHeader.h>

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
  return bytes;
}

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
  ok = ok && r.get(h.camera.fovY) && r.get(width) && r.get(height) && r.get(h.camera.nearPlane) && r.get(mode);
  if (!ok) {
    return bad("truncated");
  }
  h.stop = stop != 0;
  h.camera.width = width;
  h.camera.height = height;
  if (mode > std::uint8_t(Mode::SortLast)) {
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
  if (!r.get(n) || n > std::uint32_t(ranks) + 1) {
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
  if (r.remaining() != 0) {
    return bad("trailing bytes");
  }
  if (h.stop) {
    return h;
  }
  if (h.mode == Mode::SortFirst) {
    if (h.splits.size() != std::size_t(ranks) + 1 || h.splits.front() != 0 || h.splits.back() != width ||
        !std::is_sorted(h.splits.begin(), h.splits.end())) {
      return bad("strip bounds must be " + std::to_string(ranks + 1) + " columns rising from 0 to " +
                 std::to_string(width));
    }
  } else if (h.mode == Mode::SortLast) {
    const bool finiteRanges = std::all_of(h.ranges.begin(), h.ranges.end(), [](double v) { return std::isfinite(v); });
    if (h.ranges.size() != std::size_t(ranks) + 1 || !finiteRanges || h.ranges.front() != 0.0 ||
        h.ranges.back() != 1.0 || !std::is_sorted(h.ranges.begin(), h.ranges.end())) {
      return bad("range bounds must be " + std::to_string(ranks + 1) + " values rising from 0 to 1");
    }
  }
  return h;
}

std::vector<terrain::RenderTile> shareOf(const terrain::RenderingSet& set, const FrameHeader& h, int rank,
                                         int tileParts) {
  std::vector<terrain::RenderTile> mine;
  if (h.mode == Mode::SortFirst) {
    const terrain::ScreenRect strip{h.splits[std::size_t(rank)], 0, h.splits[std::size_t(rank) + 1], h.camera.height};
    for (const terrain::RenderTile& t : set.tiles) {
      if (t.rect.x0 < strip.x1 && t.rect.x1 > strip.x0 && t.rect.y0 < strip.y1 && t.rect.y1 > strip.y0) {
        mine.push_back(t);
      }
    }
  } else if (h.mode == Mode::SortLast) {
    // Ranges are over the set's tiles by count (the balancer weighs them),
    // `parts` units a tile: a range that ends inside a tile leaves its rank
    // that part of the tile's triangles.
    const int parts = std::clamp(tileParts, 1, loadbalance::kMaxTileParts);
    const auto length = std::int64_t(set.tiles.size()) * parts;
    const std::int64_t from = rangeUnit(h.ranges[std::size_t(rank)], length),
                       to = rangeUnit(h.ranges[std::size_t(rank) + 1], length);
    loadbalance::forEachPartIn(from, to, parts, [&](std::size_t i, const terrain::RenderTile::Part& part) {
      mine.push_back(set.tiles[i]);
      mine.back().part = part;
    });
  } else {
    mine = set.tiles;
  }
  return mine;
}

} // namespace parallel
