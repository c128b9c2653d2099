#include <parallel/render/RankFrame.h>

#include <parallel/Decomposition.h>
#include <parallel/PixelRegion.h>
#include <parallel/RankGroup.h>

#include <loadbalance/FillShares.h>

#include "../Clock.h"
#include "../Compositing.h"

#include <algorithm>
#include <cmath>

namespace parallel {

namespace {

using detail::processCpuMs;
using detail::wallMs;

// A stage's CPU and wall time, recorded into the trace when it ends;
// `scale` emulates a rank that slow (RunConfig::slowdown).
class StageTimer {
public:
  StageTimer(Trace& trace, const char* name, double scale = 1)
      : trace_(trace), name_(name), scale_(scale), cpu_(processCpuMs()), wall_(wallMs()) {}
  // Ends the stage; returns its wall time (scaled).
  double end() {
    trace_.compute(name_, (processCpuMs() - cpu_) * scale_);
    return (wallMs() - wall_) * scale_;
  }

private:
  Trace& trace_;
  const char* name_;
  double scale_, cpu_, wall_;
};

} // namespace

std::vector<std::unique_ptr<Compositor>> compositorCandidates(const CompositorOptions& options) {
  std::vector<std::unique_ptr<Compositor>> out;
  out.reserve(compositorCount);
  for (int id = 0; id < compositorCount; ++id) {
    out.push_back(makeCompositor(CompositorId(id), options));
  }
  return out;
}

CompositorOptions compositorOptions(const FrameOptions& config, int ranks) {
  CompositorOptions co;
  co.link = config.link;
  // Hybrid: a group composites its strip, about 1/G of the frame's columns.
  co.model.width = config.mode == Mode::Hybrid ? std::max(1, config.width / std::max(config.groups, 1)) : config.width;
  co.model.height = config.height;
  co.model.depth = composites(config.mode);
  co.model.coverage = composites(config.mode) ? 1.0 : 1.0 / ranks;
  co.rootDepth = false; // rank 0 only writes colour: the last step sends no depth (as the thesis does)
  return co;
}

struct RankFrame::Work {
  Trace trace;
  RankStats stats;
  terrain::ScreenRect window;
  PartialImage partial;
  std::vector<terrain::RenderTile> mine;
  double frameStart = 0;
  double waited = 0;
  double sharePixels = 0; // of the share's footprints within the window: what the balancers' fill costs
  std::int64_t fragments = -1;
  std::vector<FillRecord> filled;
};

RankFrame::RankFrame(Communicator& comm, RankRenderer& renderer, const FrameOptions& options,
                     std::array<std::uint8_t, 4> background)
    : comm_(comm), renderer_(renderer), options_(options),
      compositors_(compositorCandidates(compositorOptions(options, comm.size()))), background_(background),
      reportHeld_(loadbalance::makeBalancer(options.balancer)->needsResidency()) {
  if (std::size_t(comm.rank()) < options.slowdown.size()) {
    slowdown_ = options.slowdown[std::size_t(comm.rank())];
  }
}

terrain::Result<RankOutcome> RankFrame::run(const FrameHeader& h, Preselection* pre, double startedMs) {
  Work w;
  w.frameStart = startedMs;
  const int rank = comm_.rank();
  w.stats.frame.frame = h.frame;
  w.stats.frame.rank = rank;
  const terrain::Camera& camera = h.camera;
  w.window = windowOf(h, rank, comm_.size()); // sort-first: this rank's strip; hybrid: its group's
  w.partial.width = camera.width;
  w.partial.height = camera.height;
  if (options_.benchmark == Benchmark::transmitOnly) {
    // Only the transfer: a region of the size this rank would send, no GL.
    PixelRegion region;
    region.rect = w.window;
    region.rgba.assign(std::size_t(w.window.area()) * 4, 0);
    if (composites(h.mode)) {
      region.depth.assign(std::size_t(w.window.area()), 0.0f);
    }
    w.partial.regions.push_back(std::move(region));
  } else {
    if (auto shared = share(h, pre, w); !shared) {
      return terrain::fail(shared.error()); // the caller ends every rank's run
    }
    if (auto uploaded = upload(w); !uploaded) {
      return terrain::fail(uploaded.error()); // the caller ends every rank's run
    }
    draw(h, w);
    readBack(h, w);
  }
  auto image = composite(h, w);
  if (!image) {
    return terrain::fail(image.error());
  }
  RankOutcome out;
  out.report = report(h, w);
  out.image = std::move(*image);
  return out;
}

terrain::Result<void> RankFrame::share(const FrameHeader& h, Preselection* pre, Work& w) {
  const bool noRender = options_.benchmark == Benchmark::noRender;
  const bool preselected = pre != nullptr && pre->frame == h.frame;
  if (preselected) {
    set_ = std::move(pre->set);
  }
  auto take = [&] {
    w.mine = noRender ? std::vector<terrain::RenderTile>{} : shareOf(set_, h, comm_.rank(), options_.tileParts);
  };
  if (options_.complete) {
    // Reference renders: the share settled first, then every rank starts
    // the timed frame together.
    const double t = wallMs();
    set_ = renderer_.select(h.camera);
    take();
    // --complete promises every wanted tile: a share without them is no reference.
    if (const std::string lacking = renderer_.settle(w.mine); !lacking.empty()) {
      return terrain::fail("frame " + std::to_string(h.frame) + " (--complete): " + lacking);
    }
    comm_.barrier();
    w.waited = wallMs() - t;
  }
  const double timedStart = wallMs();
  StageTimer select(w.trace, "select");
  // Selection from the camera and options alone: the same set on every
  // rank (rank 0's coordinator has selected it already).
  if (!preselected) {
    set_ = renderer_.select(h.camera);
  }
  take();
  w.stats.frame.selectMs = select.end();
  if (preselected) {
    w.trace.compute("select", pre->selectMs);
    w.trace.compute("balance", pre->balanceMs);
    w.stats.frame.selectMs += pre->selectMs;
    w.stats.balance.balanceMs = pre->balanceMs;
    w.stats.balance.fillWeight = pre->fillWeight;
    pre->frame = -1;
  }
  if (options_.waitForTiles && !noRender) {
    // Out of core as a frame that waits for its data: the wait is this
    // rank's time (a node blocked on its disk), in wall time.
    const double t = wallMs();
    (void)renderer_.settle(w.mine); // what did not arrive is drawn from coarser tiles, as out of core does
    w.waited = wallMs() - t;
    w.trace.compute("fetch", w.waited);
  }
  w.frameStart = timedStart;
  return {};
}

terrain::Result<void> RankFrame::upload(Work& w) {
  StageTimer upload(w.trace, "upload", slowdown_);
  const terrain::gl::PrepareStats p = renderer_.prepare(w.mine);
  terrain::FrameStats& s = w.stats.frame;
  s.uploadMs = upload.end();
  if (const std::string fatal = renderer_.fatalError(); !fatal.empty()) {
    return terrain::fail(fatal);
  }
  s.fetchWaitMs = w.waited;
  s.uploads = p.uploads;
  s.rebuilds = p.rebuilds;
  s.fetchPending = p.fetchPending;
  return {};
}

void RankFrame::draw(const FrameHeader& h, Work& w) {
  terrain::FrameStats& s = w.stats.frame;
  StageTimer clear(w.trace, "clear", slowdown_);
  renderer_.clear(w.window);
  s.clearMs = clear.end();
  StageTimer draw(w.trace, "draw", slowdown_);
  DrawRequest request;
  request.wireframe = h.toggles.wireframe;
  request.lodColours = h.toggles.lodColours;
  request.tileBounds = h.toggles.tileBounds;
  request.tint = h.toggles.rankColours ? comm_.rank() : -1;
  request.measureFill = options_.fill == loadbalance::FillMeasure::fragments;
  const terrain::gl::DrawStats d = renderer_.draw(h.camera, w.mine, w.window, request);
  s.drawMs = draw.end();
  for (const terrain::RenderTile& t : w.mine) {
    w.sharePixels += terrain::footprintWithin(t, w.window) * t.part.share();
  }
  w.fragments = d.fragments;
  for (const auto& [index, passed] : d.tileFragments) {
    const terrain::RenderTile& t = w.mine[index];
    if (!t.part.whole()) {
      continue; // a part's fragments are not the tile's
    }
    const auto pixels = static_cast<long long>(std::ceil(terrain::footprintWithin(t, w.window)));
    // Only what rank 0 accepts: a record it would refuse would fail the run.
    if (loadbalance::FillShares::plausible(passed, double(pixels)) && w.filled.size() < RankReport::kMaxTiles) {
      w.filled.push_back({t.key.code(), passed, std::uint32_t(std::min<long long>(pixels, 0xffffffffLL))});
    }
  }
  s.triangles = d.triangles;
  s.tiles = d.tiles;
  s.substitutions = d.substitutions;
  s.missing = d.missing;
  s.tilesPerLevel.assign(std::size_t(renderer_.table().grid().levels), 0);
  for (const terrain::RenderTile& t : w.mine) {
    s.tilesPerLevel[std::size_t(t.key.level)] += 1;
  }
  s.maxScreenError = set_.maxScreenError;
  s.setTriangles = set_.triangles;
  std::uint64_t hash = 1469598103934665603ull; // FNV-1a over the set's tile keys, in order
  for (const terrain::RenderTile& t : set_.tiles) {
    hash = (hash ^ t.key.code()) * 1099511628211ull;
  }
  s.setHash = hash;
}

void RankFrame::readBack(const FrameHeader& h, Work& w) {
  // Region of interest: the GPU's block mask, split into a few rectangles
  // around what was drawn; the whole window when detection is backing off
  // or its rectangles would cover most of the window anyway.
  CompositeStats& c = w.stats.composite;
  std::vector<terrain::ScreenRect> rects{w.window};
  if (h.toggles.roi && !w.window.empty()) {
    RoiBackoff& backoff = roiTracker_.backoffFor(w.window);
    if (backoff.detect()) {
      StageTimer roi(w.trace, "roi", slowdown_);
      RegionsOfInterest found = regionsOfInterest(renderer_.occupancy(w.window, roiBlock), w.window, h.camera.width,
                                                  h.camera.height, roiOptions_);
      const bool failed = double(found.pixels) >= roiOptions_.failShare * double(w.window.area());
      backoff.report(failed);
      if (!failed) {
        rects = std::move(found.rects);
      }
      c.roiRegions = int(rects.size());
      c.roiMs = roi.end();
    }
  }
  StageTimer readback(w.trace, "readback", slowdown_);
  for (const terrain::ScreenRect& r : rects) {
    terrain::Image im = renderer_.readBack(r, composites(h.mode));
    PixelRegion region;
    region.rect = r;
    region.rgba = std::move(im.rgba);
    region.depth = std::move(im.depth);
    c.roiPixels += r.area();
    w.partial.regions.push_back(std::move(region));
  }
  w.stats.frame.readbackMs = readback.end();
}

Compositor& RankFrame::compositorOf(const FrameHeader& h) {
  if (h.compositor != CompositorId::radixK || h.radices.empty()) {
    return *compositors_[std::size_t(h.compositor)];
  }
  auto& made = radixK_[h.radices];
  if (!made) {
    made = makeRadixKCompositor(compositorOptions(options_, comm_.size()),
                                std::vector<int>(h.radices.begin(), h.radices.end()));
  }
  return *made;
}

terrain::Result<terrain::Image> RankFrame::composite(const FrameHeader& h, Work& w) {
  Compositor& compositor = compositorOf(h);
  CompositeStats& c = w.stats.composite;
  c.compositor = std::string(compositor.name());
  if (!h.radices.empty()) { // radix-k with the header's factors, e.g. "radix-k 3x2"
    c.compositor += " " + describeRadices(std::vector<int>(h.radices.begin(), h.radices.end()));
  }
  c.codec = std::string(codecFor(h.codec).name());
  Trace& trace = w.trace;
  auto image = h.mode == Mode::Hybrid
                   ? compositeHybrid(h, compositor, w)
                   : compositor.composite(comm_, w.partial, RegionEncoding{h.codec, background_}, 0, trace);
  if (!image) {
    return terrain::fail("rank " + std::to_string(comm_.rank()) + ": compositing: " + image.error());
  }
  c.compressMs = trace.stageMs(stage::compress);
  c.transmitMs = trace.stageMs(stage::transmit);
  c.waitMs = trace.stageMs(stage::wait);
  c.decompressMs = trace.stageMs(stage::decompress);
  c.compositeMs = trace.stageMs(stage::composite);
  c.assembleMs = trace.stageMs(stage::assemble);
  c.tracedMs = trace.stageTotals();
  c.bytesSent = std::uint64_t(trace.bytesSent());
  c.bytesReceived = std::uint64_t(trace.bytesReceived());
  c.codecRatio = trace.messageBytesCoded > 0 ? double(trace.messageBytesRaw) / double(trace.messageBytesCoded) : 0.0;
  renderer_.cacheCountsInto(w.stats.frame);
  const std::int64_t loads = renderer_.holdings().loads;
  tilesLoaded_ = loads - loadsBefore_;
  loadsBefore_ = loads;
  w.stats.frame.frameMs = wallMs() - w.frameStart;
  return image;
}

namespace {

// The part of `partial` inside `window`, in the window's own coordinates (a viewport window-sized).
PartialImage inWindow(const PartialImage& partial, terrain::ScreenRect window) {
  PartialImage out{window.x1 - window.x0, window.y1 - window.y0, {}};
  for (const PixelRegion& r : partial.regions) {
    PixelRegion part = detail::clip(r, window);
    if (part.rect.empty()) {
      continue;
    }
    part.rect = {part.rect.x0 - window.x0, part.rect.y0 - window.y0, part.rect.x1 - window.x0,
                 part.rect.y1 - window.y0};
    out.regions.push_back(std::move(part));
  }
  return out;
}

} // namespace

terrain::Result<terrain::Image> RankFrame::compositeHybrid(const FrameHeader& h, Compositor& compositor, Work& w) {
  // Within the group: depth compositing of the strip, in the strip's own
  // coordinates, to the group's leader; then the leaders' strips, colour
  // only, assembled at rank 0 as sort-first's are. Both on groups of this
  // communicator, their traces naming its ranks.
  const HybridLayout layout{comm_.size(), h.groups};
  const int group = layout.group(comm_.rank());
  const RegionEncoding encoding{h.codec, background_};
  terrain::Image strip;
  if (!w.window.empty()) { // every member has the same strip: all of them skip an empty one
    RankGroup ranks(comm_, layout.members(group));
    const std::size_t before = w.trace.events.size();
    auto composited = compositor.composite(ranks, inWindow(w.partial, w.window), encoding, 0, w.trace);
    ranks.globalPeers(w.trace, before);
    if (!composited) {
      return terrain::fail("in group " + std::to_string(group) + ": " + composited.error());
    }
    strip = std::move(*composited);
  }
  if (layout.indexInGroup(comm_.rank()) != 0 || layout.groups == 1) {
    return strip; // a member's part ends at its leader; with one group the leader is rank 0
  }
  PartialImage piece{h.camera.width, h.camera.height, {}};
  if (!w.window.empty()) {
    PixelRegion region;
    region.rect = w.window;
    region.rgba = std::move(strip.rgba);
    piece.regions.push_back(std::move(region));
  }
  RankGroup leaders(comm_, layout.leaders());
  const std::size_t before = w.trace.events.size();
  auto assembled = compositors_[std::size_t(CompositorId::serial)]->composite(leaders, piece, encoding, 0, w.trace);
  leaders.globalPeers(w.trace, before);
  if (!assembled) {
    return terrain::fail("assembling the groups' strips: " + assembled.error());
  }
  return assembled;
}

RankReport RankFrame::report(const FrameHeader& h, Work& w) {
  RankReport out;
  w.trace.rank = comm_.rank();
  w.trace.frame = h.frame;
  loadbalance::RankReport& b = out.balance;
  for (const char* s : kRenderStages) {
    b.renderMs += w.trace.stageMs(s);
  }
  b.fetchMs = w.trace.stageMs("fetch");
  // Upload to read-back: llvmpipe queues draws and rasterises when its scene
  // fills or the pixels are read (ROI detection or read-back), so the draw
  // stage alone holds a varying part of the drawing.
  for (const char* s : {"upload", "clear", "draw", "roi", "readback"}) {
    b.drawMs += w.trace.stageMs(s);
  }
  b.triangles = double(w.stats.frame.triangles);
  b.bytesLoaded = double(w.stats.frame.bytesRead);
  b.tilesLoaded = double(tilesLoaded_);
  b.slowdown = slowdown_;
  const Holdings held = renderer_.holdings();
  if (held.residentTiles > 0) {
    b.capacityTiles = double(options_.ramBudget) / (double(held.residentBytes) / double(held.residentTiles));
  }
  if (reportHeld_) {
    b.resident = renderer_.heldTiles();
  }
  // The fill the balancers price: what was shaded, where it is measured.
  b.pixels = w.fragments >= 0 ? double(w.fragments) : w.sharePixels;
  w.stats.frame.sharePixels = static_cast<std::int64_t>(w.sharePixels);
  w.stats.frame.fragments = w.fragments;
  w.stats.balance.balancer = std::string(loadbalance::balancerName(options_.balancer));
  w.stats.balance.renderMs = b.renderMs;
  w.stats.balance.slowdown = slowdown_;
  for (int c = 0; c < codecCount; ++c) {
    if ((h.probes & (1U << c)) != 0) {
      out.probes.push_back({CodecId(c), probeCodec(CodecId(c), w.partial)});
    }
  }
  // The frame's messages as this rank sent them (auto codec: their ratio).
  out.sent.rawBytes = double(w.trace.messageBytesRaw);
  out.sent.codedBytes = double(w.trace.messageBytesCoded);
  // The mesh counts of the tiles this rank uploaded first in this frame
  // (rank 0's own are in its table already), for rank 0's costs.
  out.meshCounts = renderer_.meshCounts().takeNew(RankReport::kMaxTiles);
  out.fills = std::move(w.filled);
  out.stats = std::move(w.stats);
  out.trace = std::move(w.trace);
  return out;
}

CodingSample RankFrame::probeCodec(CodecId codec, const PartialImage& partial) const {
  CodingSample report;
  if (partial.width <= 0) {
    return report;
  }
  // A quarter of each region's rows, in four bands of a sixteenth centred at
  // 1/8, 3/8, 5/8 and 7/8 of its height: rows keep their runs and their
  // neighbours above, the bands see the region's top and bottom as well as
  // its middle (one middle band coded 2-10x better than the messages on
  // sort-first strips), and the probe costs the next frame little (caches,
  // allocations). A region under 16 rows is probed whole.
  PartialImage sample{partial.width, partial.height, {}};
  for (const PixelRegion& r : partial.regions) {
    const int h = r.rect.y1 - r.rect.y0;
    const int bands = h < 16 ? 1 : 4;
    const int rows = h < 16 ? h : h / 16;
    for (int b = 0; b < bands; ++b) {
      const int y0 = h < 16 ? r.rect.y0 : r.rect.y0 + h * (2 * b + 1) / 8 - rows / 2;
      PixelRegion band = detail::clip(r, {r.rect.x0, y0, r.rect.x1, y0 + rows});
      report.rawBytes += double(rawBytes(band));
      sample.regions.push_back(std::move(band));
    }
  }
  const double start = detail::threadCpuMs();
  const std::vector<std::byte> coded = toBytes(sample, RegionEncoding{codec, background_});
  const double encoded = detail::threadCpuMs();
  const auto decoded = parsePartialImage(coded);
  report.encodeMs = encoded - start;
  report.decodeMs = detail::threadCpuMs() - encoded;
  report.codedBytes = double(coded.size());
  if (!decoded) {
    report.rawBytes = 0; // not reached (a codec decodes what it coded): no sample
  }
  return report;
}

} // namespace parallel
