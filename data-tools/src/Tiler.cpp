#include <datatools/Tiler.h>

#include "LargeBuffer.h"
#include "Parallel.h"
#include <datatools/StoreWriter.h>
#include <datatools/VoidFill.h>
#include <terrain/GeoFrame.h>
#include <terrain/Process.h>
#include <terrain/TileCodec.h>
#include <terrain/TileGrid.h>

#include <cpl_conv.h>
#include <gdal.h>

#include <algorithm>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstring>
#include <ctime>
#include <fstream>
#include <future>
#include <limits>
#include <map>
#include <mutex>
#include <thread>

namespace datatools {

using terrain::fail;
using terrain::Result;
using terrain::TileGrid;
using terrain::TileKey;

namespace {

constexpr std::uint64_t kMiB = 1ull << 20;
// A square piece of one level: tiles x tiles tiles whose north-west tile is
// (level, tx0, ty0); n = tiles*T + 1 samples per side.
struct LevelRaster {
  int level = 0;
  int tx0 = 0;
  int ty0 = 0;
  int tiles = 1;
  int n = 0;
  LargeBuffer<float> raw;
  LargeBuffer<std::uint8_t> filled;

  float at(int col, int row) const { return raw[std::size_t(row) * n + col]; }
};

// Replicates the last sample that covers data into the padding, so that every
// sample equals the source at its clamped leaf position.
void padRaster(LevelRaster& r, const TileGrid& g, int T) {
  const auto vx = static_cast<int>(std::min<std::int64_t>(r.n, g.samplesX(r.level) - std::int64_t{r.tx0} * T));
  const auto vy = static_cast<int>(std::min<std::int64_t>(r.n, g.samplesY(r.level) - std::int64_t{r.ty0} * T));
  for (int j = 0; j < vy; ++j) {
    for (int i = vx; i < r.n; ++i) {
      r.raw[std::size_t(j) * r.n + i] = r.raw[std::size_t(j) * r.n + vx - 1];
      r.filled[std::size_t(j) * r.n + i] = r.filled[std::size_t(j) * r.n + vx - 1];
    }
  }
  for (int j = vy; j < r.n; ++j) {
    std::copy_n(r.raw.begin() + std::ptrdiff_t(vy - 1) * r.n, r.n, r.raw.begin() + std::ptrdiff_t(j) * r.n);
    std::copy_n(r.filled.begin() + std::ptrdiff_t(vy - 1) * r.n, r.n, r.filled.begin() + std::ptrdiff_t(j) * r.n);
  }
}

// The parent level: every second sample, into `p` (whose buffers are reused).
void reduce(const LevelRaster& c, int T, LevelRaster& p) {
  p.level = c.level - 1;
  p.tx0 = c.tx0 / 2;
  p.ty0 = c.ty0 / 2;
  p.tiles = c.tiles / 2;
  p.n = p.tiles * T + 1;
  p.raw.resize(std::size_t(p.n) * p.n);
  p.filled.resize(p.raw.size());
  for (int j = 0; j < p.n; ++j) {
    const std::size_t src = std::size_t(2 * j) * c.n;
    for (int i = 0; i < p.n; ++i) {
      p.raw[std::size_t(j) * p.n + i] = c.raw[src + 2 * i];
      p.filled[std::size_t(j) * p.n + i] = c.filled[src + 2 * i];
    }
  }
}

// What a parent needs to know of a child tile.
struct ChildInfo {
  bool exists = false;
  double error = 0;              // the child's geometric error, metres
  double errorPlusDeviation = 0; // the child's error + its deviation from the parent surface, metres
  float minHeight = 0;           // metres, over the full-resolution data of the child
  float maxHeight = 0;
};

struct TileOutput {
  terrain::TileEntry entry;
  std::vector<std::uint8_t> payload;
  ChildInfo asChild;
  std::string failure; // set when the tile could not be encoded
};

struct Context {
  const TileGrid& grid;
  const TilerOptions& options;
  const terrain::Manifest& description;
  StoreWriter& writer;
  std::vector<terrain::LevelStats>& stats;
  int threads;
};

// The largest |p[ox] - (base + ox * slope)| for ox in [from, to), at least
// `worst`: two samples at a time (SSE2), each term the same double
// operations as one at a time, so the largest is the same bit for bit.
inline double lineDeviation(const float* p, int from, int to, double base, double slope, double worst) {
  int ox = from;
#if defined(__SSE2__)
  if (to - from >= 4) {
    const __m128d b = _mm_set1_pd(base), s = _mm_set1_pd(slope), sign = _mm_set1_pd(-0.0), two = _mm_set1_pd(2.0);
    __m128d at = _mm_set_pd(double(ox + 1), double(ox)), best = _mm_set1_pd(worst);
    for (; ox + 1 < to; ox += 2) {
      const __m128d x = _mm_cvtps_pd(_mm_castsi128_ps(_mm_loadl_epi64(reinterpret_cast<const __m128i*>(p + ox))));
      const __m128d deviation = _mm_andnot_pd(sign, _mm_sub_pd(x, _mm_add_pd(b, _mm_mul_pd(at, s))));
      best = _mm_max_pd(deviation, best); // a NaN sample leaves best as it was, as std::max(best, NaN) does
      at = _mm_add_pd(at, two);
    }
    worst = std::max(_mm_cvtsd_f64(best), _mm_cvtsd_f64(_mm_unpackhi_pd(best, best)));
  }
#endif
  for (; ox < to; ++ox) {
    worst = std::max(worst, std::abs(double(p[ox]) - (base + ox * slope)));
  }
  return worst;
}

// The exact geometric error of tile `key` (whose samples are `samples`) per
// quadrant (TileKey::child order): the largest distance, in raw units,
// between the leaf samples under it and the surface it draws. The leaf
// triangulation refines every coarser one, so the largest distance between
// the two surfaces lies on a leaf sample. A sample on the line between two
// quadrants counts in both.
std::array<double, 4> exactError(const std::vector<float>& samples, const TileKey& key, const LevelRaster& leaf,
                                 const TileGrid& grid) {
  const int T = grid.tileSize;
  const auto step = static_cast<int>(grid.step(key.level));
  const std::int64_t x0 = grid.leafX(key) - std::int64_t{leaf.tx0} * T;
  const std::int64_t y0 = grid.leafY(key) - std::int64_t{leaf.ty0} * T;
  // Leaf samples of the tile that lie on the data.
  const auto nx = static_cast<int>(std::min<std::int64_t>(std::int64_t{T} * step, grid.width - 1 - grid.leafX(key)));
  const auto ny = static_cast<int>(std::min<std::int64_t>(std::int64_t{T} * step, grid.height - 1 - grid.leafY(key)));
  const double inv = 1.0 / step;
  std::array<double, 4> quadrant{};
  for (int y = 0; y <= ny; ++y) {
    const int cy = std::min(y / step, T - 1);
    const int oy = y - cy * step; // leaf rows below the cell's top edge
    // The row between the northern and southern quadrants counts in both.
    const bool onSplitRow = cy == T / 2 && oy == 0;
    const double v = oy * inv;
    const float* top = samples.data() + std::size_t(cy) * (T + 1);
    const float* bottom = top + (T + 1);
    const float* row = leaf.raw.data() + std::size_t(y0 + y) * leaf.n + x0;
    // The cells of [from, to) in this row: the largest deviation under them.
    auto cells = [&](int from, int to) {
      double worst = 0;
      for (int cx = from; cx * step <= nx && cx < to; ++cx) {
        const double a = top[cx], b = top[cx + 1], c = bottom[cx], d = bottom[cx + 1];
        const float* cell = row + std::ptrdiff_t(cx) * step;
        const int last = std::min(step, nx - cx * step); // inclusive: the shared edge is checked twice
        // Cells split along the NW-SE diagonal: left of it (u < v) lies
        // triangle (a, c, d), right of it (a, b, d).
        const double leftBase = a + v * (c - a), leftSlope = (d - c) * inv;
        const double rightBase = a + v * (d - b), rightSlope = (b - a) * inv;
        const int split = std::min(oy, last + 1);
        worst = lineDeviation(cell, split, last + 1, rightBase, rightSlope,
                              lineDeviation(cell, 0, split, leftBase, leftSlope, worst));
      }
      return worst;
    };
    const double west = cells(0, T / 2), east = cells(T / 2, T);
    const std::size_t q = cy < T / 2 ? 0 : 2; // the row's western quadrant
    quadrant[q] = std::max(quadrant[q], west);
    quadrant[q + 1] = std::max(quadrant[q + 1], east);
    if (onSplitRow) {
      quadrant[q - 2] = std::max(quadrant[q - 2], west);
      quadrant[q - 1] = std::max(quadrant[q - 1], east);
    }
  }
  return quadrant;
}

// The largest distance, in raw units, of a tile's vx x vy data samples (of
// `samples`, (T+1)^2) to its parent's surface, whose vertices are the even
// samples; each parent cell is split along its NW-SE diagonal.
double parentDeviation(const std::vector<float>& samples, int T, int vx, int vy) {
  // Even samples are the parent's own (no deviation); the others lie on a
  // parent edge (one odd index) or its cell's diagonal (both odd). Row by
  // row, the largest in a register.
  const std::size_t stride = std::size_t(T) + 1;
  double deviation = 0;
  for (int j = 0; j < vy; ++j) {
    const float* row = samples.data() + std::size_t(j) * stride;
    if ((j & 1) == 0) {
      for (int i = 1; i < vx; i += 2) {
        const double parent = 0.5 * (double(row[i - 1]) + double(row[i + 1]));
        deviation = std::max(deviation, std::abs(double(row[i]) - parent));
      }
      continue;
    }
    const float* up = row - stride;
    const float* down = row + stride;
    for (int i = 0; i < vx; ++i) {
      const double parent =
          (i & 1) != 0 ? 0.5 * (double(up[i - 1]) + double(down[i + 1])) : 0.5 * (double(up[i]) + double(down[i]));
      deviation = std::max(deviation, std::abs(double(row[i]) - parent));
    }
  }
  return deviation;
}

// Analyses and encodes tile (r.tx0+tx, r.ty0+ty). `child` gives what is known
// of a child tile (by its key's x and y at the level below); `leaf`, when
// given, holds the leaf samples under the tile.
TileOutput makeTile(const LevelRaster& r, int tx, int ty, const Context& ctx,
                    const std::function<const ChildInfo&(int, int)>& child, const LevelRaster* leaf) {
  const int T = ctx.grid.tileSize;
  const TileKey key{r.level, r.tx0 + tx, r.ty0 + ty};
  const int vx = ctx.grid.validX(key), vy = ctx.grid.validY(key);
  const int ox = tx * T, oy = ty * T;
  const double scale = std::abs(ctx.description.heightScale);

  // Reused per thread: a fresh 264 KB buffer per tile costs page faults.
  thread_local std::vector<float> samples;
  samples.resize(std::size_t(T + 1) * (T + 1));
  for (int j = 0; j <= T; ++j) {
    std::copy_n(r.raw.begin() + std::ptrdiff_t(oy + j) * r.n + ox, T + 1,
                samples.begin() + std::ptrdiff_t(j) * (T + 1));
  }
  float lo = std::numeric_limits<float>::infinity(), hi = -lo;
  std::uint32_t filled = 0;
  for (int j = 0; j < vy; ++j) {
    const float* row = samples.data() + std::size_t(j) * (T + 1);
    for (int i = 0; i < vx; ++i) {
      lo = std::min(lo, row[i]);
      hi = std::max(hi, row[i]);
      filled += r.filled[std::size_t(oy + j) * r.n + ox + i];
    }
  }
  const double deviation = r.level > 0 ? parentDeviation(samples, T, vx, vy) : 0;
  const auto toMetres = [&](float raw) {
    return static_cast<float>(raw * ctx.description.heightScale + ctx.description.heightOffset);
  };
  float minHeight = std::min(toMetres(lo), toMetres(hi));
  float maxHeight = std::max(toMetres(lo), toMetres(hi));
  double error = 0;
  std::array<double, 4> quadrant{};
  if (r.level < ctx.grid.leafLevel()) {
    // The children cover this tile's data at full resolution, quadrant q the
    // data of child q. Inside a block the leaf samples are at hand: the exact
    // error; above, the bound (the child's error plus its distance to this
    // tile's surface).
    if (leaf != nullptr) {
      quadrant = exactError(samples, key, *leaf, ctx.grid);
      for (double& q : quadrant) {
        q *= scale;
      }
    }
    // A height range from float bounds, widened by their rounding.
    auto range = [](float low, float high) {
      constexpr float kInf = std::numeric_limits<float>::infinity();
      return double(std::nextafter(high, kInf)) - double(std::nextafter(low, -kInf));
    };
    for (int c = 0; c < 4; ++c) {
      const TileKey ck = key.child(c);
      const ChildInfo& info = child(ck.x, ck.y);
      if (!info.exists) {
        // No data beyond the line to the neighbouring quadrant, which holds its samples.
        quadrant[c] = 0;
        continue;
      }
      if (leaf == nullptr) {
        quadrant[c] = info.errorPlusDeviation;
      }
      // Both surfaces lie within the child's height range, and a parent's
      // error is never below a child's (an exact parent error can be: a
      // coarser grid may miss a zig-zag its children draw).
      quadrant[c] = std::max(std::min(quadrant[c], range(info.minHeight, info.maxHeight)), info.error);
      minHeight = std::min(minHeight, info.minHeight);
      maxHeight = std::max(maxHeight, info.maxHeight);
    }
    for (const double q : quadrant) {
      error = std::max(error, q);
    }
  }
  TileOutput out;
  auto encoded = terrain::encodeTile(samples.data(), T + 1, T + 1, ctx.description.sampleType, ctx.options.codec);
  if (!encoded) {
    out.failure = "tile " + key.str() + ": " + encoded.error();
    return out;
  }
  out.payload = std::move(encoded->bytes);
  out.entry.key = key;
  out.entry.codec = ctx.options.codec;
  out.entry.checksum = encoded->checksum;
  out.entry.minHeight = minHeight;
  out.entry.maxHeight = maxHeight;
  out.entry.error = static_cast<float>(error);
  // Round the stored error up so that the float never understates the bound.
  if (static_cast<double>(out.entry.error) < error) {
    out.entry.error = std::nextafter(out.entry.error, std::numeric_limits<float>::infinity());
  }
  out.entry.filledVoids = filled;
  for (int q = 0; q < 4; ++q) {
    out.entry.quadrantError[std::size_t(q)] = terrain::quadrantErrorCode(quadrant[std::size_t(q)], out.entry.error);
  }
  // The parent sees the stored (rounded up) error, so its quadrant is never below it.
  const double stored = out.entry.error;
  out.asChild = ChildInfo{true, stored, stored + deviation * scale, minHeight, maxHeight};
  return out;
}

Result<void> emit(TileOutput& t, const Context& ctx) {
  terrain::LevelStats& s = ctx.stats[t.entry.key.level];
  if (s.tiles == 0) {
    s.minHeight = t.entry.minHeight;
    s.maxHeight = t.entry.maxHeight;
  }
  s.tiles += 1;
  s.storedBytes += t.payload.size();
  s.minHeight = std::min(s.minHeight, t.entry.minHeight);
  s.maxHeight = std::max(s.maxHeight, t.entry.maxHeight);
  s.maxError = std::max(s.maxError, t.entry.error);
  auto r = ctx.writer.append(t.entry, t.payload);
  t.payload = {};
  return r;
}

// Emits every existing tile of raster `r` in Z-order; returns what its parent
// needs of each local tile. `leaf`: the block's leaf samples, if at hand.
Result<std::vector<ChildInfo>> emitLevel(const LevelRaster& r, const std::vector<ChildInfo>& children,
                                         const Context& ctx, const LevelRaster* leaf) {
  std::vector<std::pair<std::uint64_t, int>> order;
  for (int ty = 0; ty < r.tiles; ++ty) {
    for (int tx = 0; tx < r.tiles; ++tx) {
      if (ctx.grid.contains({r.level, r.tx0 + tx, r.ty0 + ty})) {
        order.emplace_back(terrain::mortonCode(tx, ty), ty * r.tiles + tx);
      }
    }
  }
  std::sort(order.begin(), order.end());
  const int childTiles = r.tiles * 2;
  auto child = [&](int cx, int cy) -> const ChildInfo& {
    const int lx = cx - 2 * r.tx0, ly = cy - 2 * r.ty0;
    return children[std::size_t(ly) * childTiles + lx];
  };
  std::vector<TileOutput> outputs(order.size());
  parallelFor(order.size(), ctx.threads, [&](std::size_t k) {
    const int local = order[k].second;
    outputs[k] = makeTile(r, local % r.tiles, local / r.tiles, ctx, child, leaf);
  });
  std::vector<ChildInfo> info(std::size_t(r.tiles) * r.tiles);
  for (std::size_t k = 0; k < order.size(); ++k) {
    if (!outputs[k].failure.empty()) {
      return fail(outputs[k].failure);
    }
    info[order[k].second] = outputs[k].asChild;
    if (auto e = emit(outputs[k], ctx); !e) {
      return fail(e.error());
    }
  }
  return info;
}

struct BlockRoot {
  LevelRaster raster; // one tile
  ChildInfo info;
};

struct PlanInputs {
  int margin = 0;                    // void-fill margin (0: the source has no voids)
  bool mosaic = false;               // several inputs: a compositing scratch window
  std::uint64_t outputPerSample = 1; // encoded bytes per sample, at most
  int threads = 1;
  std::uint64_t base = 0; // resident already: libraries, GDAL and its cache, the source
};

// A block's window: raw + void flags, void-fill scratch (all void at
// worst), the mosaic's per-input scratch.
std::uint64_t windowBytes(const TileGrid& g, int blockLevel, const PlanInputs& in) {
  const std::int64_t side = std::int64_t{g.tileSize} << (g.leafLevel() - blockLevel);
  const std::int64_t wx = std::min<std::int64_t>(side + 1, g.width) + 2 * in.margin;
  const std::int64_t wy = std::min<std::int64_t>(side + 1, g.height) + 2 * in.margin;
  return std::uint64_t(wx) * wy * (5 + (in.margin > 0 ? kVoidFillBytesPerVoid : 0) + (in.mosaic ? 4 : 0));
}

// Peak memory of tiling with blocks at `blockLevel` (one window).
std::uint64_t plannedBytes(const TileGrid& g, int blockLevel, const PlanInputs& in) {
  const std::uint64_t T1 = std::uint64_t(g.tileSize) + 1, T2 = 2 * std::uint64_t(g.tileSize) + 1;
  const std::int64_t side = std::int64_t{g.tileSize} << (g.leafLevel() - blockLevel);
  const std::uint64_t window = windowBytes(g, blockLevel, in);
  const std::uint64_t pyramid = std::uint64_t(side + 1) * (side + 1) * 7; // raw + fill flags, all levels
  const std::uint64_t output = std::uint64_t(side + 1) * (side + 1) * in.outputPerSample; // one level's tiles
  // Kept block roots, the recursion above them, per-thread codec scratch.
  const std::uint64_t roots = std::uint64_t(g.tilesX(blockLevel)) * g.tilesY(blockLevel) * T1 * T1 * 5;
  const std::uint64_t upper = std::uint64_t(blockLevel) * (T2 * T2 + T1 * T1) * 5;
  const std::uint64_t scratch = std::uint64_t(in.threads + 1) * (T1 * T1 * 12 + 2 * kMiB);
  return in.base + window + pyramid + output + roots + upper + scratch;
}

std::string utcNow() {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

// Refuses a tile size, void radius or thread count out of range.
Result<void> checkOptions(const TilerOptions& options) {
  const int T = options.tileSize;
  if (T < 16 || T > 4096 || (T & (T - 1)) != 0) {
    return fail("tile size " + std::to_string(T) + " is not a power of two in [16, 4096]");
  }
  if (options.voidRadius < 1 || options.voidRadius > kMaxVoidRadius) {
    return fail("void radius " + std::to_string(options.voidRadius) + " is not in [1, " +
                std::to_string(kMaxVoidRadius) + "] samples");
  }
  if (options.threads < 1 || options.threads > kMaxThreads) {
    return fail("threads " + std::to_string(options.threads) + " is not in [1, " + std::to_string(kMaxThreads) + "]");
  }
  return {};
}

// The inputs as errors name them: "a + b + c".
std::string joinInputs(const std::vector<std::string>& inputs) {
  std::string inputList;
  for (const auto& in : inputs) {
    inputList += (inputList.empty() ? "" : " + ") + in;
  }
  return inputList;
}

// How the raster is cut into blocks.
struct BlockLayout {
  int level = 0;             // level of the block roots
  int side = 0;              // leaf samples per block side (cells)
  int tiles = 0;             // leaf tiles per block side
  std::vector<TileKey> keys; // the blocks, in Z-order
};

// The largest blocks that fit the budget, counting what the process already
// holds (measured, not guessed).
Result<BlockLayout> planBlocks(const TileGrid& grid, const TilerOptions& options, const terrain::Manifest& description,
                               int margin, bool mosaic) {
  PlanInputs plan;
  plan.margin = margin;
  plan.mosaic = mosaic;
  plan.outputPerSample = terrain::sampleBytes(description.sampleType); // compressed is rarely more
  plan.threads = options.threads;
  plan.base = terrain::residentBytes() + static_cast<std::uint64_t>(GDALGetCacheMax64());
  int blockLevel = -1;
  std::uint64_t smallest = std::numeric_limits<std::uint64_t>::max();
  for (int b = 0; b <= grid.leafLevel(); ++b) {
    const std::uint64_t need = plannedBytes(grid, b, plan);
    smallest = std::min(smallest, need);
    if (need <= options.memoryBytes) {
      blockLevel = b;
      break;
    }
  }
  if (blockLevel < 0) {
    return fail("memory budget of " + std::to_string(options.memoryBytes / kMiB) + " MiB is too small for " +
                std::to_string(grid.width) + "x" + std::to_string(grid.height) + " samples: it needs at least " +
                std::to_string(smallest / kMiB + 1) + " MiB (raise --memory, or lower --tile-size or --threads)");
  }
  BlockLayout layout;
  layout.level = blockLevel;
  layout.side = grid.tileSize << (grid.leafLevel() - blockLevel);
  layout.tiles = 1 << (grid.leafLevel() - blockLevel);
  std::vector<std::pair<std::uint64_t, TileKey>> blocks;
  for (int y = 0; y < grid.tilesY(blockLevel); ++y) {
    for (int x = 0; x < grid.tilesX(blockLevel); ++x) {
      blocks.emplace_back(terrain::mortonCode(x, y), TileKey{blockLevel, x, y});
    }
  }
  std::sort(blocks.begin(), blocks.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  for (const auto& b : blocks) {
    layout.keys.push_back(b.second);
  }
  return layout;
}

// What the blocks read: the source, named for errors, with its void filling.
struct BlockInput {
  const DemSource& source;
  const std::string& names; // the inputs, "a + b"
  int margin;               // samples read around a block for void filling (0: the source has no voids)
  bool integer;             // integer samples: filled values are rounded
};

// A block's window as read: its samples and their void flags.
struct WindowBuffers {
  LargeBuffer<float> window;
  LargeBuffer<std::uint8_t> voids;
};

// Buffers reused from block to block: fresh pages cost more than the work.
struct BlockBuffers {
  WindowBuffers window;             // the next block's, once this one's leaf samples are copied out
  std::vector<LevelRaster> pyramid; // one raster per level
};

using BlockRoots = std::map<std::pair<int, int>, BlockRoot>; // by block x, y

// Leaf samples [x0, dataX1] x [y0, dataY1] of a block, and the window read
// around them: ww x wh samples from (wx0, wy0).
struct BlockWindow {
  std::int64_t x0 = 0, y0 = 0;
  std::int64_t dataX1 = 0, dataY1 = 0;
  int wx0 = 0, wy0 = 0;
  int ww = 0, wh = 0;
};

// Where block `block`'s leaf samples and its window lie.
BlockWindow blockWindow(const TileGrid& grid, TileKey block, int blockSide, int margin) {
  BlockWindow w;
  w.x0 = std::int64_t{block.x} * blockSide;
  w.y0 = std::int64_t{block.y} * blockSide;
  w.dataX1 = std::min<std::int64_t>(w.x0 + blockSide, grid.width - 1);
  w.dataY1 = std::min<std::int64_t>(w.y0 + blockSide, grid.height - 1);
  w.wx0 = static_cast<int>(std::max<std::int64_t>(0, w.x0 - margin));
  w.wy0 = static_cast<int>(std::max<std::int64_t>(0, w.y0 - margin));
  const auto wx1 = static_cast<int>(std::min<std::int64_t>(grid.width - 1, w.dataX1 + margin));
  const auto wy1 = static_cast<int>(std::min<std::int64_t>(grid.height - 1, w.dataY1 + margin));
  w.ww = wx1 - w.wx0 + 1;
  w.wh = wy1 - w.wy0 + 1;
  return w;
}

// Reads block `bi`'s window into buf.window and fills its voids; then
// buf.voids[i] is 1 where the value was filled, else 0.
Result<void> readBlockWindow(const BlockInput& in, const BlockWindow& w, std::size_t bi, std::size_t blocks,
                             const TilerOptions& options, const Progress& progress, WindowBuffers& buf) {
  buf.window.resize(std::size_t(w.ww) * w.wh);
  buf.voids.resize(buf.window.size());
  if (auto r = in.source.read(w.wx0, w.wy0, w.ww, w.wh, buf.window.data(), buf.voids.data()); !r) {
    return fail(r.error());
  }
  // With several blocks, one pass only: its result at a sample depends on
  // the samples within the radius, which the margin holds, so blocks
  // agree on their shared borders. Voids one pass cannot close are refused.
  const bool oneBlock = blocks == 1;
  const VoidFillProgress onPass = [&](int pass, std::uint64_t left) {
    if (progress) {
      progress(double(bi) / double(blocks + 1), "block " + std::to_string(bi + 1) + "/" + std::to_string(blocks) +
                                                    ": filling " + std::to_string(left) + " voids, pass " +
                                                    std::to_string(pass));
    }
  };
  const VoidFillResult fill = fillVoids(buf.window.data(), buf.voids.data(), w.ww, w.wh, options.voidRadius, in.integer,
                                        oneBlock ? 0 : 1, onPass);
  if (!fill.complete) {
    if (oneBlock) {
      return fail(in.names + ": the input holds no valid sample (all void): nothing to tile");
    }
    for (const std::uint32_t i : fill.unfilled) {
      const std::int64_t x = w.wx0 + std::int64_t(i % std::uint32_t(w.ww)),
                         y = w.wy0 + std::int64_t(i / std::uint32_t(w.ww));
      if (x >= w.x0 && x <= w.dataX1 && y >= w.y0 && y <= w.dataY1) {
        return fail(in.names + ": the void at sample " + std::to_string(x) + ", " + std::to_string(y) +
                    " is more than --void-radius " + std::to_string(options.voidRadius) +
                    " samples from any valid one; at this --memory the raster is tiled in " + std::to_string(blocks) +
                    " blocks, which can only fill such voids consistently within the radius "
                    "(raise --void-radius, or --memory to tile in one block)");
      }
    }
  }
  for (std::size_t i = 0; i < buf.window.size(); ++i) {
    buf.voids[i] = buf.voids[i] != 0 ? 1 : 0; // 1: the value was filled
  }
  return {};
}

// Copies block `block`'s leaf samples from the window into the leaf raster;
// returns the filled voids among the samples the block owns.
std::uint64_t copyLeafSamples(const BlockWindow& w, const TileGrid& grid, const BlockLayout& layout, TileKey block,
                              const WindowBuffers& buf, std::vector<LevelRaster>& pyramid) {
  LevelRaster& leaf = pyramid[grid.leafLevel()];
  leaf.level = grid.leafLevel();
  leaf.tx0 = block.x * layout.tiles;
  leaf.ty0 = block.y * layout.tiles;
  leaf.tiles = layout.tiles;
  leaf.n = layout.side + 1;
  leaf.raw.resize(std::size_t(leaf.n) * leaf.n); // every sample is written below
  leaf.filled.resize(leaf.raw.size());
  std::uint64_t filled = 0;
  for (std::int64_t y = w.y0; y <= w.dataY1; ++y) {
    const std::size_t src = std::size_t(y - w.wy0) * w.ww + std::size_t(w.x0 - w.wx0);
    const std::size_t dst = std::size_t(y - w.y0) * leaf.n;
    std::copy_n(buf.window.begin() + std::ptrdiff_t(src), w.dataX1 - w.x0 + 1, leaf.raw.begin() + std::ptrdiff_t(dst));
    std::copy_n(buf.voids.begin() + std::ptrdiff_t(src), w.dataX1 - w.x0 + 1,
                leaf.filled.begin() + std::ptrdiff_t(dst));
    // Count each sample once although blocks share their borders.
    const bool ownRow = y < w.y0 + layout.side || y == grid.height - 1;
    for (std::int64_t x = w.x0; x <= w.dataX1 && ownRow; ++x) {
      const bool ownColumn = x < w.x0 + layout.side || x == grid.width - 1;
      filled += ownColumn ? buf.voids[src + std::size_t(x - w.x0)] : 0;
    }
  }
  return filled;
}

// Emits a block's levels, from its leaf raster (in `pyramid`) up to its root
// at `blockLevel`; returns the root.
Result<BlockRoot> emitBlock(std::vector<LevelRaster>& pyramid, int blockLevel, const Context& ctx) {
  const TileGrid& grid = ctx.grid;
  LevelRaster& leaf = pyramid[grid.leafLevel()];
  padRaster(leaf, grid, grid.tileSize);
  auto info = emitLevel(leaf, {}, ctx, nullptr);
  if (!info) {
    return fail(info.error());
  }
  for (int l = grid.leafLevel() - 1; l >= blockLevel; --l) {
    reduce(pyramid[l + 1], grid.tileSize, pyramid[l]);
    auto next = emitLevel(pyramid[l], *info, ctx, &leaf);
    if (!next) {
      return fail(next.error());
    }
    info = std::move(next);
  }
  return BlockRoot{pyramid[blockLevel], (*info)[0]};
}

// Tiles every block in Z-order, keeping each block's root in `roots`;
// returns the filled voids. Once a block's leaf samples are copied out of
// the window, the next block's window is read into it (and its voids
// filled) on a thread of its own while the block is tiled: the memory the
// plan counted, one window, the store the same.
Result<std::uint64_t> tileBlocks(const BlockInput& in, const BlockLayout& layout, const Context& ctx,
                                 const Progress& progress, BlockBuffers& buf, BlockRoots& roots) {
  const std::size_t blocks = layout.keys.size();
  auto windowOf = [&](std::size_t bi) { return blockWindow(ctx.grid, layout.keys[bi], layout.side, in.margin); };
  // The read ahead reports its void filling on the same progress line, one
  // caller at a time.
  std::mutex progressMutex;
  const Progress shared = !progress ? Progress{} : [&](double fraction, const std::string& stage) {
    const std::lock_guard<std::mutex> lock(progressMutex);
    progress(fraction, stage);
  };
  if (auto r = readBlockWindow(in, windowOf(0), 0, blocks, ctx.options, shared, buf.window); !r) {
    return fail(r.error());
  }
  std::uint64_t filledTotal = 0;
  for (std::size_t bi = 0; bi < blocks; ++bi) {
    if (shared) {
      shared(double(bi) / double(blocks + 1), "block " + std::to_string(bi + 1) + "/" + std::to_string(blocks));
    }
    const TileKey block = layout.keys[bi];
    filledTotal += copyLeafSamples(windowOf(bi), ctx.grid, layout, block, buf.window, buf.pyramid);
    std::future<Result<void>> ahead;
    if (bi + 1 < blocks) {
      ahead = std::async(std::launch::async, [&, bi] {
        return readBlockWindow(in, windowOf(bi + 1), bi + 1, blocks, ctx.options, shared, buf.window);
      });
    }
    auto root = emitBlock(buf.pyramid, layout.level, ctx);
    if (!root) {
      return fail(root.error()); // (the read ahead is waited for as `ahead` goes)
    }
    roots[{block.x, block.y}] = std::move(*root);
    if (ahead.valid()) {
      if (auto read = ahead.get(); !read) {
        return fail(read.error());
      }
    }
  }
  return filledTotal;
}

// Tile `key`, at or above the block level, with what its parent needs: a
// block root (taken from `roots`), or reduced from its children, which are
// combined first, and emitted.
Result<BlockRoot> combine(TileKey key, int blockLevel, BlockRoots& roots, const Context& ctx) {
  if (key.level == blockLevel) {
    auto it = roots.find({key.x, key.y});
    BlockRoot root = std::move(it->second);
    roots.erase(it);
    return root;
  }
  const TileGrid& grid = ctx.grid;
  const int T = grid.tileSize;
  LevelRaster children;
  children.level = key.level + 1;
  children.tx0 = 2 * key.x;
  children.ty0 = 2 * key.y;
  children.tiles = 2;
  children.n = 2 * T + 1;
  children.raw.assign(std::size_t(children.n) * children.n, 0.0f);
  children.filled.assign(children.raw.size(), 0);
  std::vector<ChildInfo> childInfo(4);
  for (int c = 0; c < 4; ++c) {
    const TileKey child = key.child(c);
    if (!grid.contains(child)) {
      continue;
    }
    auto sub = combine(child, blockLevel, roots, ctx);
    if (!sub) {
      return sub;
    }
    childInfo[c] = sub->info;
    const int ox = (c & 1) * T, oy = (c >> 1) * T;
    for (int j = 0; j <= T; ++j) {
      for (int i = 0; i <= T; ++i) {
        children.raw[std::size_t(oy + j) * children.n + ox + i] = sub->raster.at(i, j);
        children.filled[std::size_t(oy + j) * children.n + ox + i] =
            sub->raster.filled[std::size_t(j) * sub->raster.n + i];
      }
    }
  }
  padRaster(children, grid, T);
  LevelRaster parent;
  reduce(children, T, parent);
  auto info = emitLevel(parent, childInfo, ctx, nullptr);
  if (!info) {
    return fail(info.error());
  }
  return BlockRoot{std::move(parent), (*info)[0]};
}

// Emits the levels above the blocks, from the block roots.
Result<void> emitUpperLevels(const BlockLayout& layout, BlockRoots& roots, const Context& ctx,
                             const Progress& progress) {
  if (progress) {
    progress(double(layout.keys.size()) / double(layout.keys.size() + 1), "upper levels");
  }
  if (layout.level > 0) {
    auto root = combine(TileKey{0, 0, 0}, layout.level, roots, ctx);
    if (!root) {
      return fail(root.error());
    }
  }
  return {};
}

// Metric bounds from a lattice of sample positions at the lowest and highest
// heights of the root (the whole data's): the extremes of x/y lie on the
// edges, of z at the centre or the corners, all on the lattice.
std::array<double, 6> metricBounds(const terrain::GeoFrame& frame, const TileGrid& grid,
                                   const terrain::LevelStats& root) {
  std::array<double, 6> bounds{std::numeric_limits<double>::infinity(),  std::numeric_limits<double>::infinity(),
                               std::numeric_limits<double>::infinity(),  -std::numeric_limits<double>::infinity(),
                               -std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity()};
  constexpr int kLattice = 64;
  for (int j = 0; j <= kLattice; ++j) {
    for (int i = 0; i <= kLattice; ++i) {
      for (const float h : {root.minHeight, root.maxHeight}) {
        const auto p =
            frame.toMetric((grid.width - 1) * double(i) / kLattice, (grid.height - 1) * double(j) / kLattice, h);
        for (int k = 0; k < 3; ++k) {
          bounds[k] = std::min(bounds[k], p[k]);
          bounds[k + 3] = std::max(bounds[k + 3], p[k]);
        }
      }
    }
  }
  return bounds;
}

// The store's manifest: the source's description, the tiling's parameters,
// and the level statistics, whose grid figures it fills in ctx.stats.
terrain::Manifest storeManifest(const Context& ctx, std::uint64_t filledVoids) {
  const TileGrid& grid = ctx.grid;
  std::vector<terrain::LevelStats>& stats = ctx.stats;
  terrain::Manifest m = ctx.description;
  m.generator = "parterra-tile " PARTERRA_VERSION;
  m.created = utcNow();
  m.codec = ctx.options.codec;
  m.tileSize = ctx.options.tileSize;
  m.levels = grid.levels;
  m.filledVoids = filledVoids;
  const terrain::GeoFrame frame(m);
  for (int l = 0; l < grid.levels; ++l) {
    stats[l].level = l;
    stats[l].step = grid.step(l);
    stats[l].samplesX = grid.samplesX(l);
    stats[l].samplesY = grid.samplesY(l);
    stats[l].tilesX = grid.tilesX(l);
    stats[l].tilesY = grid.tilesY(l);
    const auto spacing = frame.sampleSpacing(0.5 * (grid.width - 1), 0.5 * (grid.height - 1));
    stats[l].spacing = 0.5 * (spacing[0] + spacing[1]) * double(grid.step(l));
  }
  m.levelStats = stats;
  m.metricBounds = metricBounds(frame, grid, stats[0]);
  return m;
}

} // namespace

Result<TilerReport> buildStore(const std::vector<std::string>& inputs, const std::string& output,
                               const TilerOptions& options, const Progress& progress) {
  if (auto r = checkOptions(options); !r) {
    return fail(r.error());
  }
  // GDAL's block cache counts against the budget too.
  GDALSetCacheMax64(static_cast<GIntBig>(std::clamp<std::uint64_t>(options.memoryBytes / 16, 4 * kMiB, 64 * kMiB)));
  auto source = DemSource::open(inputs, options.source);
  if (!source) {
    return fail(source.error());
  }
  for (const std::string& w : source->warnings()) {
    if (options.warn) {
      options.warn(w);
    }
  }
  const std::string inputList = joinInputs(inputs);
  const terrain::Manifest& description = source->description();
  const int T = options.tileSize;
  TileGrid grid{T, TileGrid::levelsFor(source->width(), source->height(), T), source->width(), source->height()};
  const int margin = source->mayHaveVoids() ? options.voidRadius : 0;
  const auto layout = planBlocks(grid, options, description, margin, inputs.size() > 1);
  if (!layout) {
    return fail(layout.error());
  }

  auto writer = StoreWriter::create(output, options.force);
  if (!writer) {
    return fail(writer.error());
  }
  std::vector<terrain::LevelStats> stats(grid.levels);
  const Context ctx{grid, options, description, *writer, stats, options.threads};

  BlockRoots roots;
  BlockBuffers buffers;
  buffers.pyramid.resize(grid.levels);
  const bool integer = description.sampleType != terrain::SampleType::Float32;
  const BlockInput in{*source, inputList, margin, integer};
  const auto filledTotal = tileBlocks(in, *layout, ctx, progress, buffers, roots);
  if (!filledTotal) {
    return fail(filledTotal.error());
  }
  if (auto r = emitUpperLevels(*layout, roots, ctx, progress); !r) {
    return fail(r.error());
  }

  terrain::Manifest m = storeManifest(ctx, *filledTotal);
  const std::uint64_t packBytes = writer->packBytes();
  if (auto r = writer->finish(m); !r) {
    return fail(r.error());
  }
  if (progress) {
    progress(1.0, "done");
  }
  TilerReport report;
  report.manifest = std::move(m);
  report.blockLevel = layout->level;
  report.blockSide = layout->side;
  report.blocks = static_cast<int>(layout->keys.size());
  report.packBytes = packBytes;
  return report;
}

} // namespace datatools
