// Procedural DEM: hash-based gradient noise (quintic fade; no tables at all, gradients come from
// the hash bits), combined as
//   continent  very low frequency fBm (wavelength ~size/2): plains, basins, a few shallow seas
// + mountains  ridged multifractal (Musgrave, weight feedback) masked by low-frequency belts and
//              carved by long valleys
// + hills      fBm whose fine octaves fade on steep slopes (a cheap erosion look)
// with a light domain warp. Every sample is a pure function of (size, seed, refine, col, row), so the
// output does not depend on the thread count.
//
// Speed: the noise runs on 4 samples at once (GCC/Clang vector extensions; plain SSE2 on x86-64),
// and the smooth low-frequency fields (continent, warp, belts, valleys) are evaluated on a coarse
// grid of nodes every `lowStep` samples and interpolated with Catmull-Rom splines (C1: no creases
// in a hillshade). synthHeight() evaluates the very same nodes with the same out-of-line
// functions, so it matches the file bit for bit (every vector lane is computed independently).

#include <datatools/Synth.h>

#include <terrain/Process.h>

#include <cpl_conv.h>
#include <cpl_error.h>
#include <cpl_string.h>
#include <gdal.h>
#include <ogr_srs_api.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <exception>
#include <filesystem>
#include <mutex>
#include <string>
#include <system_error>
#include <thread>
#include <utility>
#include <vector>

