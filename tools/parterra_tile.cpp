// parterra-tile: make, inspect, verify and export quadtree LOD tile stores.

#include <datatools/Relief.h>
#include <datatools/StoreTools.h>
#include <datatools/Synth.h>
#include <datatools/Tiler.h>
#include <terrain/Process.h>
#include <terrain/TileStore.h>

#include <CLI/CLI.hpp>

#include <algorithm>
#include <charconv>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <limits>
#include <optional>
#include <unistd.h>

namespace {

// Progress on stderr: a rewritten line on a terminal, a line per 10 % otherwise.
class ProgressLine {
public:
  explicit ProgressLine(bool quiet) : quiet_(quiet), tty_(::isatty(2) != 0) {}
  void operator()(double fraction, const std::string& stage) {
    if (quiet_) {
      return;
    }
    const int percent = static_cast<int>(fraction * 100);
    if (tty_) {
      std::fprintf(stderr, "\r%3d%%  %-40s", percent, stage.c_str());
      if (fraction >= 1.0) {
        std::fprintf(stderr, "\n");
      }
    } else if (percent / 10 != last_ / 10 || fraction >= 1.0) {
      std::fprintf(stderr, "%3d%%  %s\n", percent, stage.c_str());
    }
    last_ = percent;
    std::fflush(stderr);
  }

private:
  bool quiet_;
  bool tty_;
  int last_ = -100;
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

// A finite number in [lo, hi] (or (lo, hi] with Bound::Open).
CLI::Validator realIn(double lo, double hi, Bound low, const std::string& unit) {
  const std::string range =
      (low == Bound::Open ? "(" : "[") + number(lo) + ", " + number(hi) + "]" + (unit.empty() ? "" : " " + unit);
  return {[=](std::string& text) -> std::string {
            const auto v = parseReal(text);
            const bool ok = v && std::isfinite(*v) && (low == Bound::Open ? *v > lo : *v >= lo) && *v <= hi;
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
CLI::Validator finite() {
  return {[](std::string& text) -> std::string {
            const auto v = parseReal(text);
            return v && std::isfinite(*v) ? std::string() : "expected a finite number, got " + text;
          },
          "finite"};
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

int failWith(const std::string& message) {
  std::fprintf(stderr, "parterra-tile: error: %s\n", message.c_str());
  return 1;
}

} // namespace

// NOLINTNEXTLINE(readability-function-size): over 120 lines, to split (doc/architecture.md)
int run(int argc, char** argv) {
  CLI::App app{"parterra-tile: turn DEM rasters (SRTM .hgt, GeoTIFF, 16-bit PNG, anything GDAL reads) into a "
               "quadtree LOD tile store, and inspect, verify and export stores."};
  app.require_subcommand(1);
  app.failure_message([](const CLI::App* /*app*/, const CLI::Error& e) {
    return std::string("parterra-tile: error: ") + e.what() + "\n";
  });
  bool quiet = false;
  app.add_flag("-q,--quiet", quiet, "No progress output");

  // build
  auto* build = app.add_subcommand("build", "Tile one raster, or several adjacent ones as a mosaic, into a store");
  std::vector<std::string> inputs;
  std::string output;
  datatools::TilerOptions options;
  std::string codec = "zstd", memory;
  build->add_option("inputs", inputs, "Input rasters (adjacent tiles become one mosaic)")->required();
  build->add_option("-o,--output", output, "Store directory to write")->required();
  build->add_option("--tile-size", options.tileSize, "Cells per tile side, a power of two")
      ->check(integerIn(16, 4096, "cells"))
      ->capture_default_str();
  build->add_option("--codec", codec, "Tile compression: zstd, lz4 or none")->capture_default_str();
  build->add_option("--memory", memory,
                    "Peak memory budget of the whole process, e.g. 512M, 2G (default: 1G, or less where ulimit -v, "
                    "the memory cgroup or the available memory allow less)");
  build->add_option("--threads", options.threads, "Encoding threads")
      ->check(integerIn(1, datatools::kMaxThreads, ""))
      ->capture_default_str();
  build
      ->add_option("--spacing", options.source.spacing,
                   "Metres between samples, for unreferenced rasters (Puget Sound 1k: 160)")
      ->check(realIn(1e-6, 1e6, Bound::Open, "metres"));
  // Given or not, independently: a given value is never a "not given" marker.
  double heightScale = 1, heightOffset = 0, nodata = 0;
  auto* heightScaleOption =
      build
          ->add_option("--height-scale", heightScale, "Metres per raw unit (Puget Sound: 0.1); default from the raster")
          ->check(magnitudeIn(1e-6, 1e3, "metres per unit"));
  auto* heightOffsetOption =
      build
          ->add_option("--height-offset", heightOffset,
                       "Metres added after scaling; default from the raster (0 with --height-scale)")
          ->check(realIn(-datatools::kMaxPlausibleHeight, datatools::kMaxPlausibleHeight, Bound::Closed, "metres"));
  auto* nodataOption =
      build->add_option("--nodata", nodata, "Raw sample value that is a void, besides the raster's own no-data value")
          ->check(finite());
  build->add_option("--void-radius", options.voidRadius, "Void-fill search radius, samples")
      ->check(integerIn(1, datatools::kMaxVoidRadius, "samples"))
      ->capture_default_str();
  build->add_flag("--force", options.force, "Replace an existing store");

  // info
  auto* info = app.add_subcommand("info", "Summarise a store: levels, tiles, bytes, error per level");
  std::string store;
  bool json = false;
  info->add_option("store", store, "Store directory")->required();
  info->add_flag("--json", json, "Print the manifest as JSON");

  // verify
  auto* verify = app.add_subcommand("verify", "Check every tile's checksum and the store's invariants");
  verify->add_option("store", store, "Store directory")->required();
  int verifyThreads = 2;
  verify->add_option("--threads", verifyThreads, "Reader threads")
      ->check(integerIn(1, datatools::kMaxThreads, ""))
      ->capture_default_str();

  // export
  auto* exportCmd = app.add_subcommand("export", "Write one level as a GeoTIFF");
  int level = -1;
  std::string exportPath;
  bool exportForce = false;
  constexpr int kMaxLevel = 31; // beyond any store: the library checks the store's own levels
  exportCmd->add_option("--level", level, "Level to export (0 = root; default: the leaf level)")
      ->check(integerIn(0, kMaxLevel, ""));
  exportCmd->add_option("store", store, "Store directory")->required();
  exportCmd->add_option("output", exportPath, "GeoTIFF to write")->required();
  exportCmd->add_flag("--force", exportForce, "Replace an existing file");

  // relief
  auto* relief = app.add_subcommand("relief", "Write a shaded-relief PNG overview of one level");
  int maxSide = 2048;
  relief->add_option("store", store, "Store directory")->required();
  relief->add_option("output", exportPath, "PNG to write")->required();
  relief->add_option("--level", level, "Level to draw (default: the finest with at most --max-side samples)")
      ->check(integerIn(0, kMaxLevel, ""));
  relief->add_option("--max-side", maxSide, "Largest overview side, samples")
      ->check(integerIn(16, 65536, "samples"))
      ->capture_default_str();
  bool reliefForce = false;
  relief->add_flag("--force", reliefForce, "Replace an existing file");

  // synth
  auto* synth = app.add_subcommand("synth", "Write a procedural, realistic-looking DEM as an Int16 GeoTIFF");
  datatools::SynthOptions synthOptions;
  std::string synthPath;
  synth->add_option("--size", synthOptions.size, "Samples per side (e.g. 4097, 16385, 32769)")
      ->check(integerIn(2, datatools::kMaxSynthSize, "samples"))
      ->capture_default_str();
  synth->add_option("--seed", synthOptions.seed, "Random seed")->capture_default_str();
  synth->add_option("--spacing", synthOptions.spacing, "Metres between samples")
      ->check(realIn(1e-6, 1e6, Bound::Open, "metres"))
      ->capture_default_str();
  synth
      ->add_option("--refine", synthOptions.refine,
                   "Same landscape as a (size-1)/K+1 DEM, K times finer (pair with --spacing 30/K)")
      ->check(integerIn(1, 64, ""))
      ->capture_default_str();
  synth->add_option("--threads", synthOptions.threads, "Generator threads (more than 64 cannot help)")
      ->check(integerIn(1, 64, ""))
      ->capture_default_str();
  synth->add_option("output", synthPath, "GeoTIFF to write")->required();
  bool synthForce = false;
  synth->add_flag("--force", synthForce, "Replace an existing file");

  // An unknown first word (the top level takes only flags) is a mistyped
  // subcommand: CLI11 would say only that a subcommand is required.
  int first = 1;
  while (first < argc && argv[first][0] == '-') {
    ++first;
  }
  if (first < argc) {
    std::string names;
    bool known = false;
    for (const CLI::App* sub : app.get_subcommands([](CLI::App*) { return true; })) {
      known = known || sub->get_name() == argv[first];
      names += (names.empty() ? "" : ", ") + sub->get_name();
    }
    if (!known) {
      std::fprintf(stderr, "parterra-tile: error: unknown subcommand '%s' (expected one of: %s; --help lists them)\n",
                   argv[first], names.c_str());
      return 2;
    }
  }
  CLI11_PARSE(app, argc, argv);
  ProgressLine progressLine(quiet);
  const datatools::Progress progress = [&](double f, const std::string& s) { progressLine(f, s); };

  if (*build) {
    if (heightScaleOption->count() > 0) {
      options.source.heightScale = heightScale;
    }
    if (heightOffsetOption->count() > 0) {
      options.source.heightOffset = heightOffset;
    }
    if (nodataOption->count() > 0) {
      options.source.nodata = nodata;
    }
    auto parsedCodec = terrain::parseCodec(codec);
    if (!parsedCodec) {
      return failWith("--codec: " + parsedCodec.error());
    }
    options.codec = *parsedCodec;
    // What the limits allow, read once: the default below 1G, or the warning over it.
    const terrain::MemoryBudget allowed = terrain::defaultMemoryBudget(std::numeric_limits<std::uint64_t>::max());
    if (memory.empty()) {
      options.memoryBytes = std::min(kDefaultMemory, allowed.bytes);
      if (allowed.bytes < kDefaultMemory && !quiet) {
        std::fprintf(stderr, "parterra-tile: --memory defaults to %llu MiB: %s\n",
                     static_cast<unsigned long long>(allowed.bytes >> 20), allowed.limit.c_str());
      }
    } else if (!terrain::parseByteSize(memory, options.memoryBytes)) {
      return failWith("--memory: '" + memory + "' is not a size (expected e.g. 512M or 2G)");
    } else if (allowed.bytes < options.memoryBytes) {
      std::fprintf(stderr, "parterra-tile: warning: --memory %s is more than the %llu MiB the limits allow (%s)\n",
                   memory.c_str(), static_cast<unsigned long long>(allowed.bytes >> 20), allowed.limit.c_str());
    }
    const auto start = std::chrono::steady_clock::now();
    auto report = datatools::buildStore(inputs, output, options, progress);
    if (!report) {
      return failWith(report.error());
    }
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    const double samples = double(report->manifest.width) * report->manifest.height;
    std::printf("wrote %s: %dx%d samples, %d levels, blocks of %d cells at level %d (%d blocks)\n", output.c_str(),
                report->manifest.width, report->manifest.height, report->manifest.levels, report->blockSide,
                report->blockLevel, report->blocks);
    std::printf("tiler: %.3f s, %.1f Msamples/s, peak memory %.1f MiB (budget %.0f MiB), pack %.1f MiB\n", seconds,
                samples / seconds / 1e6, double(terrain::peakResidentBytes()) / (1 << 20),
                double(options.memoryBytes) / (1 << 20), double(report->packBytes) / (1 << 20));
    return 0;
  }

  if (*synth) {
    std::error_code ec;
    if (std::filesystem::exists(synthPath, ec) && !synthForce) {
      return failWith(synthPath + ": already exists (use --force to replace it)");
    }
    const auto start = std::chrono::steady_clock::now();
    auto r = datatools::synthesize(synthPath, synthOptions, [&](double f) { progressLine(f, "synth"); });
    if (!r) {
      return failWith(r.error());
    }
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    std::printf("wrote %s: %dx%d Int16 samples, seed %llu, %.1f s\n", synthPath.c_str(), synthOptions.size,
                synthOptions.size, static_cast<unsigned long long>(synthOptions.seed), seconds);
    return 0;
  }

  auto opened = terrain::TileStore::open(store);
  if (!opened) {
    return failWith(opened.error());
  }
  const terrain::TileStore& s = *opened;

  if (*info) {
    std::fputs(json ? terrain::manifestToJson(s.manifest()).c_str() : datatools::describeStore(s).c_str(), stdout);
    return 0;
  }
  if (*verify) {
    const auto report = datatools::verifyStore(s, verifyThreads, progress);
    for (const auto& p : report.problems) {
      std::fprintf(stderr, "parterra-tile: error: verify: %s\n", p.c_str());
    }
    if (report.failures > 0) {
      std::fprintf(stderr, "parterra-tile: error: verify: %s: %lld problem(s) in %lld tiles\n", store.c_str(),
                   static_cast<long long>(report.failures), static_cast<long long>(report.tilesChecked));
      return 1;
    }
    std::printf("%s: %lld tiles verified: checksums, min/max, errors, borders, decimation all consistent\n",
                store.c_str(), static_cast<long long>(report.tilesChecked));
    return 0;
  }
  // An output inside the store would replace what is being read, --force or not.
  if ((*exportCmd || *relief) && terrain::isWithin(exportPath, store)) {
    return failWith(exportPath + ": inside the store " + store + " being read (write it elsewhere)");
  }
  if (*exportCmd) {
    const int l = level < 0 ? s.grid().leafLevel() : level;
    if (auto r = datatools::exportLevel(s, l, exportPath, exportForce, progress); !r) {
      return failWith(r.error());
    }
    std::printf("wrote %s: level %d, %lldx%lld samples\n", exportPath.c_str(), l,
                static_cast<long long>(s.grid().samplesX(l)), static_cast<long long>(s.grid().samplesY(l)));
    return 0;
  }
  if (*relief) {
    std::error_code ec;
    if (std::filesystem::exists(exportPath, ec) && !reliefForce) {
      return failWith(exportPath + ": already exists (use --force to replace it)");
    }
    const int l = level < 0 ? datatools::overviewLevel(s, maxSide) : level;
    auto grid = datatools::levelHeights(s, l);
    if (!grid) {
      return failWith(grid.error());
    }
    if (auto r = datatools::writeShadedRelief(*grid, exportPath); !r) {
      return failWith(r.error());
    }
    std::printf("wrote %s: shaded relief of level %d (%dx%d)\n", exportPath.c_str(), l, grid->width, grid->height);
    return 0;
  }
  return 0;
}

// The boundary: a resource failure anywhere (memory, threads) ends the tool
// with one line, after the unwinding has removed what it was writing.
int main(int argc, char** argv) {
  terrain::fitAllocatorToAddressSpaceLimit();
  terrain::removePartialsOnSignal("parterra-tile"); // first: before any thread starts
  try {
    return run(argc, argv);
  } catch (const std::bad_alloc&) {
    return failWith("out of memory (the process limit, ulimit -v or the cgroup, is below what this needs: lower "
                    "--memory or --threads, or raise the limit); nothing was left half-written");
  } catch (const std::system_error& e) {
    return failWith(std::string("the system refused a resource: ") + e.what() +
                    " (a process or memory limit?); nothing was left half-written");
  } catch (const std::exception& e) {
    return failWith(std::string("unexpected failure: ") + e.what());
  }
}
