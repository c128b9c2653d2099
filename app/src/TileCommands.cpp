#include <app/TileCommands.h>

#include <datatools/MeshExport.h>
#include <datatools/Relief.h>
#include <datatools/StoreTools.h>
#include <terrain/Process.h>
#include <terrain/TileStore.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <charconv>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <limits>
#include <optional>
#include <unistd.h>

namespace app {
namespace {

// Progress on stderr: a rewritten line on a terminal, a line per 10 % otherwise;
// with the time spent and, from 2 % and 2 s on, the time left at the pace so far.
class ProgressLine {
public:
  explicit ProgressLine(bool quiet) : quiet_(quiet), tty_(::isatty(2) != 0) {}
  void operator()(double fraction, const std::string& stage) {
    if (quiet_) {
      return;
    }
    const int percent = static_cast<int>(fraction * 100);
    const std::string times = timesAt(fraction);
    if (tty_) {
      std::fprintf(stderr, "\r%3d%%  %-40s %s", percent, stage.c_str(), times.c_str());
      if (fraction >= 1.0) {
        std::fprintf(stderr, "\n");
      }
    } else if (percent / 10 != last_ / 10 || fraction >= 1.0) {
      std::fprintf(stderr, "%3d%%  %s  %s\n", percent, stage.c_str(), times.c_str());
    }
    last_ = percent;
    std::fflush(stderr);
  }

private:
  static std::string clock(double seconds) {
    const auto s = static_cast<long long>(std::lround(std::max(0.0, seconds)));
    char text[32];
    if (s >= 3600) {
      std::snprintf(text, sizeof text, "%lld:%02lld:%02lld", s / 3600, s / 60 % 60, s % 60);
    } else {
      std::snprintf(text, sizeof text, "%lld:%02lld", s / 60, s % 60);
    }
    return text;
  }
  // "0:12 spent, 1:03 left" (the time left only once the pace means something).
  std::string timesAt(double fraction) const {
    const double spent = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
    std::string out = clock(spent) + " spent";
    if (fraction >= 0.02 && fraction < 1.0 && spent >= 2.0) {
      out += ", " + clock(spent * (1.0 - fraction) / fraction) + " left";
    }
    return out;
  }