namespace datatools {
namespace {

constexpr int kMaxOctaves = 24;
constexpr double kOriginX = 500000.0;
constexpr double kOriginY = 5300000.0;
constexpr int kEpsgUtm10N = 32610;
constexpr int kMaxSize = kMaxSynthSize;

// ---------------------------------------------------------------------------------------------
// 4-lane vectors.

typedef float F4 __attribute__((vector_size(16)));
typedef std::int32_t I4 __attribute__((vector_size(16)));
typedef std::uint32_t U4 __attribute__((vector_size(16)));

inline F4 splat(float v) { return F4{v, v, v, v}; }
inline F4 toF4(I4 v) { return __builtin_convertvector(v, F4); }
inline F4 select(I4 mask, F4 a, F4 b) { // mask lanes are all ones or all zeros
  return reinterpret_cast<F4>((mask & reinterpret_cast<I4>(a)) | (~mask & reinterpret_cast<I4>(b)));
}
inline F4 vmin(F4 a, F4 b) { return select(a < b, a, b); }
inline F4 vmax(F4 a, F4 b) { return select(a > b, a, b); }
inline F4 vabs(F4 a) { return reinterpret_cast<F4>(reinterpret_cast<I4>(a) & 0x7FFFFFFF); }
inline F4 vclamp01(F4 a) { return vmin(vmax(a, splat(0.0f)), splat(1.0f)); }
inline I4 vfloor(F4 v) {
  const I4 i = __builtin_convertvector(v, I4); // truncates
  return i + (v < toF4(i));                    // true lanes are -1
}
inline bool anyLane(I4 mask) { return (mask[0] | mask[1] | mask[2] | mask[3]) != 0; }

// ---------------------------------------------------------------------------------------------
// Noise primitives.

std::uint64_t splitMix64(std::uint64_t z) {
  z += 0x9E3779B97F4A7C15ull;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

constexpr std::uint32_t kHashX = 0x8DA6B343u;
constexpr std::uint32_t kHashY = 0xD8163841u;

struct G4 {
  F4 x;
  F4 y;
};

// Gradient of lattice point (x, y), a pseudo-random vector in [-1, 1]^2 made from the hash bits.
// hx = x * kHashX and hy = y * kHashY are passed in so that the corners share multiplications.
inline G4 gradient(U4 hx, U4 hy, std::uint32_t seed) {
  U4 h = hx ^ hy ^ seed;
  h ^= h >> 15;
  h *= 0x2C1B3C6Du;
  h ^= h >> 12;
  h *= 0x297A2D39u;
  h ^= h >> 15;
  constexpr float kToUnit = 1.0f / 2147483648.0f;
  return {toF4(reinterpret_cast<I4>(h & 0xFFFF0000u)) * kToUnit, toF4(reinterpret_cast<I4>(h << 16)) * kToUnit};
}

inline F4 fade(F4 t) { return t * t * t * (t * (t * 6.0f - 15.0f) + 10.0f); }

// Maps gradient noise (with gradients in the unit square) to roughly [-1, 1].
constexpr float kNoiseScale = 1.6f;

// The four corner gradients and offsets of the lattice cell holding (x, y).
struct Cell {
  F4 fx, fy;
  G4 g00, g10, g01, g11;
};

inline Cell cellAt(F4 x, F4 y, std::uint32_t seed) {
  const I4 ix = vfloor(x);
  const I4 iy = vfloor(y);
  Cell c;
  c.fx = x - toF4(ix);
  c.fy = y - toF4(iy);
  const U4 hx0 = reinterpret_cast<U4>(ix) * kHashX;
  const U4 hy0 = reinterpret_cast<U4>(iy) * kHashY;
  const U4 hx1 = hx0 + kHashX;
  const U4 hy1 = hy0 + kHashY;
  c.g00 = gradient(hx0, hy0, seed);
  c.g10 = gradient(hx1, hy0, seed);
  c.g01 = gradient(hx0, hy1, seed);
  c.g11 = gradient(hx1, hy1, seed);
  return c;
}

// 2D gradient noise, roughly in [-1, 1] (zero on lattice points).
inline F4 gradientNoise(F4 x, F4 y, std::uint32_t seed) {
  const Cell c = cellAt(x, y, seed);
  const F4 fx1 = c.fx - 1.0f;
  const F4 fy1 = c.fy - 1.0f;
  const F4 n00 = c.g00.x * c.fx + c.g00.y * c.fy;
  const F4 n10 = c.g10.x * fx1 + c.g10.y * c.fy;
  const F4 n01 = c.g01.x * c.fx + c.g01.y * fy1;
  const F4 n11 = c.g11.x * fx1 + c.g11.y * fy1;
  const F4 u = fade(c.fx);
  const F4 v = fade(c.fy);
  const F4 a = n00 + u * (n10 - n00);
  const F4 b = n01 + u * (n11 - n01);
  return (a + v * (b - a)) * kNoiseScale;
}

// Gradient noise with its analytic gradient (d/dx, d/dy in lattice units).
struct NoiseD {
  F4 value;
  F4 dx;
  F4 dy;
};

inline NoiseD gradientNoiseD(F4 x, F4 y, std::uint32_t seed) {
  const Cell c = cellAt(x, y, seed);
  const F4 fx1 = c.fx - 1.0f;
  const F4 fy1 = c.fy - 1.0f;
  const F4 n00 = c.g00.x * c.fx + c.g00.y * c.fy;
  const F4 n10 = c.g10.x * fx1 + c.g10.y * c.fy;
  const F4 n01 = c.g01.x * c.fx + c.g01.y * fy1;
  const F4 n11 = c.g11.x * fx1 + c.g11.y * fy1;
  const F4 u = fade(c.fx);
  const F4 v = fade(c.fy);
  const F4 du = 30.0f * c.fx * c.fx * fx1 * fx1;
  const F4 dv = 30.0f * c.fy * c.fy * fy1 * fy1;
  const F4 k1 = n10 - n00;
  const F4 k2 = n01 - n00;
  const F4 k3 = n00 - n10 - n01 + n11;
  const F4 uv = u * v;
  NoiseD r;
  r.value = (n00 + u * k1 + v * k2 + uv * k3) * kNoiseScale;
  r.dx = (c.g00.x + u * (c.g10.x - c.g00.x) + v * (c.g01.x - c.g00.x) + uv * (c.g00.x - c.g10.x - c.g01.x + c.g11.x) +
          du * (k1 + v * k3)) *
         kNoiseScale;
  r.dy = (c.g00.y + u * (c.g10.y - c.g00.y) + v * (c.g01.y - c.g00.y) + uv * (c.g00.y - c.g10.y - c.g01.y + c.g11.y) +
          dv * (k2 + u * k3)) *
         kNoiseScale;
  return r;
}

inline F4 smoothstep(float edge0, float edge1, F4 x) {
  const F4 t = vclamp01((x - edge0) * (1.0f / (edge1 - edge0)));
  return t * t * (3.0f - 2.0f * t);
}

// ---------------------------------------------------------------------------------------------
// Fractal layers. Octave k+1 samples the plane rotated by ~36.87 degrees and scaled by exactly 2
// relative to octave k (plus a small shift), which hides the lattice and decorrelates octaves.

constexpr float kRotA = 1.6f; // 2 * cos(theta)
constexpr float kRotB = 1.2f; // 2 * sin(theta)

struct Jacobian {
  float a00, a01, a10, a11; // d(lattice) / d(sample) of one octave
};

struct Layer {
  int octaves = 1;
  float frequency = 1.0f; // lattice cells per sample at the first octave (1 / wavelength)
  float gain = 0.5f;      // amplitude ratio between octaves
  float invNorm = 1.0f;   // 1 / sum of the octave amplitudes
  float offsetX = 0.0f;   // lattice offset of the first octave
  float offsetY = 0.0f;
  float erosion = 0.0f; // slope damping of finer octaves (erodedFbm only)
  std::array<std::uint32_t, kMaxOctaves> seeds{};
  std::array<Jacobian, kMaxOctaves> jacobians{};
};

inline void nextOctave(F4& px, F4& py) {
  const F4 nx = kRotA * px - kRotB * py + 7.31f;
  const F4 ny = kRotB * px + kRotA * py + 3.17f;
  px = nx;
  py = ny;
}

// Plain fBm, roughly in [-1, 1] (mostly within +-0.5).
inline F4 fbm(const Layer& layer, F4 x, F4 y) {
  F4 px = x * layer.frequency + layer.offsetX;
  F4 py = y * layer.frequency + layer.offsetY;
  F4 sum = splat(0.0f);
  float amplitude = 1.0f;
  for (int i = 0; i < layer.octaves; ++i) {
    sum += amplitude * gradientNoise(px, py, layer.seeds[i]);
    amplitude *= layer.gain;
    nextOctave(px, py);
  }
  return sum * layer.invNorm;
}

// fBm whose finer octaves fade where the coarser ones are steep (smooth slopes, detailed flats).
inline F4 erodedFbm(const Layer& layer, F4 x, F4 y) {
  F4 px = x * layer.frequency + layer.offsetX;
  F4 py = y * layer.frequency + layer.offsetY;
  F4 sum = splat(0.0f);
  F4 sx = splat(0.0f); // accumulated slope (normalised units per sample)
  F4 sy = splat(0.0f);
  float amplitude = 1.0f;
  for (int i = 0; i < layer.octaves; ++i) {
    const NoiseD n = gradientNoiseD(px, py, layer.seeds[i]);
    const Jacobian& j = layer.jacobians[i];
    const F4 damped = amplitude / (1.0f + layer.erosion * (sx * sx + sy * sy));
    sum += damped * n.value;
    sx += damped * (j.a00 * n.dx + j.a10 * n.dy);
    sy += damped * (j.a01 * n.dx + j.a11 * n.dy);
    amplitude *= layer.gain;
    nextOctave(px, py);
  }
  return sum * layer.invNorm;
}

// Musgrave's ridged multifractal: sharp crests; the weight feedback keeps valleys smooth. Once a
// lane's weight drops below 1e-4 it becomes 0 (nothing finer is added there), so stopping the
// loop when every lane is done does not change any lane. Result in [0, 1].
inline F4 ridged(const Layer& layer, F4 x, F4 y) {
  F4 px = x * layer.frequency + layer.offsetX;
  F4 py = y * layer.frequency + layer.offsetY;
  F4 sum = splat(0.0f);
  F4 weight = splat(1.0f);
  float amplitude = 1.0f;
  for (int i = 0; i < layer.octaves; ++i) {
    const F4 s = vmax(1.0f - vabs(gradientNoise(px, py, layer.seeds[i])), splat(0.0f));
    const F4 signal = s * s * weight;
    sum += signal * amplitude;
    weight = vmin(signal * 2.0f, splat(1.0f));
    const I4 alive = weight >= 1e-4f;
    weight = select(alive, weight, splat(0.0f));
    if (!anyLane(alive)) {
      break;
    }
    amplitude *= layer.gain;
    nextOctave(px, py);
  }
  return sum * layer.invNorm;
}

// ---------------------------------------------------------------------------------------------
// Parameters derived from the options once (synthHeight derives the same ones).

struct Params {
  // Low-frequency fields, sampled on the coarse node grid.
  Layer continent; // plains / basins / seas, wavelength ~size/2
  Layer warpX;     // domain warp
  Layer warpY;
  Layer belts;   // where the mountain ranges run (at warped coordinates)
  Layer valleys; // long valleys carved through everything (at warped coordinates)
  // Per-sample fields (at warped coordinates).
  Layer ridges;               // mountain ranges, down to ~2.5 samples
  Layer hills;                // rolling hills, down to ~4 samples
  float warpAmplitude = 0.0f; // samples
  int lowStep = 1;            // samples between nodes of the low-frequency grid (power of two)
};

int octavesBetween(double longestWavelength, double shortestWavelength) {
  if (!(longestWavelength > shortestWavelength)) {
    return 1;
  }
  const int n = 1 + static_cast<int>(std::floor(std::log2(longestWavelength / shortestWavelength)));
  return std::clamp(n, 1, kMaxOctaves);
}

double shortestWavelength(const Layer& layer) {
  return 1.0 / (static_cast<double>(layer.frequency) * std::pow(2.0, layer.octaves - 1));
}

// Slope damping of erodedFbm: 1 / (1 + kErosion * (slope / 30 m)^2), the slope measured against a
// nominal 30 m spacing (features are defined in samples, so the look does not depend on spacing).
constexpr double kErosion = 25.0;

// `erosionHeight`: metres per normalised unit used for the damping (0: none).
Layer makeLayer(std::uint64_t seed, std::uint64_t layerId, double wavelength, int octaves, double gain,
                double erosionHeight = 0.0) {
  Layer layer;
  layer.octaves = std::clamp(octaves, 1, kMaxOctaves);
  layer.frequency = static_cast<float>(1.0 / std::max(wavelength, 1.0));
  layer.gain = static_cast<float>(gain);
  double norm = 0.0;
  double amplitude = 1.0;
  Jacobian jac{layer.frequency, 0.0f, 0.0f, layer.frequency};
  for (int i = 0; i < layer.octaves; ++i) {
    norm += amplitude;
    amplitude *= static_cast<double>(layer.gain);
    layer.jacobians[i] = jac;
    jac = {kRotA * jac.a00 - kRotB * jac.a10, kRotA * jac.a01 - kRotB * jac.a11, kRotB * jac.a00 + kRotA * jac.a10,
           kRotB * jac.a01 + kRotA * jac.a11};
  }
  layer.invNorm = static_cast<float>(1.0 / norm);
  const double slopeScale = erosionHeight / norm / 30.0;
  layer.erosion = static_cast<float>(kErosion * slopeScale * slopeScale);
  const std::uint64_t base = splitMix64(seed ^ splitMix64(layerId * 0x632BE59BD9B4E019ull));
  for (int i = 0; i < kMaxOctaves; ++i) {
    layer.seeds[i] = static_cast<std::uint32_t>(splitMix64(base + static_cast<std::uint64_t>(i)) >> 32);
  }
  // Small offsets (in lattice cells) keep float coordinates precise.
  const std::uint64_t off = splitMix64(base ^ 0xA0761D6478BD642Full);
  layer.offsetX = static_cast<float>(off & 0xFFFu) / 256.0f + 0.5f; // [0.5, 16.5)
  layer.offsetY = static_cast<float>((off >> 12) & 0xFFFu) / 256.0f + 0.5f;
  return layer;
}

// Heights (metres).
constexpr float kBase = 300.0f;         // mean lowland height
constexpr float kContinent = 700.0f;    // continent relief
constexpr float kUplift = 800.0f;       // smooth uplift under the mountains
constexpr float kRidgeHeight = 2600.0f; // ridged relief
constexpr float kHillHeight = 600.0f;   // hill relief
constexpr double kSeaFloor = 55.0;      // seas and lakes never go below -kSeaFloor

Params makeParams(const SynthOptions& options) {
  // Features are laid out in "landscape samples"; with refine K one landscape sample spans K samples
  // and only the finest octaves (down to ~2.5 and ~4 samples) are new, so the DEM is the landscape
  // of a (size - 1) / K + 1 DEM with K times the resolution.
  const double k = static_cast<double>(std::max(options.refine, 1));
  const double half = std::max(1.0, (static_cast<double>(options.size) - 1.0) * 0.5 / k);
  // Ridges keep a fixed size in samples (main ridges ~256 samples) and mountain belts grow slowly
  // with the DEM (1536 samples, or size/8 on large DEMs), so a large DEM holds many ranges; the
  // continent layer spans the whole DEM (~size/2) and ridge detail goes down to ~2.5 samples.
  const double ridgeWavelength = std::min(half, 256.0);

  Params p;
  p.continent = makeLayer(options.seed, 1, k * half, std::max(3, octavesBetween(half, 1024.0)), 0.5);
  p.warpX = makeLayer(options.seed, 2, k * 2.0 * ridgeWavelength, 2, 0.5);
  p.warpY = makeLayer(options.seed, 3, k * 2.0 * ridgeWavelength, 2, 0.5);
  p.belts = makeLayer(options.seed, 4, k * std::min(half, std::max(1536.0, 0.25 * half)), 2, 0.5);
  p.valleys = makeLayer(options.seed, 5, k * std::min(2.0 * half, 1200.0), 3, 0.45);
  // With refine, the amplitudes stay normalised over all octaves, new ones included: ridged octaves
  // are never negative, so this keeps the landscape's mean (the existing octaves shrink by ~0.6 %);
  // normalising over the old octaves only was measured to move the shared samples further (rms 3.8
  // against 2.6 m).
  p.ridges = makeLayer(options.seed, 6, k * ridgeWavelength, octavesBetween(k * ridgeWavelength, 2.5), 0.5);
  p.hills = makeLayer(options.seed, 7, k * 0.5 * ridgeWavelength, octavesBetween(k * 0.5 * ridgeWavelength, 4.0), 0.5,
                      5.0 * kHillHeight * k);
  p.warpAmplitude = static_cast<float>(k * 0.2 * ridgeWavelength);

  // Node spacing of the low-frequency grid: >= 32 nodes per shortest low-frequency wavelength.
  const double shortestLow = std::min({shortestWavelength(p.continent), shortestWavelength(p.warpX),
                                       shortestWavelength(p.belts), shortestWavelength(p.valleys)});
  p.lowStep = 1;
  while (p.lowStep < 8 && 2.0 * p.lowStep * 32.0 <= shortestLow) {
    p.lowStep *= 2;
  }
  return p;
}

// The low-frequency fields at one point.
struct Low {
  float continent;
  float warpX;
  float warpY;
  float belt;
  float valley;
};

struct Low4 {
  F4 continent;
  F4 warpX;
  F4 warpY;
  F4 belt;
  F4 valley;
};

// Low-frequency fields at nodes (i0 .. i0+3, j) of the coarse grid (node (i, j) is at sample
// (i, j) * lowStep), written to out[0..3].
[[gnu::noinline]] void lowNodes(const Params& p, int i0, int j, Low* out) {
  const float step = static_cast<float>(p.lowStep);
  const F4 x =
      F4{static_cast<float>(i0), static_cast<float>(i0 + 1), static_cast<float>(i0 + 2), static_cast<float>(i0 + 3)} *
      step;
  const F4 y = splat(static_cast<float>(j) * step);
  const F4 continent = fbm(p.continent, x, y);
  const F4 warpX = fbm(p.warpX, x, y);
  const F4 warpY = fbm(p.warpY, x, y);
  const F4 qx = x + p.warpAmplitude * warpX;
  const F4 qy = y + p.warpAmplitude * warpY;
  const F4 belt = fbm(p.belts, qx, qy);
  const F4 valley = fbm(p.valleys, qx, qy);
  for (int k = 0; k < 4; ++k) {
    out[k] = {continent[k], warpX[k], warpY[k], belt[k], valley[k]};
  }
}

// Position of coordinate v on the node grid: the node at or before v and Catmull-Rom weights of
// nodes node-1 .. node+2.
struct GridPos {
  int node;
  std::array<float, 4> weights;
};

[[gnu::noinline]] GridPos gridPos(double v, int step) {
  GridPos g;
  const double s = std::floor(v / static_cast<double>(step));
  g.node = static_cast<int>(s);
  const float t = static_cast<float>((v - s * static_cast<double>(step)) / static_cast<double>(step));
  const float t2 = t * t;
  const float t3 = t2 * t;
  g.weights = {0.5f * (-t3 + 2.0f * t2 - t), 0.5f * (3.0f * t3 - 5.0f * t2 + 2.0f), 0.5f * (-3.0f * t3 + 4.0f * t2 + t),
               0.5f * (t3 - t2)};
  return g;
}

// sum_k w[k] * v[k], in this order (shared by both paths, so the rounding is identical).
[[gnu::noinline]] Low blend(const Low& a, const Low& b, const Low& c, const Low& d, const std::array<float, 4>& w) {
  Low r;
  r.continent = w[0] * a.continent + w[1] * b.continent + w[2] * c.continent + w[3] * d.continent;
  r.warpX = w[0] * a.warpX + w[1] * b.warpX + w[2] * c.warpX + w[3] * d.warpX;
  r.warpY = w[0] * a.warpY + w[1] * b.warpY + w[2] * c.warpY + w[3] * d.warpY;
  r.belt = w[0] * a.belt + w[1] * b.belt + w[2] * c.belt + w[3] * d.belt;
  r.valley = w[0] * a.valley + w[1] * b.valley + w[2] * c.valley + w[3] * d.valley;
  return r;
}

Low4 pack(const Low* lanes) {
  Low4 r;
  for (int k = 0; k < 4; ++k) {
    r.continent[k] = lanes[k].continent;
    r.warpX[k] = lanes[k].warpX;
    r.warpY[k] = lanes[k].warpY;
    r.belt[k] = lanes[k].belt;
    r.valley[k] = lanes[k].valley;
  }
  return r;
}

// Heights (metres, before rounding) at 4 samples given the interpolated low-frequency fields.
[[gnu::noinline]] void heights(const Params& p, const Low4& low, F4 x, F4 y, double* out) {
  const F4 qx = x + p.warpAmplitude * low.warpX;
  const F4 qy = y + p.warpAmplitude * low.warpY;
  const F4 mountains = smoothstep(-0.35f, 0.45f, 1.2f * low.continent + 0.5f * low.belt);
  const I4 hasMountains = mountains > 1e-4f;
  const F4 ridge = anyLane(hasMountains) ? select(hasMountains, ridged(p.ridges, qx, qy), splat(0.0f)) : splat(0.0f);
  const F4 hill = erodedFbm(p.hills, qx, qy);
  const F4 carve = 0.4f + 0.6f * smoothstep(0.0f, 0.08f, vabs(low.valley));
  const F4 h = kBase + kContinent * low.continent + carve * mountains * (kUplift + kRidgeHeight * ridge) +
               (1.0f - 0.6f * mountains) * kHillHeight * hill * (0.5f + 0.5f * carve);
  for (int k = 0; k < 4; ++k) {
    double v = static_cast<double>(h[k]);
    if (v < 0.0) {
      v = -kSeaFloor * (1.0 - std::exp(v / kSeaFloor)); // shallow seas and lakes
    }
    out[k] = v;
  }
}

inline std::int16_t toSample(double h) {
  return static_cast<std::int16_t>(std::lround(std::clamp(h, -32768.0, 32767.0)));
}

// Scratch buffers of one worker.
struct StripScratch {
  std::vector<Low> nodes;
  std::vector<Low> columns;
  std::vector<GridPos> columnPos; // gridPos of every column (the same for every row)
};

// Generates rows [row0, row0 + rows) of a size x size DEM into out (row-major, `size` per row).
void generateStrip(const Params& p, int size, int row0, int rows, std::int16_t* out, StripScratch& scratch) {
  const int step = p.lowStep;
  std::vector<Low>& nodes = scratch.nodes;
  std::vector<Low>& columns = scratch.columns;
  if (scratch.columnPos.size() != static_cast<std::size_t>(size)) {
    scratch.columnPos.resize(static_cast<std::size_t>(size));
    for (int c = 0; c < size; ++c) {
      scratch.columnPos[static_cast<std::size_t>(c)] = gridPos(static_cast<double>(c), step);
    }
  }
  // Node columns -1 .. last + 2 (rounded up to whole groups of 4) and node rows around the strip.
  const int firstI = -1;
  const int nI = ((size - 1) / step + 4 + 3) / 4 * 4;
  const int firstJ = gridPos(static_cast<double>(row0), step).node - 1;
  const int nJ = gridPos(static_cast<double>(row0 + rows - 1), step).node + 2 - firstJ + 1;
  nodes.resize(static_cast<std::size_t>(nI) * static_cast<std::size_t>(nJ));
  for (int j = 0; j < nJ; ++j) {
    for (int i = 0; i < nI; i += 4) {
      lowNodes(p, firstI + i, firstJ + j, &nodes[static_cast<std::size_t>(j) * nI + i]);
    }
  }
  columns.resize(static_cast<std::size_t>(nI));
  std::array<Low, 4> lanes{};
  std::array<double, 4> h{};
  for (int r = 0; r < rows; ++r) {
    const int row = row0 + r;
    const GridPos gy = gridPos(static_cast<double>(row), step);
    const std::size_t j0 = static_cast<std::size_t>(gy.node - 1 - firstJ);
    for (int i = 0; i < nI; ++i) {
      columns[static_cast<std::size_t>(i)] = blend(nodes[j0 * nI + i], nodes[(j0 + 1) * nI + i],
                                                   nodes[(j0 + 2) * nI + i], nodes[(j0 + 3) * nI + i], gy.weights);
    }
    std::int16_t* line = out + static_cast<std::size_t>(r) * static_cast<std::size_t>(size);
    for (int c = 0; c < size; c += 4) {
      F4 x{};
      for (int k = 0; k < 4; ++k) {
        const int col = std::min(c + k, size - 1); // lanes past the edge repeat the last column
        const GridPos& gx = scratch.columnPos[static_cast<std::size_t>(col)];
        const std::size_t i0 = static_cast<std::size_t>(gx.node - 1 - firstI);
        lanes[static_cast<std::size_t>(k)] =
            blend(columns[i0], columns[i0 + 1], columns[i0 + 2], columns[i0 + 3], gx.weights);
        x[k] = static_cast<float>(col);
      }
      heights(p, pack(lanes.data()), x, splat(static_cast<float>(row)), h.data());
      const int n = std::min(4, size - c);
      for (int k = 0; k < n; ++k) {
        line[c + k] = toSample(h[static_cast<std::size_t>(k)]);
      }
    }
  }
}

// Reference path (synthHeight): the 4x4 nodes around (col, row), blended by rows then by columns,
// exactly like generateStrip does.
double heightAt(const Params& p, double col, double row) {
  const GridPos gx = gridPos(col, p.lowStep);
  const GridPos gy = gridPos(row, p.lowStep);
  std::array<std::array<Low, 4>, 4> nodes{}; // [row][col]
  for (int r = 0; r < 4; ++r) {
    lowNodes(p, gx.node - 1, gy.node - 1 + r, nodes[static_cast<std::size_t>(r)].data());
  }
  std::array<Low, 4> columns{};
  for (std::size_t c = 0; c < 4; ++c) {
    columns[c] = blend(nodes[0][c], nodes[1][c], nodes[2][c], nodes[3][c], gy.weights);
  }
  std::array<Low, 4> lanes{};
  lanes.fill(blend(columns[0], columns[1], columns[2], columns[3], gx.weights));
  std::array<double, 4> h{};
  heights(p, pack(lanes.data()), splat(static_cast<float>(col)), splat(static_cast<float>(row)), h.data());
  return h[0];
}

std::string gdalMessage() {
  const char* msg = CPLGetLastErrorMsg();
  if (msg == nullptr || *msg == '\0') {
    return {};
  }
  return std::string(": ") + msg;
}

// Keeps GDAL quiet (errors are reported as values) for the current thread.
struct QuietGdal {
  QuietGdal() {
    CPLPushErrorHandler(CPLQuietErrorHandler);
    CPLErrorReset();
  }
  ~QuietGdal() { CPLPopErrorHandler(); }
  QuietGdal(const QuietGdal&) = delete;
  QuietGdal& operator=(const QuietGdal&) = delete;
};

struct DatasetCloser {
  GDALDatasetH ds = nullptr;
  ~DatasetCloser() { close(); }
  void close() {
    if (ds != nullptr) {
      GDALClose(ds);
      ds = nullptr;
    }
  }
};

// Strip pipeline: workers generate strips in order into a ring of buffers; the calling thread
// writes them in order. A strip can be generated once the strip that used its slot is written.
class StripPipeline {
public:
  StripPipeline(const Params& params, int size, int rowsPerStrip, int threads)
      : params_(params), size_(size), rowsPerStrip_(rowsPerStrip), strips_((size + rowsPerStrip - 1) / rowsPerStrip),
        ring_(threads + 2), slots_(static_cast<std::size_t>(ring_)), ready_(static_cast<std::size_t>(ring_), 0) {
    for (auto& slot : slots_) {
      slot.resize(static_cast<std::size_t>(rowsPerStrip) * static_cast<std::size_t>(size));
    }
    try {
      for (int t = 0; t < threads; ++t) {
        workers_.emplace_back([this] { work(); });
      }
    } catch (...) {
      stop();
      throw;
    }
  }
  ~StripPipeline() {
    try {
      stop();
    } catch (...) { // NOLINT(bugprone-empty-catch): nothing sensible to do while unwinding
    }
  }
  StripPipeline(const StripPipeline&) = delete;
  StripPipeline& operator=(const StripPipeline&) = delete;

  int strips() const { return strips_; }
  int firstRow(int strip) const { return strip * rowsPerStrip_; }
  int rows(int strip) const { return std::min(rowsPerStrip_, size_ - firstRow(strip)); }

  // Blocks until `strip` (the next one in order) is generated; nullptr if a worker failed.
  const std::int16_t* wait(int strip) {
    std::unique_lock<std::mutex> lock(mutex_);
    const std::size_t slot = static_cast<std::size_t>(strip % ring_);
    writerCv_.wait(lock, [&] { return ready_[slot] != 0 || !failure_.empty(); });
    return failure_.empty() ? slots_[slot].data() : nullptr;
  }
  std::string failure() {
    std::lock_guard<std::mutex> lock(mutex_);
    return failure_;
  }
  // Marks `strip` as written: its slot may be reused.
  void release(int strip) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      ready_[static_cast<std::size_t>(strip % ring_)] = 0;
      written_ = strip + 1;
    }
    workerCv_.notify_all();
  }

