#include <parallel/render/FrameCoordinator.h>

#include <parallel/Decomposition.h>

#include <loadbalance/RenderingSet.h>

#include "../Clock.h"

#include <algorithm>
#include <array>
#include <unordered_map>

namespace parallel {

namespace {

using detail::processCpuMs;

// Of `order`: the first never measured, else the lowest measured time, or
// every 16 frames the one measured longest ago; marks it used in `frame`.
template <typename Estimates> int chooseMeasured(const std::vector<int>& order, Estimates& estimates, int frame) {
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

} // namespace

FrameCoordinator::FrameCoordinator(RankRenderer& renderer, const FrameOptions& options, int ranks)
    : renderer_(renderer), options_(options), ranks_(ranks),
      layout_(options.mode == Mode::Hybrid ? HybridLayout{ranks, options.groups} : HybridLayout{ranks, 1}) {
  const CompositorOptions co = compositorOptions(options, ranks);
  candidates_ = compositorCandidates(co);
  estimates_.resize(candidates_.size());
  // Sort-first strips carry colour only: the destination assembles them.
  if (!composites(options.mode)) {
    options_.compositor = CompositorId::serial;
  }
  if (!options_.compositor) {
    // Hybrid: what compositing runs on is a group.
    planned_ = int(parseCompositor(autoChoice(layout_.size(), 0, co)).value());
  }
  balancer_ = loadbalance::makeBalancer(options.balancer, balancerOptions());
  if (options.mode == Mode::Hybrid) {
    setGroups(options.groups);
  }
  if (options.mode == Mode::Auto) {
    auto_.emplace();
  }
  if (!options.codec) {
    std::array<bool, codecCount> eligible{};
    for (int k = 0; k < codecCount; ++k) {
      eligible[std::size_t(k)] = options.lossy || codecFor(CodecId(k)).lossless();
    }
    codecs_.emplace(eligible, options.link);
  }
}

std::string_view FrameCoordinator::compositorName() const {
  return options_.compositor ? candidates_[std::size_t(*options_.compositor)]->name() : std::string_view("auto");
}

std::vector<std::pair<std::string, double>> FrameCoordinator::compositingEstimates() const {
  std::vector<std::pair<std::string, double>> out;
  for (std::size_t i = 0; i < candidates_.size(); ++i) {
    out.emplace_back(std::string(candidates_[i]->name()), estimates_[i].ms);
  }
  return out;
}

CompositorId FrameCoordinator::pickCompositor(int frame) {
  if (options_.compositor) {
    return *options_.compositor;
  }
  std::vector<int> order{planned_}; // the link model's choice first, then the others
  for (int i = 0; i < int(candidates_.size()); ++i) {
    if (i != planned_) {
      order.push_back(i);
    }
  }
  return CompositorId(chooseMeasured(order, estimates_, frame));
}

FrameHeader FrameCoordinator::header(int frame, const terrain::Camera& camera, const DrawToggles& toggles,
                                     Preselection& pre) {
  FrameHeader h;
  h.frame = frame;
  h.compositor = pickCompositor(frame);
  if (codecs_) {
    h.codec = codecs_->pick();
    h.probes = codecs_->probes();
  } else {
    h.codec = *options_.codec;
  }
  h.camera = camera;
  h.mode = auto_ ? auto_->mode : options_.mode;
  h.toggles = toggles;
  if (h.mode != Mode::Single) {
    // The set every rank will select, and the balancers' split of it.
    const double selectStart = processCpuMs();
    pre.set = renderer_.select(camera);
    pre.frame = frame;
    const double balanceStart = processCpuMs();
    pre.selectMs = balanceStart - selectStart;
    if (options_.recordSet) {
      recorded_ = loadbalance::frameOf(pre.set.tiles, true, camera.width, camera.height, renderer_.store(), 1).tiles;
    }
    if (auto_) {
      chooseAuto(frame, pre.set, camera, options_.recordSet ? &recorded_ : nullptr);
      h.mode = auto_->mode;
      h.compositor = auto_->compositor;
    }
    h.groups = h.mode == Mode::Hybrid ? layout_.groups : 1;
    h.radices = radicesFor(h);
    if (h.mode == Mode::Hybrid) {
      splitHybrid(h, pre.set);
    } else {
      const bool strips = h.mode == Mode::SortFirst;
      const Split s =
          split(*balancer_, pre.set.tiles, strips, ranks_, strips ? last_.splits : std::vector<std::int32_t>{},
                strips ? std::vector<double>{} : last_.ranges, reports_, camera);
      if (strips) {
        h.splits.assign(s.bounds.begin(), s.bounds.end());
      } else {
        appendRanges(h.ranges, s, ranks_);
      }
    }
    pre.balanceMs = processCpuMs() - balanceStart;
    pre.fillWeight = balancer_->fillWeight();
  }
  last_ = h;
  return h;
}

void FrameCoordinator::appendRanges(std::vector<double>& ranges, const Split& split, int parts) {
  if (split.length == 0) {
    for (const DataRange& r : equalRanges(parts)) {
      ranges.push_back(r.begin);
    }
    ranges.push_back(1.0);
    return;
  }
  for (const int b : split.bounds) {
    ranges.push_back(double(b) / split.length);
  }
  ranges.back() = 1.0;
}

void FrameCoordinator::splitHybrid(FrameHeader& h, const terrain::RenderingSet& set) {
  // Strips across the groups, from each group's report as one part (its
  // slowest member's time, its members' work summed); then within each group
  // ranges of its strip's tiles, from its members' reports.
  const int groups = layout_.groups;
  const int size = layout_.size();
  const auto runs = std::size_t(groups);
  const auto members = std::size_t(size);
  const bool reported = reports_.size() == runs * members;
  std::vector<loadbalance::RankReport> perGroup;
  for (std::size_t g = 0; reported && g < runs; ++g) {
    perGroup.push_back(loadbalance::combined(std::span(reports_).subspan(g * members, members)));
  }
  const bool lastHybrid = last_.mode == Mode::Hybrid && last_.groups == groups;
  const Split strips = split(*balancer_, set.tiles, true, groups,
                             lastHybrid ? last_.splits : std::vector<std::int32_t>{}, {}, perGroup, h.camera);
  h.splits.assign(strips.bounds.begin(), strips.bounds.end());
  for (std::size_t g = 0; g < runs; ++g) {
    const std::vector<terrain::RenderTile> tiles = groupTiles(set, h, int(g));
    std::vector<double> last;
    if (lastHybrid && last_.ranges.size() == runs * (members + 1)) {
      const auto first = last_.ranges.begin() + std::ptrdiff_t(g * (members + 1));
      last.assign(first, first + std::ptrdiff_t(members + 1));
    }
    std::vector<loadbalance::RankReport> mine;
    if (reported) {
      const auto first = reports_.begin() + std::ptrdiff_t(g * members);
      mine.assign(first, first + std::ptrdiff_t(members));
    }
    appendRanges(h.ranges, split(*groupBalancers_[g], tiles, false, size, {}, last, mine, h.camera), size);
  }
}

FrameCoordinator::Split
FrameCoordinator::split(loadbalance::Balancer& balancer, const std::vector<terrain::RenderTile>& tiles, bool strips,
                        int parts, const std::vector<std::int32_t>& lastSplits, const std::vector<double>& lastRanges,
                        const std::vector<loadbalance::RankReport>& reports, const terrain::Camera& camera) const {
  const int width = camera.width;
  loadbalance::Frame f =
      loadbalance::frameOf(tiles, strips, width, camera.height, renderer_.store(), strips ? 1 : options_.tileParts);
  if (options_.fill == loadbalance::FillMeasure::fragments) {
    for (loadbalance::Tile& t : f.tiles) {
      t.pixels = fillShares_.estimate(t.key, t.pixels);
    }
  }
  // The last frame's bounds in this frame's units.
  const std::size_t n = std::size_t(parts);
  if (strips && lastSplits.size() == n + 1 && lastSplits.back() == width) {
    f.bounds.assign(lastSplits.begin(), lastSplits.end());
  } else if (!strips && lastRanges.size() == n + 1) {
    for (const double r : lastRanges) {
      f.bounds.push_back(int(rangeUnit(r, f.length)));
    }
  }
  f.ranks = reports;
  // The storage model the ranks fetch through, with the run lengths rank 0's reads measured.
  if (const terrain::StorageModel& m = options_.storage; m.bandwidth > 0) {
    f.fetch.latencyMs = m.latency * 1e3;
    f.fetch.bytesPerMs = m.bandwidth / 1e3;
  }
  const Holdings held = renderer_.holdings();
  if (held.reads > 0 && held.loads >= held.reads) {
    f.fetch.tilesPerRead = double(held.loads) / double(held.reads);
  }
  return Split{balancer.split(f, parts), f.length};
}

void FrameCoordinator::adopt(std::vector<RankReport>& reports) {
  for (const RankReport& r : reports) {
    for (const terrain::MeshCounts::Record& c : r.meshCounts) {
      renderer_.meshCounts().record(c.key, c.full, c.triangles, false);
    }
  }
  // Per tile: fragments and pixels over the ranks (in sort-first a tile's parts over the strips, together).
  std::unordered_map<std::uint64_t, std::pair<double, double>> fills;
  for (const RankReport& r : reports) {
    for (const FillRecord& f : r.fills) {
      auto& [sumPassed, sumPixels] = fills[f.code];
      sumPassed += f.fragments;
      sumPixels += f.pixels;
    }
  }
  for (const auto& [code, sums] : fills) {
    fillShares_.record(code, sums.first, sums.second);
  }
  reports_.clear();
  for (RankReport& r : reports) {
    reports_.push_back(std::move(r.balance));
  }
}

terrain::Result<CollectedFrame> FrameCoordinator::collect(const FrameHeader& h,
                                                          const std::vector<std::vector<std::byte>>& messages) {
  RankReport::Expected expected;
  expected.probes = h.probes;
  expected.table = &renderer_.table();
  expected.counts = &renderer_.meshCounts();
  expected.viewportPixels = double(h.camera.width) * double(h.camera.height);
  std::vector<RankReport> reports;
  std::array<CodingSample, codecCount> probed{}; // every rank's probes of this frame, summed per codec
  CodingSample sent;                             // every rank's messages as sent
  for (std::size_t k = 0; k < messages.size(); ++k) {
    expected.rank = int(k);
    auto parsed = RankReport::parse(messages[k], expected);
    if (!parsed) {
      return terrain::fail(parsed.error());
    }
    sent += parsed->sent;
    for (const CodecProbe& p : parsed->probes) {
      probed[std::size_t(p.codec)] += p.sample;
    }
    reports.push_back(std::move(*parsed));
  }
  // Every rank selects the same set from the same camera: one that did not
  // has another store or configuration, and its share would be wrong.
  for (const RankReport& r : reports) {
    if (r.stats.frame.setHash != reports.front().stats.frame.setHash) {
      return terrain::fail("the ranks disagree: rank " + std::to_string(r.stats.frame.rank) +
                           " selected another rendering set than rank 0 in frame " + std::to_string(h.frame) +
                           " (its store, its threshold or its budgets differ from rank 0's)");
    }
  }
  // Recorded once every report is checked: a bad one changes nothing.
  std::vector<Trace> traces;
  CollectedFrame out;
  for (RankReport& r : reports) {
    traces.push_back(std::move(r.trace));
    out.ranks.push_back(std::move(r.stats));
  }
  if (auto_) {
    sampleRanks(h, reports);
  }
  adopt(reports);
  auto replayed = replay(traces, options_.link);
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
  Estimate& e = estimates_[std::size_t(h.compositor)];
  e.ms = e.samples == 0 ? cost : 0.5 * e.ms + 0.5 * cost;
  ++e.samples;
  RankStats& mine = out.ranks.front();
  mine.composite.virtualFrameMs = out.virtualFrameMs;
  std::vector<double> renderMs;
  for (const loadbalance::RankReport& b : reports_) {
    renderMs.push_back(b.renderMs);
  }
  mine.balance.imbalance = loadbalance::imbalance(renderMs);
  mine.balance.setTiles = std::move(recorded_);
  if (auto_ && auto_->report) {
    mine.balance.autoChoice = auto_->choice;
    mine.balance.autoPredictedMs = auto_->predictedMs;
    auto_->report = false;
  }
  if (h.mode == Mode::SortFirst) {
    mine.balance.bounds.assign(h.splits.begin(), h.splits.end());
  } else if (h.mode == Mode::Hybrid) {
    // The strips' columns, then each group's ranges.
    mine.balance.bounds.assign(h.splits.begin(), h.splits.end());
    mine.balance.bounds.insert(mine.balance.bounds.end(), h.ranges.begin(), h.ranges.end());
  } else {
    mine.balance.bounds = h.ranges;
  }
  return out;
}

void FrameCoordinator::sampleRanks(const FrameHeader& h, const std::vector<RankReport>& reports) {
  constexpr std::size_t kFramesKept = 16;
  std::vector<RankSample> frame;
  for (std::size_t k = 0; k < reports.size(); ++k) {
    const RankReport& r = reports[k];
    RankSample s;
    const terrain::ScreenRect window = windowOf(h, int(k), ranks_);
    s.windowPixels = double(window.x1 - window.x0) * double(window.y1 - window.y0);
    s.triangles = r.balance.triangles;
    s.pixels = r.balance.pixels;
    s.selectMs = r.trace.stageMs("select");
    s.renderMs = std::max(0.0, r.balance.renderMs - s.selectMs);
    frame.push_back(s);
  }
  auto_->samples.push_back(std::move(frame));
  if (auto_->samples.size() > kFramesKept) {
    auto_->samples.erase(auto_->samples.begin());
  }
}

namespace {

// The codecs auto prices its candidates with: those `chooser` has figures
// for (codec = "auto"), or raw messages alone.
std::vector<CodecFigures> pricedCodecs(const CodecChooser* chooser) {
  std::vector<CodecFigures> codecs;
  for (int c = 0; chooser != nullptr && c < codecCount; ++c) {
    if (chooser->eligible(CodecId(c))) {
      if (auto figures = chooser->figures(CodecId(c))) {
        codecs.push_back(*figures);
      }
    }
  }
  if (codecs.empty()) {
    codecs.emplace_back();
  }
  return codecs;
}

} // namespace

void FrameCoordinator::chooseAuto(int frame, const terrain::RenderingSet& set, const terrain::Camera& camera,
                                  const std::vector<loadbalance::Tile>* columns) {
  constexpr int kRecheck = 16;
  constexpr double kHysteresis = 0.05;
  AutoState& a = *auto_;
  if (a.samples.empty() || (a.checked >= 0 && frame - a.checked < kRecheck)) {
    return; // frame 0 runs the first configuration; then a check every 16 frames
  }
  std::vector<RankSample> samples;
  for (const auto& f : a.samples) {
    samples.insert(samples.end(), f.begin(), f.end());
  }
  TraceFrame f;
  f.frame = frame;
  f.width = camera.width;
  f.height = camera.height;
  f.tiles = columns != nullptr
                ? *columns
                : loadbalance::frameOf(set.tiles, true, camera.width, camera.height, renderer_.store(), 1).tiles;
  const RenderRates rates = fitRates(samples);
  // The candidates: sort-first, and sort-last and hybrid (every group count
  // that divides) with each compositor (the configured one only, when fixed).
  std::vector<Scenario> candidates;
  Scenario base;
  base.ranks = ranks_;
  base.balancer = options_.balancer;
  base.tileParts = options_.tileParts;
  base.link = options_.link;
  base.mode = Mode::SortFirst;
  candidates.push_back(base);
  std::vector<CompositorId> compositors;
  for (int id = 0; id < compositorCount; ++id) {
    if (!options_.compositor || *options_.compositor == CompositorId(id)) {
      compositors.push_back(CompositorId(id));
    }
  }
  for (int groups = 1; groups < ranks_; ++groups) {
    if (ranks_ % groups != 0) {
      continue;
    }
    for (const CompositorId c : compositors) {
      Scenario s = base;
      s.mode = groups == 1 ? Mode::SortLast : Mode::Hybrid;
      s.groups = groups;
      s.compositor =
          c; // radix-k: every factorisation tried, the whole frame's fastest taken (it travels in the header)
      candidates.push_back(s);
    }
  }
  // Under codec = "auto", each candidate with each codec the chooser has
  // figures for, the fastest kept (the chooser still picks each frame's
  // codec on the frame itself); otherwise raw messages.
  const std::vector<CodecFigures> codecs = pricedCodecs(codecs_ ? &*codecs_ : nullptr);
  a.predictedMs.clear();
  const Scenario* best = nullptr;
  std::vector<int> bestRadices;
  CodecFigures bestCodec;
  double bestMs = 0, currentMs = -1;
  for (const Scenario& s : candidates) {
    std::optional<Prediction> p;
    Scenario named = s;
    for (const CodecFigures& codec : codecs) {
      Scenario coded = s;
      coded.codec = codec;
      auto q = predict(f, rates, coded);
      if (q && (!p || q->frameMs < p->frameMs)) {
        p = *q;
        named.codec = codec;
      }
    }
    if (!p) {
      continue; // not reached: every candidate can run on these ranks
    }
    named.radices = p->radices;
    a.predictedMs.emplace_back(describe(named), p->frameMs);
    if (best == nullptr || p->frameMs < bestMs) {
      best = &s;
      bestMs = p->frameMs;
      bestRadices = p->radices;
      bestCodec = named.codec;
    }
    const bool current =
        s.mode == a.mode && s.groups == a.groups && (!composites(s.mode) || s.compositor == a.compositor);
    currentMs = current ? p->frameMs : currentMs;
    a.codec = current ? named.codec : a.codec;
  }
  if (best != nullptr && (a.checked < 0 || currentMs < 0 || bestMs < currentMs * (1 - kHysteresis))) {
    a.mode = best->mode;
    a.groups = best->groups;
    a.compositor = composites(best->mode) ? *best->compositor : CompositorId::serial;
    a.radices = a.compositor == CompositorId::radixK ? bestRadices : std::vector<int>{};
    a.codec = bestCodec;
  }
  a.checked = frame;
  a.report = true;
  Scenario chosen = base;
  chosen.mode = a.mode;
  chosen.groups = a.groups;
  chosen.compositor = a.compositor;
  chosen.radices = a.radices;
  chosen.codec = a.codec;
  a.choice = describe(chosen);
  if (a.mode == Mode::Hybrid && (layout_.groups != a.groups || groupBalancers_.size() != std::size_t(a.groups))) {
    setGroups(a.groups);
  }
}

std::vector<std::int32_t> FrameCoordinator::radicesFor(const FrameHeader& h) const {
  const int compositing = h.mode == Mode::Hybrid ? ranks_ / std::max(h.groups, 1) : ranks_;
  if (!composites(h.mode) || h.compositor != CompositorId::radixK || compositing <= 1) {
    return {};
  }
  // Auto's: the model's whole-frame factors; otherwise those of the
  // compositing alone, as every rank's radix-k would choose them.
  std::vector<int> factors = auto_ ? auto_->radices : std::vector<int>{};
  int product = 1;
  for (const int k : factors) {
    product *= k;
  }
  if (factors.empty() || product != compositing) {
    factors = radixKFactors(compositing, 0, compositorOptions(options_, ranks_));
  }
  return {factors.begin(), factors.end()};
}

loadbalance::BalancerOptions FrameCoordinator::balancerOptions() const {
  loadbalance::BalancerOptions balancing;
  balancing.fillWeight = options_.fillWeight;
  balancing.measuredCosts = options_.measuredCosts;
  return balancing;
}

void FrameCoordinator::setGroups(int groups) {
  layout_ = HybridLayout{ranks_, groups};
  groupBalancers_.clear();
  for (int g = 0; g < groups; ++g) {
    groupBalancers_.push_back(loadbalance::makeBalancer(options_.balancer, balancerOptions()));
  }
}

} // namespace parallel
