#include <parallel/render/RankReport.h>

#include <loadbalance/FillShares.h>

#include "../Bytes.h"

#include <algorithm>
#include <cmath>
#include <string>

namespace parallel {

namespace {

using detail::ByteReader;
using detail::ByteWriter;

constexpr std::size_t kMaxName = 64;     // a compositor's, codec's or balancer's name; a stage's
constexpr std::uint32_t kMaxList = 4096; // levels, bounds, traced stages

// The fixed-size fields of RankStats, in wire order: one list, so that the
// writer and the reader cannot disagree.
template <typename S, typename F> void scalars(S& s, F&& f) {
  auto& t = s.frame;
  f(t.frame), f(t.rank), f(t.selectMs), f(t.fetchWaitMs), f(t.uploadMs), f(t.clearMs), f(t.drawMs), f(t.readbackMs),
      f(t.frameMs), f(t.triangles), f(t.setTriangles), f(t.sharePixels), f(t.fragments), f(t.tiles), f(t.substitutions),
      f(t.missing), f(t.bytesRead), f(t.maxScreenError), f(t.setHash), f(t.uploads), f(t.rebuilds), f(t.fetchPending),
      f(t.gpuBytes), f(t.ramBytes);
  auto& c = s.composite;
  f(c.codecRatio), f(c.roiMs), f(c.roiRegions), f(c.roiPixels), f(c.compressMs), f(c.transmitMs), f(c.waitMs),
      f(c.decompressMs), f(c.compositeMs), f(c.assembleMs), f(c.virtualFrameMs), f(c.bytesSent), f(c.bytesReceived);
  auto& b = s.balance;
  f(b.renderMs), f(b.slowdown), f(b.imbalance), f(b.balanceMs), f(b.fillWeight);
}

template <typename T> void putList(ByteWriter& w, const std::vector<T>& v) {
  w.put(std::uint32_t(v.size()));
  for (const T& x : v) {
    w.put(x);
  }
}

template <typename T> bool getList(ByteReader& r, std::vector<T>& v, std::uint32_t most) {
  std::uint32_t n = 0;
  if (!r.get(n) || n > most || r.remaining() < std::size_t(n) * sizeof(T)) {
    return false;
  }
  v.resize(n);
  for (T& x : v) {
    (void)r.get(x); // room checked above
  }
  return true;
}

void putStats(ByteWriter& w, const RankStats& s) {
  scalars(s, [&](const auto& v) { w.put(v); });
  putList(w, s.frame.tilesPerLevel);
  putList(w, s.frame.hits);
  putList(w, s.frame.misses);
  putList(w, s.balance.bounds);
  for (const std::string* name : {&s.composite.compositor, &s.composite.codec, &s.balance.balancer}) {
    w.putString(*name);
  }
  w.put(std::uint32_t(s.composite.tracedMs.size()));
  for (const auto& [stage, ms] : s.composite.tracedMs) {
    w.putString(stage);
    w.put(ms);
  }
}

bool getStats(ByteReader& r, RankStats& s) {
  bool ok = true;
  scalars(s, [&](auto& v) { ok = ok && r.get(v); });
  ok = ok && getList(r, s.frame.tilesPerLevel, kMaxList) && getList(r, s.frame.hits, kMaxList) &&
       getList(r, s.frame.misses, kMaxList) && getList(r, s.balance.bounds, kMaxList);
  for (std::string* name : {&s.composite.compositor, &s.composite.codec, &s.balance.balancer}) {
    ok = ok && r.getString(*name, kMaxName);
  }
  std::uint32_t stages = 0;
  if (!ok || !r.get(stages) || stages > kMaxList) {
    return false;
  }
  s.composite.tracedMs.resize(stages);
  for (auto& [stage, ms] : s.composite.tracedMs) {
    if (!r.getString(stage, kMaxName) || !r.get(ms)) {
      return false;
    }
  }
  return true;
}

// The balancing report's figures, in wire order.
template <typename B, typename F> void balanceFigures(B& b, F&& f) {
  f(b.renderMs), f(b.drawMs), f(b.fetchMs), f(b.triangles), f(b.pixels), f(b.bytesLoaded), f(b.tilesLoaded),
      f(b.capacityTiles), f(b.slowdown);
}

} // namespace

std::vector<std::byte> RankReport::serialise() const {
  std::vector<std::byte> bytes;
  ByteWriter w(bytes);
  detail::WireHeader::put(w, kMagic, kVersion);
  putStats(w, stats);
  w.put(sent.rawBytes);
  w.put(sent.codedBytes);
  w.put(std::uint8_t(probes.size()));
  for (const CodecProbe& p : probes) {
    w.put(std::uint8_t(p.codec));
    w.put(p.sample.rawBytes);
    w.put(p.sample.codedBytes);
    w.put(p.sample.encodeMs);
    w.put(p.sample.decodeMs);
  }
  balanceFigures(balance, [&](double v) { w.put(v); });
  const std::size_t held = std::min<std::size_t>(balance.resident.size(), kMaxTiles);
  w.put(std::uint32_t(held));
  w.append(balance.resident.data(), held * sizeof(std::uint64_t));
  const std::size_t counted = std::min<std::size_t>(meshCounts.size(), kMaxTiles);
  w.put(std::uint32_t(counted));
  for (std::size_t i = 0; i < counted; ++i) {
    w.put(meshCounts[i].key.code());
    for (const std::uint32_t t : meshCounts[i].triangles) {
      w.put(t);
    }
  }
  const std::size_t filled = std::min<std::size_t>(fills.size(), kMaxTiles);
  w.put(std::uint32_t(filled));
  for (std::size_t i = 0; i < filled; ++i) {
    w.put(fills[i].code);
    w.put(fills[i].fragments);
    w.put(fills[i].pixels);
  }
  const std::vector<std::byte> traced = toBytes(trace);
  w.append(traced.data(), traced.size());
  return bytes;
}

terrain::Result<RankReport> RankReport::parse(std::span<const std::byte> bytes, const Expected& expected) {
  const std::string rank = std::to_string(expected.rank);
  const std::string overTiles = std::to_string(kMaxTiles);
  ByteReader r(bytes);
  RankReport out;
  detail::WireHeader header;
  if (!header.get(r) || header.magic != kMagic) {
    return terrain::fail("report of rank " + rank + " (" + std::to_string(bytes.size()) + " bytes): not a rank report");
  }
  if (!header.is(kMagic, kVersion)) {
    return terrain::fail("report of rank " + rank + ": version " + std::to_string(header.version) + " (expected " +
                         std::to_string(kVersion) + ": every rank must run the same build)");
  }
  std::uint8_t count = 0;
  if (!getStats(r, out.stats) || !r.get(out.sent.rawBytes) || !r.get(out.sent.codedBytes) || !r.get(count)) {
    return terrain::fail("statistics of rank " + rank + ": truncated, or a list or name over its bound");
  }
  // Every message counts its headers both uncoded and coded: no bytes of one, none of the other.
  if (!out.sent.valid() || (out.sent.rawBytes == 0) != (out.sent.codedBytes == 0)) {
    return terrain::fail("statistics of rank " + rank +
                         ": its messages' sizes are negative, non-finite or out of bounds, or coded into "
                         "nothing, or from nothing");
  }
  std::uint16_t probed = 0;
  for (std::uint8_t i = 0; i < count; ++i) {
    std::uint8_t codec = 0;
    CodingSample& p = out.probes.emplace_back().sample;
    if (!r.get(codec) || !r.get(p.rawBytes) || !r.get(p.codedBytes) || !r.get(p.encodeMs) || !r.get(p.decodeMs)) {
      return terrain::fail("statistics of rank " + rank + ": truncated in codec probe " + std::to_string(i));
    }
    if (!p.valid() || codec >= codecCount || (expected.probes & (1U << codec)) == 0 || (probed & (1U << codec)) != 0) {
      return terrain::fail("statistics of rank " + rank + ": a probe of codec " + std::to_string(codec) +
                           " that the frame did not ask for, or twice, or with negative, non-finite or "
                           "out-of-bounds figures");
    }
    probed = std::uint16_t(probed | (1U << codec));
    out.probes.back().codec = CodecId(codec);
  }
  loadbalance::RankReport& b = out.balance;
  bool valid = true;
  balanceFigures(b, [&](double& v) { valid = valid && r.get(v) && std::isfinite(v) && v >= 0; });
  if (!valid || !getList(r, b.resident, kMaxTiles)) {
    return terrain::fail("balancing report of rank " + rank +
                         ": truncated, or with negative or non-finite figures, or over " + overTiles + " tiles");
  }
  if (!std::is_sorted(b.resident.begin(), b.resident.end())) {
    return terrain::fail("balancing report of rank " + rank + ": resident tiles out of order");
  }
  std::uint32_t records = 0;
  constexpr std::size_t kCountBytes = 8 + 4 * terrain::rtin::kBands;
  if (!r.get(records) || records > kMaxTiles || r.remaining() < std::size_t(records) * kCountBytes) {
    return terrain::fail("mesh counts of rank " + rank + ": truncated, or over " + overTiles + " tiles");
  }
  const terrain::TileTable& table = *expected.table;
  out.meshCounts.resize(records);
  for (std::uint32_t i = 0; i < records; ++i) {
    std::uint64_t code = 0;
    terrain::MeshCounts::Record& c = out.meshCounts[i];
    (void)r.get(code); // room checked above
    for (std::uint32_t& t : c.triangles) {
      (void)r.get(t);
    }
    c.key = terrain::TileKey::fromCode(code);
    if (c.key.code() != code || !table.contains(c.key) ||
        !expected.counts->plausible(c.key, table.at(c.key).triangles, c.triangles)) {
      return terrain::fail("mesh counts of rank " + rank + ": tile " + std::to_string(i) +
                           " is not a tile of the store, or its counts rise with the tolerance, pass its full "
                           "grid's, or simplify an edge tile");
    }
    c.full = table.at(c.key).triangles;
  }
  std::uint32_t fillRecords = 0;
  if (!r.get(fillRecords) || fillRecords > kMaxTiles || r.remaining() < std::size_t(fillRecords) * 16) {
    return terrain::fail("fill report of rank " + rank + ": truncated, or over " + overTiles + " tiles");
  }
  out.fills.resize(fillRecords);
  for (std::uint32_t i = 0; i < fillRecords; ++i) {
    FillRecord& f = out.fills[i];
    (void)r.get(f.code); // room checked above
    (void)r.get(f.fragments);
    (void)r.get(f.pixels);
    const terrain::TileKey key = terrain::TileKey::fromCode(f.code);
    if (key.code() != f.code || !table.contains(key) || double(f.pixels) > expected.viewportPixels ||
        !loadbalance::FillShares::plausible(f.fragments, f.pixels)) {
      return terrain::fail("fill report of rank " + rank + ": tile " + std::to_string(i) +
                           " is not a tile of the store, or its pixels are none or beyond the viewport, or it "
                           "passed more fragments than a drawing can");
    }
  }
  auto t = parseTrace(r.rest());
  if (!t) {
    return terrain::fail("trace of rank " + rank + ": " + t.error());
  }
  out.trace = std::move(*t);
  return out;
}

} // namespace parallel
