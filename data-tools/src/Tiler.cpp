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
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstring>
#include <ctime>
#include <fstream>
#include <limits>
#include <map>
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
    for (int cx = 0; cx * step <= nx && cx < T; ++cx) {
      const double a = top[cx], b = top[cx + 1], c = bottom[cx], d = bottom[cx + 1];
      const float* cell = row + std::ptrdiff_t(cx) * step;
      const int last = std::min(step, nx - cx * step); // inclusive: the shared edge is checked twice
      // Cells split along the NW-SE diagonal: left of it (u < v) lies
      // triangle (a, c, d), right of it (a, b, d).
      const double leftBase = a + v * (c - a), leftSlope = (d - c) * inv;
      const double rightBase = a + v * (d - b), rightSlope = (b - a) * inv;
      const int split = std::min(oy, last + 1);
      double worst = 0;
      for (int ox = 0; ox < split; ++ox) {
        worst = std::max(worst, std::abs(double(cell[ox]) - (leftBase + ox * leftSlope)));
      }
      for (int ox = split; ox <= last; ++ox) {
        worst = std::max(worst, std::abs(double(cell[ox]) - (rightBase + ox * rightSlope)));
      }
      const int q = (cy < T / 2 ? 0 : 2) + (cx < T / 2 ? 0 : 1);
      quadrant[std::size_t(q)] = std::max(quadrant[std::size_t(q)], worst);
      if (onSplitRow) {
        quadrant[std::size_t(q - 2)] = std::max(quadrant[std::size_t(q - 2)], worst);
      }
    }
  }
  return quadrant;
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
  double deviation = 0;
  for (int j = 0; j < vy; ++j) {
    const float* row = samples.data() + std::size_t(j) * (T + 1);
    for (int i = 0; i < vx; ++i) {
      lo = std::min(lo, row[i]);
      hi = std::max(hi, row[i]);
      filled += r.filled[std::size_t(oy + j) * r.n + ox + i];
    }
  }
  if (r.level > 0) {
    // Distance of every vertex to the parent surface, whose vertices are the
    // even samples; each parent cell is split along its NW-SE diagonal.
    auto s = [&](int i, int j) { return double(samples[std::size_t(j) * (T + 1) + i]); };
    for (int j = 0; j < vy; ++j) {
      for (int i = 0; i < vx; ++i) {
        const bool oddX = (i & 1) != 0, oddY = (j & 1) != 0;
        double parent = s(i, j);
        if (oddX && oddY) {
          parent = 0.5 * (s(i - 1, j - 1) + s(i + 1, j + 1));
        } else if (oddX) {
          parent = 0.5 * (s(i - 1, j) + s(i + 1, j));
        } else if (oddY) {
          parent = 0.5 * (s(i, j - 1) + s(i, j + 1));
        }
        deviation = std::max(deviation, std::abs(s(i, j) - parent));
      }
    }
  }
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

// Peak memory of tiling with blocks at `blockLevel`.
std::uint64_t plannedBytes(const TileGrid& g, int blockLevel, const PlanInputs& in) {
  const std::uint64_t T1 = std::uint64_t(g.tileSize) + 1, T2 = 2 * std::uint64_t(g.tileSize) + 1;
  const std::int64_t side = std::int64_t{g.tileSize} << (g.leafLevel() - blockLevel);
  const std::int64_t wx = std::min<std::int64_t>(side + 1, g.width) + 2 * in.margin;
  const std::int64_t wy = std::min<std::int64_t>(side + 1, g.height) + 2 * in.margin;
  // Window: raw + void flags, void-fill scratch (all void at worst), the
  // mosaic's per-input scratch.
  const std::uint64_t window =
      std::uint64_t(wx) * wy * (5 + (in.margin > 0 ? kVoidFillBytesPerVoid : 0) + (in.mosaic ? 4 : 0));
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

} // namespace