  bool quiet_;
  bool tty_;
  int last_ = -100;
  std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
};

// Checks on option values, run by CLI11 before conversion; CLI11 prefixes
// the message with the option: "--spacing: expected a finite number in
// (1e-06, 1e+06] metres, got nan".
enum class Bound { Closed, Open };

std::string number(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

std::optional<double> parseReal(const std::string& text) {
  const char* begin = text.c_str();
  char* end = nullptr;
  const double v = std::strtod(begin, &end);
  if (end == begin || *end != 0) {
    return std::nullopt;
  }
  return v;
}

// A finite number in [lo, hi] (either end open with Bound::Open: (lo, hi], [lo, hi)).
CLI::Validator realIn(double lo, double hi, Bound low, const std::string& unit, Bound high = Bound::Closed) {
  const std::string range = (low == Bound::Open ? "(" : "[") + number(lo) + ", " + number(hi) +
                            (high == Bound::Open ? ")" : "]") + (unit.empty() ? "" : " " + unit);
  return {[=](std::string& text) -> std::string {
            const auto v = parseReal(text);
            const bool ok = v && std::isfinite(*v) && (low == Bound::Open ? *v > lo : *v >= lo) &&
                            (high == Bound::Open ? *v < hi : *v <= hi);
            return ok ? std::string() : "expected a finite number in " + range + ", got " + text;
          },
          "in " + range};
}

// A finite, non-zero number whose magnitude is in [lo, hi] (either sign).
CLI::Validator magnitudeIn(double lo, double hi, const std::string& unit) {
  const std::string range = "[" + number(lo) + ", " + number(hi) + "]" + (unit.empty() ? "" : " " + unit);
  return {[=](std::string& text) -> std::string {
            const auto v = parseReal(text);
            const bool ok = v && std::isfinite(*v) && std::abs(*v) >= lo && std::abs(*v) <= hi;
            return ok ? std::string() : "expected a finite number with magnitude in " + range + ", got " + text;
          },
          "|value| in " + range};
}

// Any finite number.
// A sample value: any number, inf, -inf or nan (as float rasters hold them).
CLI::Validator sampleValue() {
  return {[](std::string& text) -> std::string {
            return parseReal(text) ? std::string() : "expected a number (or inf, -inf, nan), got " + text;
          },
          "VALUE"};
}

// An integer in [lo, hi].
CLI::Validator integerIn(long long lo, long long hi, const std::string& unit) {
  const std::string range =
      "[" + std::to_string(lo) + ", " + std::to_string(hi) + "]" + (unit.empty() ? "" : " " + unit);
  return {[=](std::string& text) -> std::string {
            long long v = 0;
            const char* end = text.data() + text.size();
            const auto [ptr, ec] = std::from_chars(text.data(), end, v);
            const bool ok = ec == std::errc() && ptr == end && v >= lo && v <= hi;
            return ok ? std::string() : "expected an integer in " + range + ", got " + text;
          },
          "in " + range};
}

constexpr std::uint64_t kDefaultMemory = std::uint64_t{1} << 30; // --memory without a limit below it
constexpr int kMaxLevel = 31; // beyond any store: the library checks the store's own levels

// "" when `path` ends in one of `extensions` (any case), else the error naming
// the format `what` writes: a GeoTIFF under a .png name misleads every tool.
std::string checkExtension(const std::string& path, const std::vector<std::string>& extensions,
                           const std::string& what) {
  std::string ext = std::filesystem::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  if (std::find(extensions.begin(), extensions.end(), ext) != extensions.end()) {
    return "";
  }
  std::string names;
  for (const auto& e : extensions) {
    names += (names.empty() ? "" : " or ") + e;
  }
  const std::string format = what == "relief"        ? "a GeoTIFF or a PNG"
                             : what == "export-mesh" ? "a glTF binary"
                                                     : "a GeoTIFF";
  return path + ": " + what + " writes " + format + "; name it " + names + (ext.empty() ? "" : " (not " + ext + ")");
}

int failWith(const std::string& message) {
  std::fprintf(stderr, "parterra-tile: error: %s\n", message.c_str());
  return 1;
}

double secondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

void addBuild(CLI::App& cli, TileCommands::Build& b) {
  b.command = cli.add_subcommand("build", "Tile one raster, or several adjacent ones as a mosaic, into a store");
  CLI::App& c = *b.command;
  c.add_option("inputs", b.inputs, "Input rasters (adjacent tiles become one mosaic)")->required();
  c.add_option("-o,--output", b.output, "Store directory to write")->required();
  c.add_option("--tile-size", b.options.tileSize, "Cells per tile side, a power of two")
      ->check(integerIn(16, 4096, "cells"))
      ->capture_default_str();
  c.add_option("--codec", b.codec, "Tile compression: zstd, lz4 or none")->capture_default_str();
  c.add_option("--memory", b.memory,
               "Peak memory budget of the whole process, e.g. 512M, 2G (default: 1G, or less where ulimit -v, "
               "the memory cgroup or the available memory allow less)");
  c.add_option("--threads", b.options.threads, "Encoding threads")
      ->check(integerIn(1, datatools::kMaxThreads, ""))
      ->capture_default_str();
  c.add_option("--spacing", b.options.source.spacing,
               "Metres between samples, for unreferenced rasters (Puget Sound 1k: 160)")
      ->check(realIn(1e-6, 1e6, Bound::Open, "metres"));
  // Given or not, independently: a given value is never a "not given" marker.
  b.heightScaleOption =
      c.add_option("--height-scale", b.heightScale, "Metres per raw unit (Puget Sound: 0.1); default from the raster")
          ->check(magnitudeIn(1e-6, 1e3, "metres per unit"));
  b.heightOffsetOption =
      c.add_option("--height-offset", b.heightOffset,
                   "Metres added after scaling; default from the raster (0 with --height-scale)")
          ->check(realIn(-datatools::kMaxPlausibleHeight, datatools::kMaxPlausibleHeight, Bound::Closed, "metres"));
  b.nodataOption =
      c.add_option("--nodata", b.nodata,
                   "Raw sample value that is a void, besides the raster's own no-data value; inf, -inf and nan are "
                   "taken (NaN is always a void; any declared value makes infinities voids too)")
          ->check(sampleValue());
  c.add_option("--void-radius", b.options.voidRadius, "Void-fill search radius, samples")
      ->check(integerIn(1, datatools::kMaxVoidRadius, "samples"))
      ->capture_default_str();
  c.add_flag("--refuse-gaps", b.options.source.refuseGaps,
             "Refuse a mosaic whose inputs leave a gap (default: the gap is no-data, filled from its neighbours)");
  c.add_flag("--force", b.options.force, "Replace an existing store");
}

void addRead(CLI::App& cli, TileCommands::Read& r) {
  r.info = cli.add_subcommand("info", "Summarise a store: levels, tiles, bytes, error per level");
  r.info->add_option("store", r.store, "Store directory")->required();
  r.info->add_flag("--json", r.json, "Print the manifest as JSON");

  r.verify = cli.add_subcommand("verify", "Check every tile's checksum and the store's invariants");
  r.verify->add_option("store", r.store, "Store directory")->required();
  r.verify->add_option("--threads", r.threads, "Reader threads")
      ->check(integerIn(1, datatools::kMaxThreads, ""))
      ->capture_default_str();

  r.exportLevel = cli.add_subcommand("export", "Write one level as a GeoTIFF");
  r.exportLevel->add_option("--level", r.level, "Level to export (0 = root; default: the leaf level)")
      ->check(integerIn(0, kMaxLevel, ""));
  r.exportLevel->add_option("store", r.store, "Store directory")->required();
  r.exportLevel->add_option("output", r.output, "GeoTIFF to write")->required();
  r.exportLevel->add_flag("--force", r.force, "Replace an existing file");

  r.exportMesh = cli.add_subcommand("export-mesh", "Write the terrain within an error bound as one glTF 2.0 "
                                                   "binary (.glb): positions in the store's frame, normals, indices");
  r.exportMesh->add_option("store", r.store, "Store directory")->required();
  r.exportMesh->add_option("output", r.output, "glTF binary to write (.glb)")->required();
  r.exportMesh
      ->add_option("--error", r.meshError,
                   "Largest vertical distance of any leaf sample from the exported surface, metres")
      ->check(realIn(0, 1e6, Bound::Open, "metres"))
      ->required();
  r.exportMesh->add_option("--bounds", r.bounds,
                           "WEST,SOUTH,EAST,NORTH in the store's source CRS (lon, lat for a geographic store; "
                           "default: the whole store)");
  r.exportMesh->add_flag("--force", r.force, "Replace an existing file");

  r.relief = cli.add_subcommand("relief", "Write a relief image of one level through GDAL's DEM processing "
                                          "(gdaldem): a georeferenced GeoTIFF, or a PNG with its .aux.xml");
  r.relief->add_option("store", r.store, "Store directory")->required();
  r.relief->add_option("output", r.output, "Image to write: .tif/.tiff (GeoTIFF) or .png (and .png.aux.xml)")
      ->required();
  r.relief
      ->add_option("--mode", r.reliefMode,
                   "tinted (the renderer's colours shaded by the sun), hillshade, multidirectional (hillshade from "
                   "several suns) or color-relief")
      ->capture_default_str();
  r.relief->add_option("--color-file", r.colourFile,
                       "gdaldem's colour-relief text (HEIGHT R G B per line, nv for no-data) for tinted and "
                       "color-relief (default: the renderer's, sea at and below 0 m)");
  r.relief->add_option("--azimuth", r.azimuth, "Sun azimuth, degrees clockwise from north")
      ->check(realIn(0, 360, Bound::Closed, "degrees", Bound::Open))
      ->capture_default_str();
  r.relief->add_option("--altitude", r.altitude, "Sun altitude above the horizon, degrees")
      ->check(realIn(0, 90, Bound::Open, "degrees"))
      ->capture_default_str();
  r.relief->add_option("--level", r.level, "Level to draw (default: the finest with at most --max-side samples)")
      ->check(integerIn(0, kMaxLevel, ""));
  r.relief->add_option("--max-side", r.maxSide, "Largest overview side, samples")
      ->check(integerIn(16, 65536, "samples"))
      ->capture_default_str();
  r.relief->add_flag("--force", r.force, "Replace an existing file");
}

void addSynth(CLI::App& cli, TileCommands::Synth& s) {
  s.command = cli.add_subcommand("synth", "Write a procedural, realistic-looking DEM as an Int16 GeoTIFF");
  CLI::App& c = *s.command;
  c.add_option("--size", s.options.size, "Samples per side (e.g. 4097, 16385, 32769)")
      ->check(integerIn(2, datatools::kMaxSynthSize, "samples"))
      ->capture_default_str();
  c.add_option("--seed", s.options.seed, "Random seed")->capture_default_str();
  c.add_option("--spacing", s.options.spacing, "Metres between samples")
      ->check(realIn(1e-6, 1e6, Bound::Open, "metres"))
      ->capture_default_str();
  c.add_option("--refine", s.options.refine,
               "Same landscape as a (size-1)/K+1 DEM, K times finer (pair with --spacing 30/K)")
      ->check(integerIn(1, 64, ""))
      ->capture_default_str();
  c.add_option("--threads", s.options.threads, "Generator threads (more than 64 cannot help)")
      ->check(integerIn(1, 64, ""))
      ->capture_default_str();
  c.add_option("output", s.output, "GeoTIFF to write")->required();
  c.add_flag("--force", s.force, "Replace an existing file");
}

// The memory budget of a build: --memory, or 1G where the limits allow it,
// else what they allow (said once). "" or the error.
std::string chooseMemory(const TileCommands::Build& b, bool quiet, std::uint64_t& bytes) {
  // What the limits allow, read once: the default below 1G, or the warning over it.
  const terrain::MemoryBudget allowed = terrain::defaultMemoryBudget(std::numeric_limits<std::uint64_t>::max());
  if (b.memory.empty()) {
    bytes = std::min(kDefaultMemory, allowed.bytes);
    if (allowed.bytes < kDefaultMemory && !quiet) {
      std::fprintf(stderr, "parterra-tile: --memory defaults to %llu MiB: %s\n",
                   static_cast<unsigned long long>(allowed.bytes >> 20), allowed.limit.c_str());
    }
    return "";
  }
  if (!terrain::parseByteSize(b.memory, bytes)) {
    return "--memory: '" + b.memory + "' is not a size (expected e.g. 512M or 2G)";
  }
  if (allowed.bytes < bytes) {
    std::fprintf(stderr, "parterra-tile: warning: --memory %s is more than the %llu MiB the limits allow (%s)\n",
                 b.memory.c_str(), static_cast<unsigned long long>(allowed.bytes >> 20), allowed.limit.c_str());
  }
  return "";
}

int runBuild(const TileCommands::Build& b, bool quiet, const datatools::Progress& progress) {
  datatools::TilerOptions options = b.options;
  options.warn = [](const std::string& w) { std::fprintf(stderr, "parterra-tile: warning: %s\n", w.c_str()); };
  if (b.heightScaleOption->count() > 0) {
    options.source.heightScale = b.heightScale;
  }
  if (b.heightOffsetOption->count() > 0) {
    options.source.heightOffset = b.heightOffset;
  }
  if (b.nodataOption->count() > 0) {
    options.source.nodata = b.nodata;
  }
  auto parsedCodec = terrain::parseCodec(b.codec);
  if (!parsedCodec) {
    return failWith("--codec: " + parsedCodec.error());
  }
  options.codec = *parsedCodec;
  if (const std::string error = chooseMemory(b, quiet, options.memoryBytes); !error.empty()) {
    return failWith(error);
  }
  const auto start = std::chrono::steady_clock::now();
  auto report = datatools::buildStore(b.inputs, b.output, options, progress);
  if (!report) {
    return failWith(report.error());
  }
  const double seconds = secondsSince(start);
  const double samples = double(report->manifest.width) * report->manifest.height;
  std::printf("wrote %s: %dx%d samples, %d levels, blocks of %d cells at level %d (%d blocks)\n", b.output.c_str(),
              report->manifest.width, report->manifest.height, report->manifest.levels, report->blockSide,
              report->blockLevel, report->blocks);
  std::printf("tiler: %.3f s, %.1f Msamples/s, peak memory %.1f MiB (budget %.0f MiB), pack %.1f MiB\n", seconds,
              samples / seconds / 1e6, double(terrain::peakResidentBytes()) / (1 << 20),
              double(options.memoryBytes) / (1 << 20), double(report->packBytes) / (1 << 20));
  return 0;
}

int runSynth(const TileCommands::Synth& s, ProgressLine& progressLine) {
  if (const std::string error = checkExtension(s.output, {".tif", ".tiff"}, "synth"); !error.empty()) {
    return failWith(error);
  }
  std::error_code ec;
  if (std::filesystem::exists(s.output, ec) && !s.force) {
    return failWith(s.output + ": already exists (use --force to replace it)");
  }
  const auto start = std::chrono::steady_clock::now();
  auto r = datatools::synthesize(s.output, s.options, [&](double f) { progressLine(f, "synth"); });
  if (!r) {
    return failWith(r.error());
  }
  std::printf("wrote %s: %dx%d Int16 samples, seed %llu, %.1f s\n", s.output.c_str(), s.options.size, s.options.size,
              static_cast<unsigned long long>(s.options.seed), secondsSince(start));
  return 0;
}

int runVerify(const TileCommands::Read& r, const terrain::TileStore& store, const datatools::Progress& progress) {
  const auto report = datatools::verifyStore(store, r.threads, progress);
  for (const auto& p : report.problems) {
    std::fprintf(stderr, "parterra-tile: error: verify: %s\n", p.c_str());
  }
  if (report.failures > 0) {
    std::fprintf(stderr, "parterra-tile: error: verify: %s: %lld problem(s) in %lld tiles\n", r.store.c_str(),
                 static_cast<long long>(report.failures), static_cast<long long>(report.tilesChecked));
    return 1;
  }
  std::printf("%s: %lld tiles verified: checksums, min/max, errors, borders, decimation all consistent\n",
              r.store.c_str(), static_cast<long long>(report.tilesChecked));
  return 0;
}

int runExport(const TileCommands::Read& r, const terrain::TileStore& store, const datatools::Progress& progress) {
  const int level = r.level < 0 ? store.grid().leafLevel() : r.level;
  if (auto written = datatools::exportLevel(store, level, r.output, r.force, progress); !written) {
    return failWith(written.error());
  }
  std::printf("wrote %s: level %d, %lldx%lld samples\n", r.output.c_str(), level,
              static_cast<long long>(store.grid().samplesX(level)),
              static_cast<long long>(store.grid().samplesY(level)));
  return 0;
}

int runRelief(const TileCommands::Read& r, const terrain::TileStore& store) {
  std::error_code ec;
  if (std::filesystem::exists(r.output, ec) && !r.force) {
    return failWith(r.output + ": already exists (use --force to replace it)");
  }
  datatools::ReliefOptions options;
  auto mode = datatools::parseReliefMode(r.reliefMode);
  if (!mode) {
    return failWith("--mode: " + mode.error());
  }
  options.mode = *mode;
  options.azimuth = r.azimuth;
  options.altitude = r.altitude;
  options.colourFile = r.colourFile;
  if (!r.colourFile.empty() &&
      (options.mode == datatools::ReliefMode::hillshade || options.mode == datatools::ReliefMode::multidirectional)) {
    return failWith("--color-file colours tinted and color-relief; --mode " + r.reliefMode + " has no colours");
  }
  const int level = r.level < 0 ? datatools::overviewLevel(store, r.maxSide) : r.level;
  auto grid = datatools::levelHeights(store, level);
  if (!grid) {
    return failWith(grid.error());
  }
  if (auto written = datatools::writeRelief(*grid, options, r.output); !written) {
    return failWith(written.error());
  }
  std::printf("wrote %s: %s relief of level %d (%dx%d samples)\n", r.output.c_str(), r.reliefMode.c_str(), level,
              grid->width, grid->height);
  return 0;
}

// "W,S,E,N" as four finite numbers; nullopt and the error otherwise.
std::optional<std::array<double, 4>> parseBounds(const std::string& text, std::string& error) {
  const auto items = terrain::splitList(text);
  std::array<double, 4> b{};
  for (std::size_t k = 0; items && items->size() == 4 && k < 4; ++k) {
    std::string_view item = (*items)[k]; // "W, S, E, N" as well
    while (!item.empty() && item.front() == ' ') {
      item.remove_prefix(1);
    }
    while (!item.empty() && item.back() == ' ') {
      item.remove_suffix(1);
    }
    const auto v = terrain::parseNumber(item);
    if (!v || !std::isfinite(*v)) {
      break;
    }
    b[k] = *v;
    if (k == 3) {
      return b;
    }
  }
  error = "--bounds: expected WEST,SOUTH,EAST,NORTH (four finite numbers), got \"" + text + "\"";
  return std::nullopt;
}

int runExportMesh(const TileCommands::Read& r, const terrain::TileStore& store, const datatools::Progress& progress) {
  datatools::MeshExportOptions options;
  options.errorMetres = r.meshError;
  options.force = r.force;
  if (!r.bounds.empty()) {
    std::string error;
    options.bounds = parseBounds(r.bounds, error);
    if (!options.bounds) {
      return failWith(error);
    }
  }
  auto report = datatools::exportMesh(store, r.output, options, progress);
  if (!report) {
    return failWith(report.error());
  }
  std::printf("wrote %s: %lld triangles, %lld vertices from %lld tiles (levels up to %d; %lld tiles read with their "
              "neighbours) within %g m\n",
              r.output.c_str(), static_cast<long long>(report->triangles), static_cast<long long>(report->vertices),
              static_cast<long long>(report->tiles), report->finestLevel, static_cast<long long>(report->tilesRead),
              r.meshError);
  return 0;
}

int runRead(const TileCommands::Read& r, const datatools::Progress& progress) {
  auto opened = terrain::TileStore::open(r.store);
  if (!opened) {
    return failWith(opened.error());
  }
  const terrain::TileStore& store = *opened;
  if (*r.info) {
    std::fputs(r.json ? terrain::manifestToJson(store.manifest()).c_str() : datatools::describeStore(store).c_str(),
               stdout);
    return 0;
  }
  if (*r.verify) {
    return runVerify(r, store, progress);
  }
  // An output inside the store would replace what is being read, --force or not.
  if (terrain::isWithin(r.output, r.store)) {
    return failWith(r.output + ": inside the store " + r.store + " being read (write it elsewhere)");
  }
  const std::string error = *r.exportLevel  ? checkExtension(r.output, {".tif", ".tiff"}, "export")
                            : *r.exportMesh ? checkExtension(r.output, {".glb"}, "export-mesh")
                                            : checkExtension(r.output, {".png", ".tif", ".tiff"}, "relief");
  if (!error.empty()) {
    return failWith(error);
  }
  if (*r.exportMesh) {
    return runExportMesh(r, store, progress);
  }
  return *r.exportLevel ? runExport(r, store, progress) : runRelief(r, store);
}

} // namespace

TileCommands::TileCommands(CLI::App& cli) : cli_(cli) {
  cli.require_subcommand(1);
  cli.failure_message([](const CLI::App* /*app*/, const CLI::Error& e) {
    return std::string("parterra-tile: error: ") + e.what() + "\n";
  });
  cli.add_flag("-q,--quiet", quiet_, "No progress output (anywhere on the command line)");
  cli.fallthrough(); // -q after the subcommand too, as GDAL's tools take it
  addBuild(cli, build_);
  addRead(cli, read_);
  addSynth(cli, synth_);
}

int TileCommands::checkSubcommand(int argc, char** argv) const {
  int first = 1;
  while (first < argc && argv[first][0] == '-') {
    ++first;
  }
  if (first >= argc) {
    return -1;
  }
  std::string names;
  bool known = false;
  for (const CLI::App* sub : cli_.get_subcommands([](CLI::App*) { return true; })) {
    known = known || sub->get_name() == argv[first];
    names += (names.empty() ? "" : ", ") + sub->get_name();
  }
  if (known) {
    return -1;
  }
  std::fprintf(stderr, "parterra-tile: error: unknown subcommand '%s' (expected one of: %s; --help lists them)\n",
               argv[first], names.c_str());
  return 2;
}

int TileCommands::run() const {
  ProgressLine progressLine(quiet_);
  const datatools::Progress progress = [&](double f, const std::string& s) { progressLine(f, s); };
  if (*build_.command) {
    return runBuild(build_, quiet_, progress);
  }
  if (*synth_.command) {
    return runSynth(synth_, progressLine);
  }
  return runRead(read_, progress);
}

} // namespace app
