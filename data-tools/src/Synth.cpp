// Procedural DEM: hash-based gradient noise (quintic fade, no shared mutable state), combined as
//   continents (very low frequency fBm: plains, basins, a few shallow seas)
// + mountain belts (ridged multifractal with weight feedback, masked by low-frequency noise)
// + hills and valleys (smoother fBm),
// with a light domain warp so ridges do not follow the noise lattice. Every sample is a pure
// function of (size, seed, col, row), so the output is identical for any thread count.

#include <datatools/Synth.h>

#include <gdal.h>
#include <cpl_conv.h>
#include <cpl_error.h>
#include <cpl_string.h>
#include <ogr_srs_api.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <condition_variable>
#include <cstddef>
#include <exception>
#include <filesystem>
#include <mutex>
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
constexpr double kErosionScale = 5.0;

// ---------------------------------------------------------------------------------------------
// Noise primitives.

std::uint64_t splitMix64(std::uint64_t z) {
  z += 0x9E3779B97F4A7C15ull;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

inline std::uint32_t hashCell(std::int32_t x, std::int32_t y, std::uint32_t seed) {
  std::uint32_t h = (static_cast<std::uint32_t>(x) * 0x8DA6B343u) ^
                    (static_cast<std::uint32_t>(y) * 0xD8163841u) ^ seed;
  h ^= h >> 16;
  h *= 0x7FEB352Du;
  h ^= h >> 15;
  h *= 0x846CA68Bu;
  h ^= h >> 16;
  return h;
}

struct Grad {
  double x;
  double y;
};

// 16 unit gradients at (k + 0.5) * 22.5 degrees (none on the lattice axes). Read-only.
constexpr std::array<Grad, 16> kGrads{{
    {0.98078528040323, 0.19509032201613},   {0.83146961230255, 0.55557023301960},
    {0.55557023301960, 0.83146961230255},   {0.19509032201613, 0.98078528040323},
    {-0.19509032201613, 0.98078528040323},  {-0.55557023301960, 0.83146961230255},
    {-0.83146961230255, 0.55557023301960},  {-0.98078528040323, 0.19509032201613},
    {-0.98078528040323, -0.19509032201613}, {-0.83146961230255, -0.55557023301960},
    {-0.55557023301960, -0.83146961230255}, {-0.19509032201613, -0.98078528040323},
    {0.19509032201613, -0.98078528040323},  {0.55557023301960, -0.83146961230255},
    {0.83146961230255, -0.55557023301960},  {0.98078528040323, -0.19509032201613},
}};

inline int floorToInt(double v) {
  const int i = static_cast<int>(v);
  return v < static_cast<double>(i) ? i - 1 : i;
}

inline double fade(double t) { return t * t * t * (t * (t * 6.0 - 15.0) + 10.0); }

inline double corner(std::int32_t cx, std::int32_t cy, std::uint32_t seed, double dx, double dy) {
  const Grad& g = kGrads[hashCell(cx, cy, seed) & 15u];
  return g.x * dx + g.y * dy;
}

// 2D gradient noise, roughly in [-1, 1] (zero on lattice points).
inline double gradientNoise(double x, double y, std::uint32_t seed) {
  const int ix = floorToInt(x);
  const int iy = floorToInt(y);
  const double fx = x - static_cast<double>(ix);
  const double fy = y - static_cast<double>(iy);
  const double n00 = corner(ix, iy, seed, fx, fy);
  const double n10 = corner(ix + 1, iy, seed, fx - 1.0, fy);
  const double n01 = corner(ix, iy + 1, seed, fx, fy - 1.0);
  const double n11 = corner(ix + 1, iy + 1, seed, fx - 1.0, fy - 1.0);
  const double u = fade(fx);
  const double v = fade(fy);
  const double a = n00 + u * (n10 - n00);
  const double b = n01 + u * (n11 - n01);
  return (a + v * (b - a)) * 1.41421356237;
}

// 2D gradient noise with its analytic gradient (d/dx, d/dy in lattice units).
struct NoiseD {
  double value;
  double dx;
  double dy;
};

inline NoiseD gradientNoiseD(double x, double y, std::uint32_t seed) {
  const int ix = floorToInt(x);
  const int iy = floorToInt(y);
  const double fx = x - static_cast<double>(ix);
  const double fy = y - static_cast<double>(iy);
  const Grad& g00 = kGrads[hashCell(ix, iy, seed) & 15u];
  const Grad& g10 = kGrads[hashCell(ix + 1, iy, seed) & 15u];
  const Grad& g01 = kGrads[hashCell(ix, iy + 1, seed) & 15u];
  const Grad& g11 = kGrads[hashCell(ix + 1, iy + 1, seed) & 15u];
  const double n00 = g00.x * fx + g00.y * fy;
  const double n10 = g10.x * (fx - 1.0) + g10.y * fy;
  const double n01 = g01.x * fx + g01.y * (fy - 1.0);
  const double n11 = g11.x * (fx - 1.0) + g11.y * (fy - 1.0);
  const double u = fade(fx);
  const double v = fade(fy);
  const double du = 30.0 * fx * fx * (fx - 1.0) * (fx - 1.0);
  const double dv = 30.0 * fy * fy * (fy - 1.0) * (fy - 1.0);
  const double k1 = n10 - n00;
  const double k2 = n01 - n00;
  const double k3 = n00 - n10 - n01 + n11;
  const double value = n00 + u * k1 + v * k2 + u * v * k3;
  const double gx = g00.x + u * (g10.x - g00.x) + v * (g01.x - g00.x) +
                    u * v * (g00.x - g10.x - g01.x + g11.x) + du * (k1 + v * k3);
  const double gy = g00.y + u * (g10.y - g00.y) + v * (g01.y - g00.y) +
                    u * v * (g00.y - g10.y - g01.y + g11.y) + dv * (k2 + u * k3);
  constexpr double kScale = 1.41421356237;
  return {value * kScale, gx * kScale, gy * kScale};
}

inline double smoothstep(double edge0, double edge1, double x) {
  const double t = std::clamp((x - edge0) / (edge1 - edge0), 0.0, 1.0);
  return t * t * (3.0 - 2.0 * t);
}

// ---------------------------------------------------------------------------------------------
// Fractal layers. Octave k+1 samples the plane rotated by ~36.87 degrees and scaled by exactly 2
// relative to octave k (plus a small shift), which hides the lattice and decorrelates octaves.

constexpr double kRotA = 1.6; // 2 * cos(theta)
constexpr double kRotB = 1.2; // 2 * sin(theta)

struct Jacobian {
  double a00, a01, a10, a11; // d(lattice)/d(sample) of one octave
};

struct Layer {
  int octaves = 1;
  double frequency = 1.0; // lattice cells per sample at the first octave (1 / wavelength)
  double gain = 0.5;      // amplitude ratio between octaves
  double invNorm = 1.0;   // 1 / sum of the octave amplitudes
  double offsetX = 0.0;   // lattice offset of the first octave
  double offsetY = 0.0;
  double erosion = 0.0; // slope damping of finer octaves (eroded layers only)
  std::array<std::uint32_t, kMaxOctaves> seeds{};
  std::array<Jacobian, kMaxOctaves> jacobians{};
};

inline void nextOctave(double& px, double& py) {
  const double nx = kRotA * px - kRotB * py + 7.31;
  const double ny = kRotB * px + kRotA * py + 3.17;
  px = nx;
  py = ny;
}

inline double fbm(const Layer& layer, double x, double y) {
  double px = x * layer.frequency + layer.offsetX;
  double py = y * layer.frequency + layer.offsetY;
  double sum = 0.0;
  double amplitude = 1.0;
  for (int i = 0; i < layer.octaves; ++i) {
    sum += amplitude * gradientNoise(px, py, layer.seeds[i]);
    amplitude *= layer.gain;
    nextOctave(px, py);
  }
  return sum * layer.invNorm;
}

// fBm whose finer octaves fade where the coarser ones are steep (smooth slopes, detailed
// flats — a cheap imitation of erosion). Result roughly in [-1, 1].
inline double erodedFbm(const Layer& layer, double x, double y) {
  double px = x * layer.frequency + layer.offsetX;
  double py = y * layer.frequency + layer.offsetY;
  double sum = 0.0;
  double amplitude = 1.0;
  double sx = 0.0; // accumulated slope (normalised units per sample)
  double sy = 0.0;
  for (int i = 0; i < layer.octaves; ++i) {
    const NoiseD n = gradientNoiseD(px, py, layer.seeds[i]);
    const Jacobian& j = layer.jacobians[i];
    const double damp = amplitude / (1.0 + layer.erosion * (sx * sx + sy * sy));
    sum += damp * n.value;
    sx += damp * (j.a00 * n.dx + j.a10 * n.dy);
    sy += damp * (j.a01 * n.dx + j.a11 * n.dy);
    amplitude *= layer.gain;
    nextOctave(px, py);
  }
  return sum * layer.invNorm;
}

// Musgrave's ridged multifractal (sharp crests; the weight feedback keeps valleys smooth), with
// the same slope damping as erodedFbm. Result in [0, 1].
inline double erodedRidged(const Layer& layer, double x, double y) {
  double px = x * layer.frequency + layer.offsetX;
  double py = y * layer.frequency + layer.offsetY;
  double sum = 0.0;
  double amplitude = 1.0;
  double weight = 1.0;
  double sx = 0.0;
  double sy = 0.0;
  for (int i = 0; i < layer.octaves; ++i) {
    const NoiseD n = gradientNoiseD(px, py, layer.seeds[i]);
    const double s = 1.0 - std::fabs(n.value);
    const double signal = s * s * weight;
    // |d signal / d noise| without the sign flip at the crest, so the damping stays continuous.
    const double dsdn = 2.0 * s * weight;
    const Jacobian& j = layer.jacobians[i];
    const double damp = amplitude / (1.0 + layer.erosion * (sx * sx + sy * sy));
    sum += damp * signal;
    sx += damp * dsdn * (j.a00 * n.dx + j.a10 * n.dy);
    sy += damp * dsdn * (j.a01 * n.dx + j.a11 * n.dy);
    weight = std::clamp(signal * 2.0, 0.0, 1.0);
    if (weight < 1e-4) {
      break; // every further octave would be multiplied by (almost) zero
    }
    amplitude *= layer.gain;
    nextOctave(px, py);
  }
  return sum * layer.invNorm;
}

// ---------------------------------------------------------------------------------------------
// Parameters derived from the options once (synthHeight derives the same ones).

struct Params {
  Layer continent; // plains / basins / seas, wavelength ~size/2
  Layer belts;     // where the mountain ranges run
  Layer warpX;     // domain warp
  Layer warpY;
  Layer ridges; // mountain ranges, down to ~2.5 samples
  Layer hills;  // rolling hills and valleys
  double warpAmplitude = 0.0; // samples
};

int octavesBetween(double longestWavelength, double shortestWavelength) {
  if (!(longestWavelength > shortestWavelength)) {
    return 1;
  }
  const int n = 1 + static_cast<int>(std::floor(std::log2(longestWavelength / shortestWavelength)));
  return std::clamp(n, 1, kMaxOctaves);
}

// `heightScale`: metres per normalised unit (sets the erosion strength; 0 = no erosion).
Layer makeLayer(std::uint64_t seed, std::uint64_t layerId, double wavelength, int octaves,
                double gain, double heightScale = 0.0) {
  Layer layer;
  layer.octaves = std::clamp(octaves, 1, kMaxOctaves);
  layer.frequency = 1.0 / std::max(wavelength, 1.0);
  layer.gain = gain;
  double norm = 0.0;
  double amplitude = 1.0;
  Jacobian jac{layer.frequency, 0.0, 0.0, layer.frequency};
  for (int i = 0; i < layer.octaves; ++i) {
    norm += amplitude;
    amplitude *= gain;
    layer.jacobians[i] = jac;
    jac = {kRotA * jac.a00 - kRotB * jac.a10, kRotA * jac.a01 - kRotB * jac.a11,
           kRotB * jac.a00 + kRotA * jac.a10, kRotB * jac.a01 + kRotA * jac.a11};
  }
  layer.invNorm = 1.0 / norm;
  // Slope in metres per sample = heightScale * invNorm * (accumulated slope); damping
  // 1 / (1 + (slope / 30 m)^2 * k), i.e. measured against a nominal 30 m spacing.
  const double metresPerUnit = heightScale * layer.invNorm / 30.0;
  layer.erosion = metresPerUnit * metresPerUnit;
  const std::uint64_t base = splitMix64(seed ^ splitMix64(layerId * 0x632BE59BD9B4E019ull));
  for (int i = 0; i < kMaxOctaves; ++i) {
    layer.seeds[i] = static_cast<std::uint32_t>(splitMix64(base + static_cast<std::uint64_t>(i)) >> 32);
  }
  const std::uint64_t off = splitMix64(base ^ 0xA0761D6478BD642Full);
  layer.offsetX = static_cast<double>(off & 0xFFFFu) / 256.0 + 0.5;          // [0.5, 256.5)
  layer.offsetY = static_cast<double>((off >> 16) & 0xFFFFu) / 256.0 + 0.5; // lattice cells
  return layer;
}

constexpr double kRidgeHeight = 3400.0;
constexpr double kHillHeight = 600.0;

Params makeParams(const SynthOptions& options) {
  const double half = std::max(1.0, (static_cast<double>(options.size) - 1.0) * 0.5);
  // Mountain ranges keep a fixed size in samples (~19 km at 30 m) so large DEMs hold many of
  // them; the continent layer spans the whole DEM.
  const double ridgeWavelength = std::min(half, 384.0);
  const double shortest = 2.5; // detail down to a few samples

  Params p;
  const int continentOctaves = std::max(3, octavesBetween(half, 1024.0));
  p.continent = makeLayer(options.seed, 1, half, continentOctaves, 0.5);
  p.belts = makeLayer(options.seed, 2, std::min(half, 1536.0), 2, 0.5);
  p.warpX = makeLayer(options.seed, 3, ridgeWavelength, 2, 0.5);
  p.warpY = makeLayer(options.seed, 4, ridgeWavelength, 2, 0.5);
  p.ridges = makeLayer(options.seed, 5, ridgeWavelength, octavesBetween(ridgeWavelength, shortest),
                       0.55, kErosionScale * kRidgeHeight);
  p.hills = makeLayer(options.seed, 6, ridgeWavelength * 0.5,
                      octavesBetween(ridgeWavelength * 0.5, 4.0), 0.5, kErosionScale * kHillHeight);
  p.warpAmplitude = 0.2 * ridgeWavelength;
  return p;
}

// The single height function used by both synthesize() and synthHeight() (kept out of line so both
// paths run the very same instructions).
[[gnu::noinline]] double heightAt(const Params& p, double x, double y) {
  const double continent = fbm(p.continent, x, y); // ~[-0.6, 0.6]
  const double qx = x + p.warpAmplitude * fbm(p.warpX, x, y);
  const double qy = y + p.warpAmplitude * fbm(p.warpY, x, y);
  const double belt = fbm(p.belts, qx, qy);
  const double mountains = smoothstep(-0.2, 0.35, continent + 0.6 * belt);
  const double ridge = mountains > 1e-4 ? erodedRidged(p.ridges, qx, qy) : 0.0;
  const double hill = erodedFbm(p.hills, qx, qy);

  double h = 350.0 + 900.0 * continent + mountains * (600.0 + kRidgeHeight * ridge) +
             (1.0 - 0.6 * mountains) * kHillHeight * hill;
  if (h < 0.0) {
    h = -55.0 * (1.0 - std::exp(h / 55.0)); // shallow seas and lakes, never below -55 m
  }
  return h;
}

inline std::int16_t toSample(double h) {
  return static_cast<std::int16_t>(std::lround(std::clamp(h, -32768.0, 32767.0)));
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

struct PartialRemover {
  std::string path;
  bool armed = true;
  ~PartialRemover() {
    if (armed) {
      std::error_code ec;
      std::filesystem::remove(path, ec);
    }
  }
};

// Strip pipeline: workers generate strips in order into a ring of buffers; the calling thread
// writes them in order. A strip can be generated once the strip that used its slot is written.
class StripPipeline {
public:
  StripPipeline(const Params& params, int size, int rowsPerStrip, int threads)
      : params_(params), size_(size), rowsPerStrip_(rowsPerStrip),
        strips_((size + rowsPerStrip - 1) / rowsPerStrip), ring_(2 * threads),
        slots_(static_cast<std::size_t>(ring_)), ready_(static_cast<std::size_t>(ring_), 0) {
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
  ~StripPipeline() { stop(); }
  StripPipeline(const StripPipeline&) = delete;
  StripPipeline& operator=(const StripPipeline&) = delete;

  int strips() const { return strips_; }
  int firstRow(int strip) const { return strip * rowsPerStrip_; }
  int rows(int strip) const { return std::min(rowsPerStrip_, size_ - firstRow(strip)); }

  // Blocks until `strip` (the next one in order) is generated.
  const std::int16_t* wait(int strip) {
    std::unique_lock<std::mutex> lock(mutex_);
    const std::size_t slot = static_cast<std::size_t>(strip % ring_);
    writerCv_.wait(lock, [&] { return ready_[slot] != 0; });
    return slots_[slot].data();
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
      std::int16_t* out = slots_[static_cast<std::size_t>(strip % ring_)].data();
      const int row0 = firstRow(strip);
      const int n = rows(strip);
      for (int r = 0; r < n; ++r) {
        const double y = static_cast<double>(row0 + r);
        std::int16_t* line = out + static_cast<std::size_t>(r) * static_cast<std::size_t>(size_);
        for (int c = 0; c < size_; ++c) {
          line[c] = toSample(heightAt(params_, static_cast<double>(c), y));
        }
      }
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
  std::vector<std::thread> workers_;
};

terrain::Result<void> synthesizeImpl(const std::string& path, const SynthOptions& options,
                                     const std::function<void(double)>& progress) {
  const std::string partial = path + ".partial";
  const Params params = makeParams(options);
  const int size = options.size;
  const int threads = std::clamp(options.threads, 1, 256);
  // ~2 M samples (4 MB) per strip, at most 256 rows.
  const int rowsPerStrip = std::clamp((1 << 21) / size, 1, 256);

  GDALAllRegister();
  QuietGdal quiet;
  GDALDriverH driver = GDALGetDriverByName("GTiff");
  if (driver == nullptr) {
    return terrain::fail("synth " + path + ": GDAL has no GTiff driver");
  }

  PartialRemover remover{partial};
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
      const int row0 = pipeline.firstRow(s);
      const int rows = pipeline.rows(s);
      CPLErr err = GDALRasterIO(band, GF_Write, 0, row0, size, rows,
                                const_cast<std::int16_t*>(data), size, rows, GDT_Int16, 0, 0);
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
    return terrain::fail("synth " + path + ": cannot rename " + partial + " to " + path + ": " +
                         ec.message());
  }
  remover.armed = false;
  return {};
}

} // namespace

terrain::Result<void> synthesize(const std::string& path, const SynthOptions& options,
                                 const std::function<void(double)>& progress) {
  if (path.empty()) {
    return terrain::fail("synth: empty output path");
  }
  if (options.size < 2 || options.size > 1000000) {
    return terrain::fail("synth " + path + ": size " + std::to_string(options.size) +
                         " out of range (expected 2..1000000 samples per side)");
  }
  if (!(options.spacing > 0.0) || !std::isfinite(options.spacing)) {
    return terrain::fail("synth " + path + ": spacing must be a positive number of metres");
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