// NOLINTNEXTLINE(readability-function-size): over 120 lines, to split (doc/architecture.md)
Result<TilerReport> buildStore(const std::vector<std::string>& inputs, const std::string& output,
                               const TilerOptions& options, const Progress& progress) {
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
  // GDAL's block cache counts against the budget too.
  GDALSetCacheMax64(static_cast<GIntBig>(std::clamp<std::uint64_t>(options.memoryBytes / 16, 4 * kMiB, 64 * kMiB)));
  auto source = DemSource::open(inputs, options.source);
  if (!source) {
    return fail(source.error());
  }
  std::string inputList;
  for (const auto& in : inputs) {
    inputList += (inputList.empty() ? "" : " + ") + in;
  }
  const terrain::Manifest& description = source->description();
  TileGrid grid{T, TileGrid::levelsFor(source->width(), source->height(), T), source->width(), source->height()};
  const int margin = source->mayHaveVoids() ? options.voidRadius : 0;

  // The largest blocks that fit the budget, counting what the process
  // already holds (measured, not guessed).
  const int threads = options.threads;
  PlanInputs plan;
  plan.margin = margin;
  plan.mosaic = inputs.size() > 1;
  plan.outputPerSample = terrain::sampleBytes(description.sampleType); // compressed is rarely more
  plan.threads = threads;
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
  const int blockSide = T << (grid.leafLevel() - blockLevel);
  const int blockTiles = 1 << (grid.leafLevel() - blockLevel);

  auto writer = StoreWriter::create(output, options.force);
  if (!writer) {
    return fail(writer.error());
  }
  std::vector<terrain::LevelStats> stats(grid.levels);
  const Context ctx{grid, options, description, *writer, stats, threads};

  // Blocks in Z-order.
  std::vector<std::pair<std::uint64_t, TileKey>> blocks;
  for (int y = 0; y < grid.tilesY(blockLevel); ++y) {
    for (int x = 0; x < grid.tilesX(blockLevel); ++x) {
      blocks.emplace_back(terrain::mortonCode(x, y), TileKey{blockLevel, x, y});
    }
  }
  std::sort(blocks.begin(), blocks.end(), [](const auto& a, const auto& b) { return a.first < b.first; });

  std::map<std::pair<int, int>, BlockRoot> roots;
  // Buffers reused from block to block: fresh pages cost more than the work.
  LargeBuffer<float> window;
  LargeBuffer<std::uint8_t> voids;
  std::vector<LevelRaster> pyramid(grid.levels);
  std::uint64_t filledTotal = 0;
  const bool integer = description.sampleType != terrain::SampleType::Float32;
  for (std::size_t bi = 0; bi < blocks.size(); ++bi) {
    const TileKey block = blocks[bi].second;
    if (progress) {
      progress(double(bi) / double(blocks.size() + 1),
               "block " + std::to_string(bi + 1) + "/" + std::to_string(blocks.size()));
    }
    // Leaf samples of this block, and the window read around them.
    const std::int64_t x0 = std::int64_t{block.x} * blockSide, y0 = std::int64_t{block.y} * blockSide;
    const std::int64_t dataX1 = std::min<std::int64_t>(x0 + blockSide, grid.width - 1);
    const std::int64_t dataY1 = std::min<std::int64_t>(y0 + blockSide, grid.height - 1);
    const auto wx0 = static_cast<int>(std::max<std::int64_t>(0, x0 - margin));
    const auto wy0 = static_cast<int>(std::max<std::int64_t>(0, y0 - margin));
    const auto wx1 = static_cast<int>(std::min<std::int64_t>(grid.width - 1, dataX1 + margin));
    const auto wy1 = static_cast<int>(std::min<std::int64_t>(grid.height - 1, dataY1 + margin));
    const int ww = wx1 - wx0 + 1, wh = wy1 - wy0 + 1;
    LevelRaster& leaf = pyramid[grid.leafLevel()];
    {
      window.resize(std::size_t(ww) * wh);
      voids.resize(window.size());
      if (auto r = source->read(wx0, wy0, ww, wh, window.data(), voids.data()); !r) {
        return fail(r.error());
      }
      // With several blocks, one pass only: its result at a sample depends on
      // the samples within the radius, which the margin holds, so blocks
      // agree on their shared borders. Voids one pass cannot close are refused.
      const bool oneBlock = blocks.size() == 1;
      const VoidFillProgress onPass = [&](int pass, std::uint64_t left) {
        if (progress) {
          progress(double(bi) / double(blocks.size() + 1),
                   "block " + std::to_string(bi + 1) + "/" + std::to_string(blocks.size()) + ": filling " +
                       std::to_string(left) + " voids, pass " + std::to_string(pass));
        }
      };
      const VoidFillResult fill =
          fillVoids(window.data(), voids.data(), ww, wh, options.voidRadius, integer, oneBlock ? 0 : 1, onPass);
      if (!fill.complete) {
        if (oneBlock) {
          return fail(inputList + ": the input holds no valid sample (all void): nothing to tile");
        }
        for (const std::uint32_t i : fill.unfilled) {
          const std::int64_t x = wx0 + std::int64_t(i % std::uint32_t(ww)),
                             y = wy0 + std::int64_t(i / std::uint32_t(ww));
          if (x >= x0 && x <= dataX1 && y >= y0 && y <= dataY1) {
            return fail(inputList + ": the void at sample " + std::to_string(x) + ", " + std::to_string(y) +
                        " is more than --void-radius " + std::to_string(options.voidRadius) +
                        " samples from any valid one; at this --memory the raster is tiled in " +
                        std::to_string(blocks.size()) +
                        " blocks, which can only fill such voids consistently within the radius "
                        "(raise --void-radius, or --memory to tile in one block)");
          }
        }
      }
      for (std::size_t i = 0; i < window.size(); ++i) {
        voids[i] = voids[i] != 0 ? 1 : 0; // 1: the value was filled
      }
      leaf.level = grid.leafLevel();
      leaf.tx0 = block.x * blockTiles;
      leaf.ty0 = block.y * blockTiles;
      leaf.tiles = blockTiles;
      leaf.n = blockSide + 1;
      leaf.raw.resize(std::size_t(leaf.n) * leaf.n); // every sample is written below
      leaf.filled.resize(leaf.raw.size());
      for (std::int64_t y = y0; y <= dataY1; ++y) {
        const std::size_t src = std::size_t(y - wy0) * ww + std::size_t(x0 - wx0);
        const std::size_t dst = std::size_t(y - y0) * leaf.n;
        std::copy_n(window.begin() + std::ptrdiff_t(src), dataX1 - x0 + 1, leaf.raw.begin() + std::ptrdiff_t(dst));
        std::copy_n(voids.begin() + std::ptrdiff_t(src), dataX1 - x0 + 1, leaf.filled.begin() + std::ptrdiff_t(dst));
        // Count each sample once although blocks share their borders.
        const bool ownRow = y < y0 + blockSide || y == grid.height - 1;
        for (std::int64_t x = x0; x <= dataX1 && ownRow; ++x) {
          const bool ownColumn = x < x0 + blockSide || x == grid.width - 1;
          filledTotal += ownColumn ? voids[src + std::size_t(x - x0)] : 0;
        }
      }
    }
    padRaster(leaf, grid, T);
    auto info = emitLevel(leaf, {}, ctx, nullptr);
    if (!info) {
      return fail(info.error());
    }
    for (int l = grid.leafLevel() - 1; l >= blockLevel; --l) {
      reduce(pyramid[l + 1], T, pyramid[l]);
      auto next = emitLevel(pyramid[l], *info, ctx, &leaf);
      if (!next) {
        return fail(next.error());
      }
      info = std::move(next);
    }
    roots[{block.x, block.y}] = BlockRoot{pyramid[blockLevel], (*info)[0]};
  }

  // Levels above the blocks, from the block roots.
  std::function<Result<BlockRoot>(TileKey)> combine = [&](TileKey key) -> Result<BlockRoot> {
    if (key.level == blockLevel) {
      auto it = roots.find({key.x, key.y});
      BlockRoot root = std::move(it->second);
      roots.erase(it);
      return root;
    }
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
      auto sub = combine(child);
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
  };
  if (progress) {
    progress(double(blocks.size()) / double(blocks.size() + 1), "upper levels");
  }
  if (blockLevel > 0) {
    auto root = combine(TileKey{0, 0, 0});
    if (!root) {
      return fail(root.error());
    }
  }

  terrain::Manifest m = description;
  m.generator = "parterra-tile 0.1.0";
  m.created = utcNow();
  m.codec = options.codec;
  m.tileSize = T;
  m.levels = grid.levels;
  m.filledVoids = filledTotal;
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
  // Metric bounds from a lattice of sample positions at the lowest and
  // highest heights (the extremes of x/y lie on the edges, of z at the centre
  // or the corners, all on the lattice).
  std::array<double, 6> bounds{std::numeric_limits<double>::infinity(),  std::numeric_limits<double>::infinity(),
                               std::numeric_limits<double>::infinity(),  -std::numeric_limits<double>::infinity(),
                               -std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity()};
  constexpr int kLattice = 64;
  for (int j = 0; j <= kLattice; ++j) {
    for (int i = 0; i <= kLattice; ++i) {
      for (const float h : {stats[0].minHeight, stats[0].maxHeight}) { // the root's: the whole data's
        const auto p =
            frame.toMetric((grid.width - 1) * double(i) / kLattice, (grid.height - 1) * double(j) / kLattice, h);
        for (int k = 0; k < 3; ++k) {
          bounds[k] = std::min(bounds[k], p[k]);
          bounds[k + 3] = std::max(bounds[k + 3], p[k]);
        }
      }
    }
  }
  m.metricBounds = bounds;
  const std::uint64_t packBytes = writer->packBytes();
  if (auto r = writer->finish(m); !r) {
    return fail(r.error());
  }
  if (progress) {
    progress(1.0, "done");
  }
  TilerReport report;
  report.manifest = std::move(m);
  report.blockLevel = blockLevel;
  report.blockSide = blockSide;
  report.blocks = static_cast<int>(blocks.size());
  report.packBytes = packBytes;
  return report;
}

} // namespace datatools
