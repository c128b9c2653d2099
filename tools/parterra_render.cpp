// parterra-render: fly a camera path over a tile store offscreen (OSMesa or
// EGL), write the frames as PNG and one JSON line of statistics per frame;
// under mpirun the ranks split each frame (app/FrameLoop.h). The flags of
// the run configuration come from its table (app/RunFlags.h).

#include <app/Experiments.h>
#include <app/FrameLoop.h>
#include <app/Run.h>
#include <app/RunConfig.h>
#include <app/RunFlags.h>
#include <app/Tool.h>
#include <app/Version.h>

#include <parallel/MpiCommunicator.h>

#include <terrain/CameraPath.h>
#include <terrain/Process.h>

#include <CLI/CLI.hpp>

#include <charconv>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <optional>
#include <utility>

namespace {

// The renderer's own flags, beside the run configuration's.
struct RenderFlags {
  std::string storePath, outDir = "render-out", configPath, compareTo;
  bool lodColours = false, bounds = false, wireframe = false, dropCache = false, selectOnly = false;
  std::string thresholdsText; // --thresholds as given, checked item by item (parseThresholds)
  CLI::Option* thresholdsOption = nullptr;
  std::vector<double> thresholds;
};

void addFlags(CLI::App& cli, RenderFlags& f, const app::Tool& tool) {
  cli.add_option("store", f.storePath, "Tile store directory")->required();
  cli.add_option_function<std::string>(
      "--print-path",
      [&tool](const std::string& name) {
        auto keys = terrain::CameraPath::builtinKeyframes(name);
        if (!keys) {
          throw CLI::ValidationError("--print-path", keys.error());
        }
        if (tool.rank == 0) { // one copy under mpirun
          std::fputs(terrain::CameraPath::toToml(*keys, name).c_str(), stdout);
        }
        throw CLI::Success();
      },
      "Print a built-in path (turn, zoom, flyover) as a keyframe file, to edit and fly with --path, and exit");
  cli.add_flag("--drop-page-cache", f.dropCache, "Evict read tiles from the OS page cache (cold reads)");
  cli.add_option("-o,--out", f.outDir, "Output folder")->capture_default_str();
  cli.add_flag("--lod-colours", f.lodColours, "Colour tiles by LOD level");
  cli.add_flag("--bounds", f.bounds, "Draw tile bounds");
  cli.add_flag("--wireframe", f.wireframe, "Draw triangles as lines");
  f.thresholdsOption =
      cli.add_option("--thresholds", f.thresholdsText,
                     "Speed against error: render every frame at these pixel thresholds (PIXELS,..., each > 0) and at "
                     "full resolution (the reference), and report frame time, triangles and image error (RMSE, PSNR)");
  cli.add_flag("--select-only", f.selectOnly,
               "No drawing: run LOD selection along the path (all tiles resident) and report triangles per frame");
  cli.add_option("--config", f.configPath,
                 "Run configuration, TOML (configs/, doc/configs.md); flags given on the command line override it");
  cli.add_option("--compare-to", f.compareTo,
                 "A folder of frames (frame-NNNN.png) to compare the written frames with: prints the share of pixels "
                 "that differ and the PSNR");
}

// "PIXELS,..." as thresholds, each item checked as a scalar would be: a
// finite number of pixels in (0, 1e6], no empty item; "" or the error.
std::string parseThresholds(const std::string& text, std::vector<double>& out) {
  const std::string expected = " (expected pixel thresholds > 0 between commas, e.g. 0.5,1,2)";
  const auto items = terrain::splitList(text);
  if (!items) {
    return "--thresholds: \"" + text + "\" has an empty item" + expected;
  }
  for (const std::string_view item : *items) {
    const auto v = terrain::parseNumber(item);
    if (!v || !std::isfinite(*v)) {
      return "--thresholds: '" + std::string(item) + "' is not a number of pixels" + expected;
    }
    if (!(*v > 0 && *v <= 1e6)) {
      return "--thresholds: " + std::string(item) +
             " is outside (0, 1e6] pixels (full resolution, 0, is always the reference row)";
    }
    out.push_back(*v);
  }
  return "";
}

// The run configuration in its layers (the file, the flags over it), checked
// as a whole against the launch; "" or this rank's error.
std::string resolve(const app::Tool& tool, RenderFlags& f, const app::RunFlags& flags, app::RunConfig& config) {
  if (!f.configPath.empty()) {
    auto loaded = app::loadRunConfig(f.configPath);
    if (!loaded) {
      return loaded.error();
    }
    config = *loaded;
  }
  if (auto set = flags.applyTo(config); !set) {
    return set.error();
  }
  if (f.thresholdsOption->count() > 0) {
    if (std::string error = parseThresholds(f.thresholdsText, f.thresholds); !error.empty()) {
      return error;
    }
  }
  std::error_code same;
  if (!f.compareTo.empty() && std::filesystem::equivalent(f.compareTo, f.outDir, same)) {
    return "--compare-to " + f.compareTo + " is the output folder: its frames would be replaced";
  }
  if (auto checked = app::checkRunConfig(config, tool.ranks); !checked) {
    return (f.configPath.empty() ? "" : f.configPath + " with the flags given: ") + checked.error();
  }
  if (!f.thresholds.empty() && tool.comm != nullptr && config.mode != parallel::Mode::Single) {
    return "--thresholds: speed against error renders on one rank (mode single, without mpirun); " +
           std::string(parallel::modeName(config.mode)) + " splits the frames";
  }
  // The reference frames are read where the frames are written: on rank 0.
  auto comparable = tool.rank == 0 ? app::checkComparable(f.compareTo, config) : terrain::Result<void>{};
  return comparable ? "" : comparable.error();
}

// What every rank must draw alike: the configuration and the drawing options.
std::string drawingOptions(const app::RunConfig& config, const RenderFlags& f) {
  std::string drawing = app::formatRunConfig(config) + "\n[parterra-render]\n";
  for (const auto& [flag, on] : {std::pair{"lod_colours", f.lodColours},
                                 {"bounds", f.bounds},
                                 {"wireframe", f.wireframe},
                                 {"select_only", f.selectOnly}}) {
    drawing += std::string(flag) + " = " + (on ? "true" : "false") + "\n";
  }
  drawing += "thresholds = " + std::to_string(f.thresholds.size()) + "\n";
  for (const double t : f.thresholds) {
    drawing += std::to_string(t) + "\n";
  }
  return drawing;
}

} // namespace

