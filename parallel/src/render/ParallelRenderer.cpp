#include <parallel/Decomposition.h>
#include <parallel/PixelRegion.h>
#include <parallel/render/ParallelRenderer.h>

#include <loadbalance/RenderingSet.h>

#include "../Bytes.h"
#include "../Clock.h"
#include "../Compositing.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <unordered_map>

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

// The stages a rank's share drives, before compositing: its render time.
constexpr const char* kRenderStages[] = {"select", "fetch", "upload", "clear", "draw", "roi", "readback"};
constexpr std::uint32_t kMaxReportedTiles = 1u << 24;

constexpr std::uint32_t kHeaderMagic = 0x50544648; // "PTFH"
constexpr std::size_t kMaxStatsLine = 1u << 20;    // one rank's statistics line, JSON
constexpr std::uint8_t kCompositors = 3;           // serial, direct-send, binary-swap

bool finite(const glm::dvec3& v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); }

constexpr std::uint8_t kToggleBits = 5;

// A sort-last range bound (a position in [0, 1]) in units of an axis `length` long.
std::int64_t rangeUnit(double position, std::int64_t length) {
  return std::clamp(std::int64_t(std::llround(position * double(length))), std::int64_t{0}, length);
}

} // namespace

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
  w.put(compositor);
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
  if (!r.get(h.compositor)) {
    return bad("truncated compositor");
  }
  if (h.compositor >= kCompositors) {
    return bad("compositor " + std::to_string(h.compositor) + " (expected 0.." + std::to_string(kCompositors - 1) +
               ")");
  }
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

ParallelRenderer::ParallelRenderer(Communicator& comm, terrain::gl::TerrainRenderer& renderer,
                                   terrain::TileCache& cache, const RunConfig& config,
                                   const terrain::gl::RenderOptions& options)
    : comm_(comm), renderer_(renderer), cache_(cache), config_(config), options_(options) {
  toggles_.wireframe = options.wireframe;
  toggles_.lodColours = options.lodColours;
  toggles_.tileBounds = options.tileBounds;
  toggles_.rankColours = config.rankColours;
  toggles_.roi = config.roi;
  link_.bandwidth = config.linkBandwidth;
  link_.latency = config.linkLatency;
}

terrain::Result<std::unique_ptr<ParallelRenderer>>
ParallelRenderer::create(Communicator& comm, terrain::gl::TerrainRenderer& renderer, terrain::TileCache& cache,
                         const RunConfig& config, const terrain::gl::RenderOptions& options) {
  std::unique_ptr<ParallelRenderer> p(new ParallelRenderer(comm, renderer, cache, config, options));
  renderer.meshCounts().setQueueing(comm.rank() != 0); // the other ranks report theirs to rank 0
  CompositorOptions co;
  co.link = p->link_;
  co.model.width = config.width;
  co.model.height = config.height;
  co.model.depth = config.mode == Mode::SortLast;
  co.model.coverage = config.mode == Mode::SortLast ? 1.0 : 1.0 / comm.size();
  co.rootDepth = false; // rank 0 only writes colour: the last step sends no depth (as the thesis does)
  for (const char* name : {"serial", "direct-send", "binary-swap"}) {
    auto c = makeCompositor(name, co);
    if (!c) {
      return terrain::fail(c.error());
    }
    p->candidates_.push_back(std::move(*c));
  }
  p->estimates_.resize(p->candidates_.size());
  auto indexOf = [&](std::string_view name) {
    for (std::size_t i = 0; i < p->candidates_.size(); ++i) {
      if (p->candidates_[i]->name() == name) {
        return int(i);
      }
    }
    return -1;
  };
  // Sort-first strips carry colour only: the destination assembles them.
  if (config.mode != Mode::SortLast) {
    p->fixed_ = indexOf("serial");
  } else if (config.compositor != "auto") {
    p->fixed_ = indexOf(config.compositor);
    if (p->fixed_ < 0) {
      return terrain::fail("unknown compositor '" + config.compositor + "'");
    }
  }
  p->planned_ = std::max(0, indexOf(autoChoice(comm.size(), 0, co)));
  loadbalance::BalancerOptions balancing;
  balancing.fillWeight = config.fillWeight;
  balancing.measuredCosts = config.measuredCosts;
  auto balancer = loadbalance::makeBalancer(config.balancer, balancing);
  if (!balancer) {
    return terrain::fail(balancer.error());
  }
  p->balancer_ = std::move(*balancer);
  if (std::size_t(comm.rank()) < config.slowdown.size()) {
    p->slowdown_ = config.slowdown[std::size_t(comm.rank())];
  }
  if (config.codec != "auto") {
    auto id = codecByName(config.codec);
    if (!id) {
      return terrain::fail(id.error());
    }
    p->fixedCodec_ = int(*id);
  } else {
    std::array<bool, codecCount> eligible{};
    for (int c = 0; c < codecCount; ++c) {
      eligible[std::size_t(c)] = config.lossy || codecFor(CodecId(c)).lossless();
    }
    p->codecs_.emplace(eligible, p->link_);
  }
  // The sky as the renderer clears it, read back once: the background every
  // compositor fills in where no rank drew.
  const terrain::ScreenRect pixel{0, 0, 1, 1};
  renderer.clear(pixel);
  const terrain::Image sky = renderer.readBack(pixel, false);
  std::copy_n(sky.rgba.begin(), 4, p->background_.begin());
  return p;
}