  void stop() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      abort_ = true;
    }
    workerCv_.notify_all();
    for (auto& w : workers_) {
      if (w.joinable()) {
        w.join();
      }
    }
    workers_.clear();
  }

private:
  void work() {
    try {
      generateStrips();
    } catch (const std::exception& e) {
      fail(e.what());
    } catch (...) {
      fail("unknown exception");
    }
  }

  void fail(const char* what) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      abort_ = true;
      failure_ = std::string("generator thread failed: ") + what;
    }
    workerCv_.notify_all();
    writerCv_.notify_all();
  }

  void generateStrips() {
    StripScratch scratch;
    for (;;) {
      int strip = 0;
      {
        std::unique_lock<std::mutex> lock(mutex_);
        if (abort_ || next_ >= strips_) {
          return;
        }
        strip = next_++;
        workerCv_.wait(lock, [&] { return abort_ || written_ > strip - ring_; });
        if (abort_) {
          return;
        }
      }
      generateStrip(params_, size_, firstRow(strip), rows(strip),
                    slots_[static_cast<std::size_t>(strip % ring_)].data(), scratch);
      {
        std::lock_guard<std::mutex> lock(mutex_);
        ready_[static_cast<std::size_t>(strip % ring_)] = 1;
      }
      writerCv_.notify_one();
    }
  }

  const Params& params_;
  const int size_;
  const int rowsPerStrip_;
  const int strips_;
  const int ring_;
  std::vector<std::vector<std::int16_t>> slots_;
  std::vector<char> ready_;
  std::mutex mutex_;
  std::condition_variable workerCv_;
  std::condition_variable writerCv_;
  int next_ = 0;
  int written_ = 0;
  bool abort_ = false;
  std::string failure_;
  std::vector<std::thread> workers_;
};