int run(int argc, char** argv, parallel::Communicator* comm) {
  const app::Tool tool("parterra-render", comm);
  CLI::App cli{"parterra-render: render a camera path over a tile store offscreen, writing PNG frames and "
               "per-frame statistics (JSON lines)."};
  cli.set_version_flag("--version", app::versionText("parterra-render"),
                       "Print the version, the git commit and the store format, and exit");
  RenderFlags f;
  addFlags(cli, f, tool);
  const app::RunFlags flags(cli, app::RunConfig{}, {"ranks"});
  // Every rank reaches each start-up check with its own outcome, so an error
  // on one rank (a flag, a file missing on its node) ends every rank.
  if (const int status = tool.parse(cli, argc, argv); status >= 0) {
    return status;
  }
  app::RunConfig config;
  if (!tool.everyRankOk(resolve(tool, f, flags, config)) ||
      !tool.agree("run configuration", drawingOptions(config, f))) {
    return 1;
  }
  app::RunOptions setup = app::runOptions(config);
  setup.cache.dropPageCache = f.dropCache;
  setup.render.lodColours = f.lodColours;
  setup.render.tileBounds = f.bounds;
  setup.render.wireframe = f.wireframe;

  app::Run opened;
  if (!app::openStore(tool, f.storePath, config, opened)) {
    return 1;
  }
  if (f.selectOnly) { // no drawing: rank 0 alone selects and prints
    if (tool.rank == 0) {
      app::selectOnly(*opened.store, f.storePath, *opened.path, config, setup.render.selection, stdout);
    }
    return 0;
  }
  if (!app::openRenderer(tool, config, setup.cache, setup.render, f.outDir, f.thresholds.empty(), opened)) {
    return 1;
  }
  if (comm != nullptr && config.mode != parallel::Mode::Single) {
    return app::flyRanks(tool, opened, config, setup.render, f.outDir, f.compareTo);
  }
  std::fprintf(stderr, "parterra-render: %s, %s path, %d frames at %dx%d, %.2f px, on %s\n", f.storePath.c_str(),
               config.path.c_str(), config.frames, config.width, config.height, config.threshold,
               opened.context->renderer().c_str());
  if (!f.thresholds.empty()) {
    auto compared =
        app::speedAgainstError(*opened.renderer, *opened.path, config, setup.render, f.thresholds, f.outDir, stdout);
    return compared ? 0 : tool.fail(compared.error());
  }
  auto flown = app::flyOneRank(tool, opened, config, setup.cache, setup.render, f.outDir, f.compareTo, stdout);
  return flown ? 0 : tool.fail(flown.error());
}

int main(int argc, char** argv) {
  // First, before MPI or a loader starts a thread: SIGINT, SIGTERM and SIGHUP
  // (mpirun forwards them to every rank) remove the frame or statistics file
  // being written.
  terrain::removePartialsOnSignal("parterra-render");
  // Under mpirun the ranks split each frame; without it the renderer runs
  // alone, as it always has.
  return parallel::mainUnderMpi(argc, argv, "parterra-render", run);
}