int ParallelRenderer::chooseMeasured(const std::vector<int>& order, std::vector<Estimate>& estimates, int frame) {
  constexpr int kReprobe = 16;
  int pick = -1;
  for (const int i : order) {
    if (pick < 0 && estimates[std::size_t(i)].samples == 0) {
      pick = i; // each once, in order
    }
  }
  if (pick < 0) {
    int best = order.front(), stalest = order.front();
    for (const int i : order) {
      best = estimates[std::size_t(i)].ms < estimates[std::size_t(best)].ms ? i : best;
      stalest = estimates[std::size_t(i)].lastUsed < estimates[std::size_t(stalest)].lastUsed ? i : stalest;
    }
    pick = frame - estimates[std::size_t(stalest)].lastUsed >= kReprobe ? stalest : best;
  }
  estimates[std::size_t(pick)].lastUsed = frame;
  return pick;
}

CodingSample ParallelRenderer::probeCodec(CodecId codec, const PartialImage& partial) const {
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

std::string_view ParallelRenderer::compositorName() const {
  return fixed_ >= 0 ? candidates_[std::size_t(fixed_)]->name() : std::string_view("auto");
}

std::vector<std::pair<std::string, double>> ParallelRenderer::compositingEstimates() const {
  std::vector<std::pair<std::string, double>> out;
  for (std::size_t i = 0; i < candidates_.size(); ++i) {
    out.emplace_back(std::string(candidates_[i]->name()), estimates_[i].ms);
  }
  return out;
}

FrameHeader ParallelRenderer::header(int frame, const terrain::Camera& camera) {
  FrameHeader h;
  h.frame = frame;
  int pick = fixed_;
  if (pick < 0) {
    std::vector<int> order{planned_}; // the link model's choice first, then the others
    for (int i = 0; i < int(candidates_.size()); ++i) {
      if (i != planned_) {
        order.push_back(i);
      }
    }
    pick = chooseMeasured(order, estimates_, frame);
  }
  h.compositor = std::uint8_t(pick);
  if (codecs_) {
    h.codec = codecs_->pick();
    h.probes = codecs_->probes();
  } else {
    h.codec = CodecId(fixedCodec_);
  }
  h.camera = camera;
  h.mode = config_.mode;
  h.toggles = toggles_;
  const int n = comm_.size();
  if (h.mode == Mode::SortFirst || h.mode == Mode::SortLast) {
    // The set every rank will select, and the balancer's split of it.
    const double selectStart = processCpuMs();
    set_ = selectSet(camera);
    preselected_ = frame;
    const double balanceStart = processCpuMs();
    headerSelectMs_ = balanceStart - selectStart;
    const loadbalance::Frame input = balanceFrame(h);
    const std::vector<int> bounds = balancer_->split(input, n);
    balanceMs_ = processCpuMs() - balanceStart;
    fillWeight_ = balancer_->fillWeight();
    if (h.mode == Mode::SortFirst) {
      h.splits.assign(bounds.begin(), bounds.end());
    } else if (input.length == 0) {
      for (const DataRange& r : equalRanges(n)) {
        h.ranges.push_back(r.begin);
      }
      h.ranges.push_back(1.0);
    } else {
      for (const int b : bounds) {
        h.ranges.push_back(double(b) / input.length);
      }
      h.ranges.back() = 1.0;
    }
  }
  last_ = h;
  return h;
}

terrain::RenderingSet ParallelRenderer::selectSet(const terrain::Camera& camera) const {
  return renderer_.selector().select(camera, options_.selection, {},
                                     options_.adaptiveMeshes ? &renderer_.meshCounts() : nullptr);
}

loadbalance::Frame ParallelRenderer::balanceFrame(const FrameHeader& h) const {
  const bool strips = h.mode == Mode::SortFirst;
  const int width = h.camera.width;
  loadbalance::Frame f =
      loadbalance::frameOf(set_.tiles, strips, width, h.camera.height, &cache_.store(), strips ? 1 : config_.tileParts);
  if (config_.fill == "fragments") {
    for (loadbalance::Tile& t : f.tiles) {
      t.pixels = fillShares_.estimate(t.key, t.pixels);
    }
  }
  // The last frame's bounds in this frame's units.
  const int n = comm_.size();
  if (strips && last_.splits.size() == std::size_t(n) + 1 && last_.splits.back() == width) {
    f.bounds.assign(last_.splits.begin(), last_.splits.end());
  } else if (!strips && last_.ranges.size() == std::size_t(n) + 1) {
    for (const double r : last_.ranges) {
      f.bounds.push_back(int(rangeUnit(r, f.length)));
    }
  }
  f.ranks = reports_;
  // The storage model the ranks fetch through, with the run lengths rank 0's reads measured.
  if (const terrain::StorageModel m = terrain::StorageModel::named(config_.storage); m.bandwidth > 0) {
    f.fetch.latencyMs = m.latency * 1e3;
    f.fetch.bytesPerMs = m.bandwidth / 1e3;
  }
  const terrain::CacheStats cs = cache_.stats();
  if (cs.reads > 0 && cs.loads >= cs.reads) {
    f.fetch.tilesPerRead = double(cs.loads) / double(cs.reads);
  }
  return f;
}

loadbalance::RankReport ParallelRenderer::report(const Trace& trace, const terrain::FrameStats& stats) const {
  loadbalance::RankReport r;
  for (const char* s : kRenderStages) {
    r.renderMs += trace.stageMs(s);
  }
  r.fetchMs = trace.stageMs("fetch");
  // Upload to read-back: llvmpipe queues draws and rasterises when its scene
  // fills or the pixels are read (ROI detection or read-back), so the draw
  // stage alone holds a varying part of the drawing.
  r.drawMs = 0;
  for (const char* s : {"upload", "clear", "draw", "roi", "readback"}) {
    r.drawMs += trace.stageMs(s);
  }
  r.triangles = double(stats.triangles);
  r.bytesLoaded = double(stats.bytesRead);
  r.tilesLoaded = double(tilesLoaded_);
  r.slowdown = slowdown_;
  const std::size_t held = cache_.residentTiles();
  if (held > 0) {
    r.capacityTiles = double(config_.ramBudget) / (double(cache_.residentBytes()) / double(held));
  }
  if (balancer_->name() == "cache-aware") {
    r.resident = cache_.residentKeys();
    for (const terrain::TileKey& k : renderer_.gpuCache().held()) {
      r.resident.push_back(k.code());
    }
    std::sort(r.resident.begin(), r.resident.end());
    r.resident.erase(std::unique(r.resident.begin(), r.resident.end()), r.resident.end());
  }
  return r;
}

std::vector<terrain::RenderTile> ParallelRenderer::share(const terrain::RenderingSet& set, const FrameHeader& h,
                                                         int rank, int tileParts) {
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

void ParallelRenderer::stop() {
  FrameHeader h;
  h.stop = true;
  h.mode = config_.mode;
  std::vector<std::byte> bytes = h.serialise();
  comm_.broadcast(bytes, 0);
}

terrain::Result<ParallelFrame> ParallelRenderer::renderFrame(const FrameHeader& given, bool& stopped) {
  double frameStart = wallMs();
  const int rank = comm_.rank(), n = comm_.size();
  std::vector<std::byte> bytes;
  if (rank == 0) {
    bytes = given.serialise();
  }
  comm_.broadcast(bytes, 0);
  auto parsed = FrameHeader::parse(bytes, n);
  if (!parsed) {
    return terrain::fail(parsed.error());
  }
  const FrameHeader& h = *parsed;
  stopped = h.stop;
  if (h.stop) {
    return ParallelFrame{};
  }
  Trace trace;
  terrain::FrameStats stats;
  stats.frame = h.frame;
  stats.rank = rank;
  const terrain::Camera& camera = h.camera;
  const terrain::ScreenRect full{0, 0, camera.width, camera.height};
  const terrain::ScreenRect window =
      h.mode == Mode::SortFirst
          ? terrain::ScreenRect{h.splits[std::size_t(rank)], 0, h.splits[std::size_t(rank) + 1], camera.height}
          : full;
  const bool transmitOnly = config_.benchmark == "transmit-only";
  const bool noRender = config_.benchmark == "no-render";
  PartialImage partial;
  partial.width = camera.width;
  partial.height = camera.height;
  const bool depth = h.mode == Mode::SortLast;
  double sharePixels = 0; // of the share's footprints within the window: what the balancers' fill costs
  // fill = "fragments": per tile drawn, its code, the fragments that passed
  // and its footprint's pixels within the window (rounded up).
  struct FillRecord {
    std::uint64_t code = 0;
    std::uint32_t fragments = 0, pixels = 0;
  };
  std::vector<FillRecord> filled;
  std::int64_t fragments = -1;

  if (transmitOnly) {
    // Only the transfer: a region of the size this rank would send, no GL.
    PixelRegion region;
    region.rect = window;
    region.rgba.assign(std::size_t(window.area()) * 4, 0);
    if (depth) {
      region.depth.assign(std::size_t(window.area()), 0.0f);
    }
    partial.regions.push_back(std::move(region));
  } else {
    std::vector<terrain::RenderTile> mine;
    double waited = 0;
    // Brings the share (and the neighbours its normals use) onto this
    // rank's GPU, or until nothing more can arrive.
    auto settle = [&] {
      terrain::settle(cache_, 1000, [&] {
        const terrain::gl::PrepareStats p = renderer_.prepare(mine, renderer_.fetchFor(mine), options_);
        return terrain::SettleStep{p.fetchPending == 0 && p.neighboursPending == 0 && p.uploads == 0 && p.rebuilds == 0,
                                   p.uploads > 0 || p.rebuilds > 0, p.fetchPending + p.neighboursPending};
      });
    };
    if (config_.complete) {
      // Reference renders: the share settled first, then every rank starts
      // the timed frame together.
      const double t = wallMs();
      set_ = selectSet(camera);
      mine = noRender ? std::vector<terrain::RenderTile>{} : share(set_, h, rank, config_.tileParts);
      settle();
      comm_.barrier();
      waited = wallMs() - t;
    }
    const double timedStart = wallMs();
    StageTimer select(trace, "select");
    // Selection from the camera and options alone: the same set on every
    // rank (rank 0's header() has selected it already).
    const bool preselected = rank == 0 && preselected_ == h.frame;
    if (!preselected) {
      set_ = selectSet(camera);
    }
    mine = noRender ? std::vector<terrain::RenderTile>{} : share(set_, h, rank, config_.tileParts);
    stats.selectMs = select.end();
    if (preselected) {
      trace.compute("select", headerSelectMs_);
      trace.compute("balance", balanceMs_);
      stats.selectMs += headerSelectMs_;
      stats.balanceMs = balanceMs_;
      stats.fillWeight = fillWeight_;
      preselected_ = -1;
    }
    if (config_.waitForTiles && !noRender) {
      // Out of core as a frame that waits for its data: the wait is this
      // rank's time (a node blocked on its disk), in wall time.
      const double t = wallMs();
      settle();
      waited = wallMs() - t;
      trace.compute("fetch", waited);
    }

    StageTimer upload(trace, "upload", slowdown_);
    const terrain::gl::PrepareStats p = renderer_.prepare(mine, renderer_.fetchFor(mine), options_);
    stats.uploadMs = upload.end();
    if (const std::string fatal = cache_.fatalError(); !fatal.empty()) {
      return terrain::fail(fatal); // the caller ends every rank's run
    }
    stats.fetchWaitMs = waited;
    stats.uploads = p.uploads;
    stats.rebuilds = p.rebuilds;
    stats.fetchPending = p.fetchPending;
    frameStart = timedStart;

    StageTimer clear(trace, "clear", slowdown_);
    renderer_.clear(window);
    stats.clearMs = clear.end();
    StageTimer draw(trace, "draw", slowdown_);
    terrain::gl::RenderOptions drawOptions = options_;
    drawOptions.wireframe = h.toggles.wireframe;
    drawOptions.lodColours = h.toggles.lodColours;
    drawOptions.tileBounds = h.toggles.tileBounds;
    drawOptions.tint = h.toggles.rankColours ? rank : -1;
    drawOptions.measureFill = config_.fill == "fragments";
    const terrain::gl::DrawStats d = renderer_.draw(camera, mine, window, drawOptions);
    stats.drawMs = draw.end();
    for (const terrain::RenderTile& t : mine) {
      sharePixels += terrain::footprintWithin(t, window) * t.part.share();
    }
    fragments = d.fragments;
    for (const auto& [index, passed] : d.tileFragments) {
      const terrain::RenderTile& t = mine[index];
      if (!t.part.whole()) {
        continue; // a part's fragments are not the tile's
      }
      const auto pixels = static_cast<long long>(std::ceil(terrain::footprintWithin(t, window)));
      // Only what rank 0 accepts: a record it would refuse would fail the run.
      if (loadbalance::FillShares::plausible(passed, double(pixels)) && filled.size() < kMaxReportedTiles) {
        filled.push_back({t.key.code(), passed, std::uint32_t(std::min<long long>(pixels, 0xffffffffLL))});
      }
    }
    stats.triangles = d.triangles;
    stats.tiles = d.tiles;
    stats.substitutions = d.substitutions;
    stats.missing = d.missing;
    stats.tilesPerLevel.assign(std::size_t(renderer_.selector().table().grid().levels), 0);
    for (const terrain::RenderTile& t : mine) {
      stats.tilesPerLevel[std::size_t(t.key.level)] += 1;
    }
    stats.maxScreenError = set_.maxScreenError;
    stats.setTriangles = set_.triangles;
    std::uint64_t hash = 1469598103934665603ull; // FNV-1a over the set's tile keys, in order
    for (const terrain::RenderTile& t : set_.tiles) {
      hash = (hash ^ t.key.code()) * 1099511628211ull;
    }
    stats.setHash = hash;

    // Region of interest: the GPU's block mask, split into a few rectangles
    // around what was drawn; the whole window when detection is backing off
    // or its rectangles would cover most of the window anyway.
    std::vector<terrain::ScreenRect> rects{window};
    if (h.toggles.roi && !window.empty()) {
      RoiBackoff& backoff = roiTracker_.backoffFor(window);
      if (backoff.detect()) {
        StageTimer roi(trace, "roi", slowdown_);
        RegionsOfInterest found =
            regionsOfInterest(renderer_.occupancy(window, roiBlock), window, camera.width, camera.height, roiOptions_);
        const bool failed = double(found.pixels) >= roiOptions_.failShare * double(window.area());
        backoff.report(failed);
        if (!failed) {
          rects = std::move(found.rects);
        }
        stats.roiRegions = int(rects.size());
        stats.roiMs = roi.end();
      }
    }
    StageTimer readback(trace, "readback", slowdown_);
    for (const terrain::ScreenRect& r : rects) {
      terrain::Image im = renderer_.readBack(r, depth);
      PixelRegion region;
      region.rect = r;
      region.rgba = std::move(im.rgba);
      region.depth = std::move(im.depth);
      stats.roiPixels += r.area();
      partial.regions.push_back(std::move(region));
    }
    stats.readbackMs = readback.end();
  }

  Compositor& compositor = *candidates_[h.compositor];
  stats.compositor = std::string(compositor.name());
  stats.codec = std::string(codecFor(h.codec).name());
  auto image = compositor.composite(comm_, partial, RegionEncoding{h.codec, background_}, 0, trace);
  if (!image) {
    return terrain::fail("rank " + std::to_string(rank) + ": compositing: " + image.error());
  }
  stats.compressMs = trace.stageMs(stage::compress);
  stats.transmitMs = trace.stageMs(stage::transmit);
  stats.waitMs = trace.stageMs(stage::wait);
  stats.decompressMs = trace.stageMs(stage::decompress);
  stats.compositeMs = trace.stageMs(stage::composite);
  stats.assembleMs = trace.stageMs(stage::assemble);
  stats.tracedMs = trace.stageTotals();
  stats.bytesSent = std::uint64_t(trace.bytesSent());
  stats.bytesReceived = std::uint64_t(trace.bytesReceived());
  stats.codecRatio =
      trace.messageBytesCoded > 0 ? double(trace.messageBytesRaw) / double(trace.messageBytesCoded) : 0.0;
  renderer_.cacheCountsInto(stats);
  const std::int64_t loads = cache_.stats().loads;
  tilesLoaded_ = loads - loadsBefore_;
  loadsBefore_ = loads;
  stats.frameMs = wallMs() - frameStart;

  // Every rank's trace and statistics to rank 0 (after the frame: not part
  // of what the model times).
  ParallelFrame out;
  trace.rank = rank;
  trace.frame = h.frame;
  std::vector<std::byte> mineBytes = toBytes(trace);
  loadbalance::RankReport balance = report(trace, stats);
  // The fill the balancers price: what was shaded, where it is measured.
  balance.pixels = fragments >= 0 ? double(fragments) : sharePixels;
  stats.sharePixels = static_cast<std::int64_t>(sharePixels);
  stats.fragments = fragments;
  stats.balancer = std::string(balancer_->name());
  stats.renderMs = balance.renderMs;
  stats.slowdown = slowdown_;
  const std::string line = stats.json();
  std::vector<std::pair<std::uint8_t, CodingSample>> probes;
  for (int c = 0; c < codecCount; ++c) {
    if ((h.probes & (1U << c)) != 0) {
      probes.emplace_back(std::uint8_t(c), probeCodec(CodecId(c), partial));
    }
  }
  std::vector<std::byte> message;
  detail::ByteWriter w(message);
  w.putString(line);
  // The frame's messages as this rank sent them (auto codec: their ratio), then its probes.
  w.put(double(trace.messageBytesRaw));
  w.put(double(trace.messageBytesCoded));
  w.put(std::uint8_t(probes.size()));
  for (const auto& [codec, p] : probes) {
    w.put(codec);
    w.put(p.rawBytes);
    w.put(p.codedBytes);
    w.put(p.encodeMs);
    w.put(p.decodeMs);
  }
  for (const double v : {balance.renderMs, balance.fetchMs, balance.drawMs, balance.triangles, balance.pixels,
                         balance.bytesLoaded, balance.tilesLoaded, balance.capacityTiles, balance.slowdown}) {
    w.put(v);
  }
  w.put(std::uint32_t(std::min<std::size_t>(balance.resident.size(), kMaxReportedTiles)));
  for (std::size_t i = 0; i < balance.resident.size() && i < kMaxReportedTiles; ++i) {
    w.put(balance.resident[i]);
  }
  // The mesh counts of the tiles this rank uploaded first in this frame
  // (rank 0's own are in its table already), for rank 0's costs.
  const std::vector<terrain::MeshCounts::Record> counted = renderer_.meshCounts().takeNew(kMaxReportedTiles);
  w.put(std::uint32_t(counted.size()));
  for (const terrain::MeshCounts::Record& c : counted) {
    w.put(c.key.code());
    for (const std::uint32_t t : c.triangles) {
      w.put(t);
    }
  }
  // fill = "fragments": what each tile drawn filled (rank 0's own included).
  w.put(std::uint32_t(filled.size()));
  for (const FillRecord& f : filled) {
    w.put(f.code);
    w.put(f.fragments);
    w.put(f.pixels);
  }
  w.append(mineBytes.data(), mineBytes.size());
  std::vector<std::vector<std::byte>> all = comm_.gather(std::move(message), 0);
  if (rank != 0) {
    out.ranks.push_back(stats);
    return out;
  }
  std::vector<Trace> traces;
  std::vector<std::string> lines;
  std::array<CodingSample, codecCount> probed{}; // every rank's probes of this frame, summed per codec
  CodingSample sent;                             // every rank's messages as sent
  std::vector<loadbalance::RankReport> reports(static_cast<std::size_t>(n));
  std::vector<std::vector<terrain::MeshCounts::Record>> meshReports;  // recorded once every message is checked
  std::unordered_map<std::uint64_t, std::pair<double, double>> fills; // per tile: fragments, pixels over the ranks
  for (int k = 0; k < n; ++k) {
    detail::ByteReader r(all[std::size_t(k)]);
    std::string statsLine;
    std::uint8_t count = 0;
    CodingSample mine;
    if (!r.getString(statsLine, kMaxStatsLine) || !r.get(mine.rawBytes) || !r.get(mine.codedBytes) || !r.get(count)) {
      return terrain::fail("statistics of rank " + std::to_string(k) + ": truncated, or a line over " +
                           std::to_string(kMaxStatsLine) + " bytes");
    }
    // Every message counts its headers both uncoded and coded: no bytes of one, none of the other.
    if (!mine.valid() || (mine.rawBytes == 0) != (mine.codedBytes == 0)) {
      return terrain::fail("statistics of rank " + std::to_string(k) +
                           ": its messages' sizes are negative, non-finite or out of bounds, or coded into "
                           "nothing, or from nothing");
    }
    sent += mine;
    std::uint16_t probedCodecs = 0;
    for (std::uint8_t i = 0; i < count; ++i) {
      std::uint8_t codec = 0;
      CodingSample p;
      if (!r.get(codec) || !r.get(p.rawBytes) || !r.get(p.codedBytes) || !r.get(p.encodeMs) || !r.get(p.decodeMs)) {
        return terrain::fail("statistics of rank " + std::to_string(k) + ": truncated in codec probe " +
                             std::to_string(i));
      }
      if (!p.valid() || codec >= codecCount || (h.probes & (1U << codec)) == 0 || (probedCodecs & (1U << codec)) != 0) {
        return terrain::fail("statistics of rank " + std::to_string(k) + ": a probe of codec " + std::to_string(codec) +
                             " that the frame did not ask for, or twice, or with negative, non-finite or "
                             "out-of-bounds figures");
      }
      probedCodecs = std::uint16_t(probedCodecs | (1U << codec));
      probed[codec] += p;
    }
    loadbalance::RankReport& b = reports[std::size_t(k)];
    bool valid = true;
    for (double* v : {&b.renderMs, &b.fetchMs, &b.drawMs, &b.triangles, &b.pixels, &b.bytesLoaded, &b.tilesLoaded,
                      &b.capacityTiles, &b.slowdown}) {
      valid = valid && r.get(*v) && std::isfinite(*v) && *v >= 0;
    }
    std::uint32_t held = 0;
    if (!valid || !r.get(held) || held > kMaxReportedTiles || r.remaining() < std::size_t(held) * 8) {
      return terrain::fail("balancing report of rank " + std::to_string(k) +
                           ": truncated, or with negative or non-finite figures, or over " +
                           std::to_string(kMaxReportedTiles) + " tiles");
    }
    b.resident.resize(held);
    for (std::uint64_t& key : b.resident) {
      (void)r.get(key); // room checked above
    }
    if (!std::is_sorted(b.resident.begin(), b.resident.end())) {
      return terrain::fail("balancing report of rank " + std::to_string(k) + ": resident tiles out of order");
    }
    std::uint32_t records = 0;
    constexpr std::size_t kCountBytes = 8 + 4 * terrain::rtin::kBands;
    if (!r.get(records) || records > kMaxReportedTiles || r.remaining() < std::size_t(records) * kCountBytes) {
      return terrain::fail("mesh counts of rank " + std::to_string(k) + ": truncated, or over " +
                           std::to_string(kMaxReportedTiles) + " tiles");
    }
    const terrain::TileTable& table = renderer_.selector().table();
    std::vector<terrain::MeshCounts::Record> reported(records);
    for (std::uint32_t i = 0; i < records; ++i) {
      std::uint64_t code = 0;
      terrain::MeshCounts::Record& c = reported[i];
      (void)r.get(code); // room checked above
      for (std::uint32_t& t : c.triangles) {
        (void)r.get(t);
      }
      c.key = terrain::TileKey::fromCode(code);
      if (c.key.code() != code || !table.contains(c.key) ||
          !renderer_.meshCounts().plausible(c.key, table.at(c.key).triangles, c.triangles)) {
        return terrain::fail("mesh counts of rank " + std::to_string(k) + ": tile " + std::to_string(i) +
                             " is not a tile of the store, or its counts rise with the tolerance, pass its full "
                             "grid's, or simplify an edge tile");
      }
      c.full = table.at(c.key).triangles;
    }
    meshReports.push_back(std::move(reported));
    std::uint32_t fillRecords = 0;
    if (!r.get(fillRecords) || fillRecords > kMaxReportedTiles || r.remaining() < std::size_t(fillRecords) * 16) {
      return terrain::fail("fill report of rank " + std::to_string(k) + ": truncated, or over " +
                           std::to_string(kMaxReportedTiles) + " tiles");
    }
    const double viewport = double(h.camera.width) * double(h.camera.height);
    for (std::uint32_t i = 0; i < fillRecords; ++i) {
      std::uint64_t code = 0;
      std::uint32_t passed = 0, pixels = 0;
      (void)r.get(code); // room checked above
      (void)r.get(passed);
      (void)r.get(pixels);
      const terrain::TileKey key = terrain::TileKey::fromCode(code);
      if (key.code() != code || !table.contains(key) || double(pixels) > viewport ||
          !loadbalance::FillShares::plausible(passed, pixels)) {
        return terrain::fail("fill report of rank " + std::to_string(k) + ": tile " + std::to_string(i) +
                             " is not a tile of the store, or its pixels are none or beyond the viewport, or it "
                             "passed more fragments than a drawing can");
      }
      auto& [sumPassed, sumPixels] = fills[code];
      sumPassed += passed;
      sumPixels += pixels;
    }
    lines.push_back(std::move(statsLine));
    auto t = parseTrace(r.rest());
    if (!t) {
      return terrain::fail("trace of rank " + std::to_string(k) + ": " + t.error());
    }
    traces.push_back(std::move(*t));
  }
  for (const auto& counts : meshReports) {
    for (const terrain::MeshCounts::Record& c : counts) {
      renderer_.meshCounts().record(c.key, c.full, c.triangles, false);
    }
  }
  for (const auto& [code, sums] : fills) {
    fillShares_.record(code, sums.first, sums.second); // in sort-first a tile's parts over the strips, together
  }
  auto replayed = replay(traces, link_);
  if (!replayed) {
    return terrain::fail("link model: " + replayed.error());
  }
  out.virtualFrameMs = replayed->frameMs;
  // What the compositor added: the modelled frame beyond the slowest rank's drawing.
  double drawn = 0;
  for (const Trace& t : traces) {
    double mine = 0;
    for (const char* s : kRenderStages) {
      mine += t.stageMs(s);
    }
    drawn = std::max(drawn, mine);
  }
  if (codecs_) {
    if (auto learned = codecs_->learn(h.codec, probed, sent, traces); !learned) {
      return terrain::fail(learned.error());
    }
  }
  const double cost = std::max(0.0, replayed->frameMs - drawn);
  auto measured = [&](Estimate& e) {
    e.ms = e.samples == 0 ? cost : 0.5 * e.ms + 0.5 * cost;
    ++e.samples;
  };
  measured(estimates_[h.compositor]);
  stats.virtualFrameMs = out.virtualFrameMs;
  std::vector<double> renderMs;
  renderMs.reserve(reports.size());
  for (const loadbalance::RankReport& b : reports) {
    renderMs.push_back(b.renderMs);
  }
  stats.imbalance = loadbalance::imbalance(renderMs);
  if (h.mode == Mode::SortFirst) {
    stats.bounds.assign(h.splits.begin(), h.splits.end());
  } else {
    stats.bounds = h.ranges;
  }
  reports_ = std::move(reports);
  out.image = std::move(*image);
  out.ranks.push_back(stats);
  out.rankLines = std::move(lines);
  out.rankLines[0] = stats.json();
  return out;
}

} // namespace parallel
