#include <parallel/ScalingModel.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <initializer_list>
#include <numeric>

namespace parallel {

namespace {

using loadbalance::Tile;

// A rank's share of the frame's work.
struct Share {
  double windowPixels = 0;
  double triangles = 0;
  double pixels = 0;
};

// The part of `t`'s footprint in units [a, b) of its [begin, end).
double pixelsIn(const Tile& t, int a, int b) {
  const int overlap = std::min(t.end, b) - std::max(t.begin, a);
  return overlap <= 0 || t.end <= t.begin ? 0.0 : t.pixels * double(overlap) / double(t.end - t.begin);
}

loadbalance::Frame columnsFrame(const std::vector<Tile>& tiles, int width) {
  loadbalance::Frame f;
  f.length = width;
  f.columns = true;
  f.tiles = tiles;
  return f;
}

// `tiles` (columns) on sort-last's axis: `parts` units each, in order.
loadbalance::Frame rangesFrame(const std::vector<Tile>& tiles, int parts) {
  loadbalance::Frame f;
  f.columns = false;
  f.tiles = tiles;
  for (std::size_t i = 0; i < f.tiles.size(); ++i) {
    f.tiles[i].begin = int(i) * parts;
    f.tiles[i].end = int(i + 1) * parts;
  }
  f.length = int(f.tiles.size()) * parts;
  return f;
}

std::vector<int> splitOf(const loadbalance::Frame& f, int parts, loadbalance::BalancerId balancer) {
  if (f.length == 0) {
    return std::vector<int>(std::size_t(parts) + 1, 0);
  }
  return loadbalance::makeBalancer(balancer)->split(f, parts);
}

// Each part's share of `f` split at `bounds` (its windows `windowPixels` each).
std::vector<Share> sharesOf(const loadbalance::Frame& f, const std::vector<int>& bounds, double windowPixels) {
  std::vector<Share> out(bounds.size() - 1);
  for (std::size_t k = 0; k + 1 < bounds.size(); ++k) {
    out[k].windowPixels = windowPixels;
    for (const Tile& t : f.tiles) {
      out[k].triangles += loadbalance::drawnOf(t, bounds[k], bounds[k + 1], f.columns);
      out[k].pixels += pixelsIn(t, bounds[k], bounds[k + 1]);
    }
  }
  return out;
}

// Appends `plan`'s events (ranks numbered within a group) to `traces`, rank r of the plan being ranks[r].
void append(std::vector<Trace>& traces, const std::vector<Trace>& plan, const std::vector<int>& ranks) {
  for (std::size_t r = 0; r < plan.size(); ++r) {
    Trace& t = traces[std::size_t(ranks[r])];
    const std::size_t from = t.events.size();
    t.events.insert(t.events.end(), plan[r].events.begin(), plan[r].events.end());
    mapPeers(t, from, ranks);
  }
}

std::unique_ptr<Compositor> compositorFor(const Scenario& s, int ranks, const CompositorOptions& co) {
  const CompositorId id = s.compositor ? *s.compositor : parseCompositor(autoChoice(ranks, 0, co)).value();
  if (id == CompositorId::radixK && !s.radices.empty()) {
    return makeRadixKCompositor(co, s.radices);
  }
  return makeCompositor(id, co);
}

CompositorOptions optionsFor(const Scenario& s, const RenderRates& rates, int width, int height, double coverage,
                             bool depth) {
  CompositorOptions co;
  co.model.assembleNsPerByte = rates.assembleNsPerByte;
  co.link = s.link;
  co.model.width = std::max(width, 1);
  co.model.height = height;
  co.model.coverage = coverage;
  co.model.depth = depth;
  co.rootDepth = false; // as the runs: rank 0 writes colour only
  co.model.codecRatio = s.codec.ratio;
  co.model.encodeMsPerMB = s.codec.encodeMsPerMB;
  co.model.decodeMsPerMB = s.codec.decodeMsPerMB;
  return co;
}

std::vector<int> iota(int first, int count) {
  std::vector<int> out(std::size_t(std::max(count, 0)));
  std::iota(out.begin(), out.end(), first);
  return out;
}

// Least squares of y on the columns of x picked by `use` (normal equations, 3 x 3 at most).
std::optional<std::array<double, 3>> solve(const std::vector<std::array<double, 3>>& x, const std::vector<double>& y,
                                           std::array<bool, 3> use) {
  std::vector<int> cols;
  for (int c = 0; c < 3; ++c) {
    if (use[std::size_t(c)]) {
      cols.push_back(c);
    }
  }
  const std::size_t n = cols.size();
  std::array<std::array<double, 4>, 3> m{};
  for (std::size_t i = 0; i < x.size(); ++i) {
    for (std::size_t a = 0; a < n; ++a) {
      for (std::size_t b = 0; b < n; ++b) {
        m[a][b] += x[i][std::size_t(cols[a])] * x[i][std::size_t(cols[b])];
      }
      m[a][3] += x[i][std::size_t(cols[a])] * y[i];
    }
  }
  // Gauss-Jordan with partial pivoting on the n x n system (augmented in column 3).
  for (std::size_t c = 0; c < n; ++c) {
    std::size_t pivot = c;
    for (std::size_t r = c + 1; r < n; ++r) {
      pivot = std::abs(m[r][c]) > std::abs(m[pivot][c]) ? r : pivot;
    }
    if (std::abs(m[pivot][c]) < 1e-300) {
      return std::nullopt;
    }
    std::swap(m[c], m[pivot]);
    for (std::size_t r = 0; r < n; ++r) {
      if (r != c) {
        const double k = m[r][c] / m[c][c];
        for (std::size_t q = c; q < 4; ++q) {
          m[r][q] -= k * m[c][q];
        }
      }
    }
  }
  std::array<double, 3> out{};
  for (std::size_t a = 0; a < n; ++a) {
    out[std::size_t(cols[a])] = m[a][3] / m[a][a];
  }
  return out;
}

// Of the non-negative least-squares fits of y on the subsets `subsets` of
// x's columns (those with at most as many terms as samples), the one with
// the least squared residual (the earlier on a tie); all 0 when none fits.
std::array<double, 3> bestFit(const std::vector<std::array<double, 3>>& x, const std::vector<double>& y,
                              std::initializer_list<std::array<bool, 3>> subsets) {
  std::array<double, 3> out{};
  double best = -1;
  for (const std::array<bool, 3> use : subsets) {
    const auto terms = std::size_t(use[0]) + std::size_t(use[1]) + std::size_t(use[2]);
    if (x.size() < terms) {
      continue; // too few samples to tell the terms apart
    }
    const auto c = solve(x, y, use);
    if (!c || (*c)[0] < 0 || (*c)[1] < 0 || (*c)[2] < 0) {
      continue;
    }
    double residual = 0;
    for (std::size_t i = 0; i < x.size(); ++i) {
      const double e = y[i] - ((*c)[0] * x[i][0] + (*c)[1] * x[i][1] + (*c)[2] * x[i][2]);
      residual += e * e;
    }
    if (best < 0 || residual < best * (1 - 1e-9)) {
      best = residual;
      out = *c;
    }
  }
  return out;
}

double median(std::vector<double> v) {
  std::nth_element(v.begin(), v.begin() + std::ptrdiff_t(v.size() / 2), v.end());
  return v[v.size() / 2];
}

} // namespace

double TraceFrame::triangles() const {
  return std::accumulate(tiles.begin(), tiles.end(), 0.0, [](double s, const Tile& t) { return s + t.triangles; });
}

double TraceFrame::pixels() const {
  return std::accumulate(tiles.begin(), tiles.end(), 0.0, [](double s, const Tile& t) { return s + t.pixels; });
}

RenderRates fitRates(const std::vector<TraceFrame>& frames) {
  RenderRates rates;
  if (frames.empty()) {
    return rates;
  }
  std::vector<double> selects, clears;
  std::vector<std::array<double, 3>> x;
  std::vector<double> y;
  for (const TraceFrame& f : frames) {
    const double window = double(f.width) * double(f.height);
    selects.push_back(f.selectMs);
    clears.push_back(window > 0 ? f.clearMs / window : 0.0);
    x.push_back({0.0, f.triangles(), f.pixels()});
    y.push_back(std::max(0.0, f.renderMs - f.clearMs));
  }
  rates.selectMs = median(selects);
  rates.msPerWindowPixel = median(clears);
  std::vector<double> assembly;
  for (const TraceFrame& f : frames) {
    if (f.assembleMs > 0 && f.width > 0 && f.height > 0) {
      assembly.push_back(1e6 * f.assembleMs / (4.0 * f.width * f.height)); // the final image: 4 bytes a pixel
    }
  }
  if (!assembly.empty()) {
    rates.assembleNsPerByte = median(assembly);
  }

  // Through 0 on triangles and footprint, or one of them.
  const std::array<double, 3> c =
      bestFit(x, y, {std::array{false, true, true}, std::array{false, true, false}, std::array{false, false, true}});
  rates.msPerTriangle = c[1];
  rates.msPerPixel = c[2];
  return rates;
}

RenderRates fitRates(const std::vector<RankSample>& samples) {
  RenderRates rates;
  if (samples.empty()) {
    return rates;
  }
  std::vector<double> selects;
  std::vector<std::array<double, 3>> x;
  std::vector<double> y;
  for (const RankSample& s : samples) {
    selects.push_back(s.selectMs);
    x.push_back({s.windowPixels, s.triangles, s.pixels});
    y.push_back(s.renderMs);
  }
  rates.selectMs = median(selects);
  const std::array<double, 3> c =
      bestFit(x, y,
              {std::array{true, true, true}, std::array{false, true, true}, std::array{true, true, false},
               std::array{false, true, false}, std::array{false, false, true}});
  rates.msPerWindowPixel = c[0];
  rates.msPerTriangle = c[1];
  rates.msPerPixel = c[2];
  return rates;
}

std::string describe(const Scenario& s) {
  std::string out = std::string(modeName(s.mode)) + " " + std::to_string(s.ranks);
  if (s.mode == Mode::Hybrid) {
    out += " (" + std::to_string(s.groups) + "x" + std::to_string(s.groups > 0 ? s.ranks / s.groups : 0) + ")";
  }
  if (composites(s.mode)) {
    out += " " + std::string(s.compositor ? compositorNames()[std::size_t(*s.compositor)] : "auto");
    if (!s.radices.empty()) {
      out += " " + describeRadices(s.radices);
    }
  }
  if (s.codec.name != "none") {
    out += " " + s.codec.name;
  }
  return out;
}

namespace {

// Each rank's share of `f` under `s` (the modes' splits, as the runs make them).
std::vector<Share> sharesFor(const TraceFrame& f, const Scenario& s) {
  const int n = s.ranks;
  const int w = f.width;
  const int h = f.height;
  const int parts = std::clamp(s.tileParts, 1, 64);
  const double frame = double(w) * double(h);
  std::vector<Share> shares;
  switch (s.mode) {
  case Mode::Single:
  case Mode::Auto: shares.push_back({frame, f.triangles(), f.pixels()}); break;
  case Mode::SortFirst: {
    const loadbalance::Frame columns = columnsFrame(f.tiles, w);
    const std::vector<int> bounds = splitOf(columns, n, s.balancer);
    shares = sharesOf(columns, bounds, 0);
    for (std::size_t k = 0; k < shares.size(); ++k) {
      shares[k].windowPixels = double(bounds[k + 1] - bounds[k]) * h;
    }
    break;
  }
  case Mode::SortLast: {
    const loadbalance::Frame ranges = rangesFrame(f.tiles, parts);
    shares = sharesOf(ranges, splitOf(ranges, n, s.balancer), frame);
    break;
  }
  case Mode::Hybrid: {
    const int size = n / s.groups;
    const loadbalance::Frame columns = columnsFrame(f.tiles, w);
    const std::vector<int> strips = splitOf(columns, s.groups, s.balancer);
    for (int g = 0; g < s.groups; ++g) {
      const int a = strips[std::size_t(g)], b = strips[std::size_t(g) + 1];
      std::vector<Tile> inStrip;
      for (const Tile& t : f.tiles) {
        if (s.groups == 1 || (t.begin < b && t.end > a)) {
          Tile part = t;
          part.pixels = s.groups == 1 ? t.pixels : pixelsIn(t, a, b);
          inStrip.push_back(part);
        }
      }
      const loadbalance::Frame ranges = rangesFrame(inStrip, parts);
      for (const Share& share : sharesOf(ranges, splitOf(ranges, size, s.balancer), double(b - a) * h)) {
        shares.push_back(share);
      }
    }
    break;
  }
  }
  return shares;
}

} // namespace

terrain::Result<Prediction> predict(const TraceFrame& f, const RenderRates& rates, const Scenario& s) {
  const int n = s.ranks;
  const int w = f.width;
  const int h = f.height;
  if (n < 1 || w < 1 || h < 1) {
    return terrain::fail("scaling model: " + std::to_string(n) + " ranks on a " + std::to_string(w) + "x" +
                         std::to_string(h) + " frame");
  }
  if (s.mode == Mode::Auto) {
    return terrain::fail("scaling model: auto is a run's setting, not a frame's mode");
  }
  if (s.mode == Mode::Single && n != 1) {
    return terrain::fail("scaling model: single runs on 1 rank, not " + std::to_string(n));
  }
  if (s.mode == Mode::Hybrid && (s.groups < 1 || s.groups > n || n % s.groups != 0)) {
    return terrain::fail("scaling model: " + std::to_string(s.groups) + " groups do not divide " + std::to_string(n) +
                         " ranks");
  }
  const int compositing = s.mode == Mode::Hybrid ? n / s.groups : n; // the ranks one compositor runs on
  if (composites(s.mode) && s.compositor == CompositorId::radixK && s.radices.empty() && compositing > 1) {
    // Radix-k's factors chosen on the whole frame (its ranks finish drawing
    // at different times), not on the compositing alone: each one tried.
    std::optional<Prediction> best;
    for (const std::vector<int>& factors : radixKFactorisations(compositing)) {
      Scenario with = s;
      with.radices = factors;
      auto p = predict(f, rates, with);
      if (!p) {
        return p;
      }
      if (!best || p->frameMs < best->frameMs) {
        best = *p;
      }
    }
    return *best;
  }
  std::vector<Trace> traces(static_cast<std::size_t>(n));
  for (int r = 0; r < n; ++r) {
    traces[std::size_t(r)].rank = r;
  }
  Prediction out;
  const std::vector<Share> shares = sharesFor(f, s);
  for (int r = 0; r < n; ++r) {
    const Share& share = shares[std::size_t(r)];
    const double render = rates.ms(share.windowPixels, share.triangles, share.pixels);
    traces[std::size_t(r)].compute("select", rates.selectMs);
    traces[std::size_t(r)].compute("draw", render);
    out.drawMs = std::max(out.drawMs, rates.selectMs + render);
  }
  // The compositing, as the run's stages do it.
  if (s.mode == Mode::SortFirst) {
    auto serial = makeSerialCompositor(optionsFor(s, rates, w, h, 1.0 / n, false));
    append(traces, serial->plan(n, 0, optionsFor(s, rates, w, h, 1.0 / n, false).model), iota(0, n));
    out.compositor = "serial";
  } else if (s.mode == Mode::SortLast) {
    const CompositorOptions co = optionsFor(s, rates, w, h, 1.0, true);
    auto compositor = compositorFor(s, n, co);
    append(traces, compositor->plan(n, 0, co.model), iota(0, n));
    out.compositor = std::string(compositor->name()) + (s.radices.empty() ? "" : " " + describeRadices(s.radices));
    out.radices = s.radices;
  } else if (s.mode == Mode::Hybrid) {
    const int size = n / s.groups;
    const CompositorOptions co = optionsFor(s, rates, w / s.groups, h, 1.0, true);
    auto compositor = compositorFor(s, size, co);
    out.compositor = std::string(compositor->name()) + (s.radices.empty() ? "" : " " + describeRadices(s.radices));
    out.radices = s.radices;
    for (int g = 0; g < s.groups; ++g) {
      append(traces, compositor->plan(size, 0, co.model), iota(g * size, size));
    }
    if (s.groups > 1) {
      std::vector<int> leaders;
      leaders.reserve(std::size_t(s.groups));
      for (int g = 0; g < s.groups; ++g) {
        leaders.push_back(g * size);
      }
      const CompositorOptions strips = optionsFor(s, rates, w, h, 1.0 / s.groups, false);
      append(traces, makeSerialCompositor(strips)->plan(s.groups, 0, strips.model), leaders);
    }
  }
  for (const Trace& t : traces) {
    out.bytesSent += double(t.bytesSent());
  }
  auto replayed = replay(traces, s.link);
  if (!replayed) {
    return terrain::fail("scaling model: " + replayed.error());
  }
  out.frameMs = replayed->frameMs;
  return out;
}

} // namespace parallel