terrain::Result<void> synthesizeImpl(const std::string& path, const SynthOptions& options,
                                     const std::function<void(double)>& progress) {
  const std::string partial = path + ".partial";
  const Params params = makeParams(options);
  const int size = options.size;
  // Each thread adds a 4 MB strip buffer; more threads than this cannot help.
  const int threads = std::clamp(options.threads, 1, 64);
  // ~2 M samples (4 MB) per strip, at most 256 rows.
  const int rowsPerStrip = std::clamp((1 << 21) / size, 1, 256);

  GDALAllRegister();
  QuietGdal quiet;
  GDALDriverH driver = GDALGetDriverByName("GTiff");
  if (driver == nullptr) {
    return terrain::fail("synth " + path + ": GDAL has no GTiff driver");
  }

  terrain::PartialFile remover(partial); // removed on an error, an exception or a signal
  DatasetCloser dataset;
  {
    char** createOptions = nullptr;
    createOptions = CSLSetNameValue(createOptions, "BIGTIFF", "IF_SAFER");
    createOptions = CSLSetNameValue(createOptions, "TILED", "NO");
    dataset.ds = GDALCreate(driver, partial.c_str(), size, size, 1, GDT_Int16, createOptions);
    CSLDestroy(createOptions);
  }
  if (dataset.ds == nullptr) {
    return terrain::fail("synth " + path + ": cannot create " + partial + gdalMessage());
  }

  double geoTransform[6] = {kOriginX, options.spacing, 0.0, kOriginY, 0.0, -options.spacing};
  if (GDALSetGeoTransform(dataset.ds, geoTransform) != CE_None) {
    return terrain::fail("synth " + path + ": cannot set the geotransform" + gdalMessage());
  }
  {
    OGRSpatialReferenceH srs = OSRNewSpatialReference(nullptr);
    if (srs == nullptr) {
      return terrain::fail("synth " + path + ": cannot create a spatial reference" + gdalMessage());
    }
    const OGRErr importErr = OSRImportFromEPSG(srs, kEpsgUtm10N);
    const CPLErr setErr = importErr == OGRERR_NONE ? GDALSetSpatialRef(dataset.ds, srs) : CE_Failure;
    OSRDestroySpatialReference(srs);
    if (importErr != OGRERR_NONE) {
      return terrain::fail("synth " + path + ": cannot import EPSG:32610 (is PROJ's proj.db installed?)" +
                           gdalMessage());
    }
    if (setErr != CE_None) {
      return terrain::fail("synth " + path + ": cannot set the CRS EPSG:32610" + gdalMessage());
    }
  }
  GDALRasterBandH band = GDALGetRasterBand(dataset.ds, 1);
  if (band == nullptr) {
    return terrain::fail("synth " + path + ": the new dataset has no band" + gdalMessage());
  }

  {
    StripPipeline pipeline(params, size, rowsPerStrip, threads);
    for (int s = 0; s < pipeline.strips(); ++s) {
      const std::int16_t* data = pipeline.wait(s);
      if (data == nullptr) {
        return terrain::fail("synth " + path + ": " + pipeline.failure());
      }
      const int row0 = pipeline.firstRow(s);
      const int rows = pipeline.rows(s);
      CPLErr err = GDALRasterIO(band, GF_Write, 0, row0, size, rows, const_cast<std::int16_t*>(data), size, rows,
                                GDT_Int16, 0, 0);
      if (err == CE_None) {
        // Write the dirty blocks now and drop them from GDAL's block cache, which would otherwise
        // grow to GDAL_CACHEMAX (5 % of RAM by default) before flushing anything.
        err = GDALFlushRasterCache(band);
      }
      if (err != CE_None) {
        return terrain::fail("synth " + path + ": cannot write rows " + std::to_string(row0) + ".." +
                             std::to_string(row0 + rows - 1) + " to " + partial + gdalMessage());
      }
      pipeline.release(s);
      if (progress) {
        progress(static_cast<double>(s + 1) / static_cast<double>(pipeline.strips()));
      }
    }
  }

  CPLErrorReset();
  dataset.close();
  if (CPLGetLastErrorType() == CE_Failure || CPLGetLastErrorType() == CE_Fatal) {
    return terrain::fail("synth " + path + ": cannot finish " + partial + gdalMessage());
  }
  std::error_code ec;
  std::filesystem::rename(partial, path, ec);
  if (ec) {
    return terrain::fail("synth " + path + ": cannot rename " + partial + " to " + path + ": " + ec.message());
  }
  remover.keep();
  return {};
}

} // namespace

terrain::Result<void> synthesize(const std::string& path, const SynthOptions& options,
                                 const std::function<void(double)>& progress) {
  if (path.empty()) {
    return terrain::fail("synth: empty output path");
  }
  if (options.size < 2 || options.size > kMaxSize) {
    return terrain::fail("synth " + path + ": size " + std::to_string(options.size) + " out of range (expected 2.." +
                         std::to_string(kMaxSize) + " samples per side)");
  }
  if (!(options.spacing > 0.0) || !std::isfinite(options.spacing)) {
    return terrain::fail("synth " + path + ": spacing must be a positive number of metres");
  }
  if (options.refine < 1 || options.refine > 64) {
    return terrain::fail("synth " + path + ": refine " + std::to_string(options.refine) +
                         " out of range (expected 1..64)");
  }
  try {
    return synthesizeImpl(path, options, progress);
  } catch (const std::exception& e) {
    std::error_code ec;
    std::filesystem::remove(path + ".partial", ec);
    return terrain::fail("synth " + path + ": " + e.what());
  } catch (...) {
    std::error_code ec;
    std::filesystem::remove(path + ".partial", ec);
    return terrain::fail("synth " + path + ": unknown exception");
  }
}

double synthHeight(const SynthOptions& options, double col, double row) {
  const Params params = makeParams(options);
  return heightAt(params, col, row);
}

} // namespace datatools
