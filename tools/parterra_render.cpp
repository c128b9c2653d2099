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

#include <parallel/MpiCommunicator.h>

#include <terrain/CameraPath.h>
#include <terrain/Process.h>

#include <CLI/CLI.hpp>

#include <cstdio>
#include <filesystem>
#include <optional>
#include <utility>

int run(int argc, char** argv, parallel::Communicator* comm) {
  const app::Tool tool("parterra-render", comm);
  CLI::App cli{"parterra-render: render a camera path over a tile store offscreen, writing PNG frames and "
               "per-frame statistics (JSON lines)."};
  std::string storePath, outDir = "render-out", configPath, compareTo;
  bool lodColours = false, bounds = false, wireframe = false, dropCache = false, selectOnly = false;
  std::vector<double> thresholds;
  cli.add_option("store", storePath, "Tile store directory")->required();
  cli.add_option_function<std::string>(
      "--print-path",
      [](const std::string& name) {
        auto keys = terrain::CameraPath::builtinKeyframes(name);
        if (!keys) {
          throw CLI::ValidationError("--print-path", keys.error());
        }
        std::fputs(terrain::CameraPath::toToml(*keys, name).c_str(), stdout);
        throw CLI::Success();
      },
      "Print a built-in path (turn, zoom, flyover) as a keyframe file, to edit and fly with --path, and exit");
  cli.add_flag("--drop-page-cache", dropCache, "Evict read tiles from the OS page cache (cold reads)");
  cli.add_option("-o,--out", outDir, "Output folder")->capture_default_str();
  cli.add_flag("--lod-colours", lodColours, "Colour tiles by LOD level");
  cli.add_flag("--bounds", bounds, "Draw tile bounds");
  cli.add_flag("--wireframe", wireframe, "Draw triangles as lines");
  cli.add_option("--thresholds", thresholds,
                 "Speed against error: render every frame at these pixel thresholds and at full resolution "
                 "(the reference), and report frame time, triangles and image error (RMSE, PSNR)")
      ->delimiter(',');
  cli.add_flag("--select-only", selectOnly,
               "No drawing: run LOD selection along the path (all tiles resident) and report triangles per frame");
  cli.add_option("--config", configPath,
                 "Run configuration, TOML (configs/, doc/configs.md); flags given on the command line override it");
  cli.add_option("--compare-to", compareTo,
                 "A folder of frames (frame-NNNN.png) to compare the written frames with: prints the share of pixels "
                 "that differ and the PSNR");
  const app::RunFlags flags(cli, app::RunConfig{}, {"ranks"});
  // Every rank reaches each start-up check with its own outcome, so an error
  // on one rank (a flag, a file missing on its node) ends every rank.
  if (const int status = tool.parse(cli, argc, argv); status >= 0) {
    return status;
  }
  app::RunConfig config;
  std::string error;
  if (!configPath.empty()) {
    auto loaded = app::loadRunConfig(configPath);
    error = loaded ? "" : loaded.error();
    config = loaded ? *loaded : config;
  }
  if (auto set = error.empty() ? flags.applyTo(config) : terrain::Result<void>{}; !set) {
    error = set.error();
  }
  std::error_code same;
  if (error.empty() && !compareTo.empty() && std::filesystem::equivalent(compareTo, outDir, same)) {
    error = "--compare-to " + compareTo + " is the output folder: its frames would be replaced";
  }
  if (auto checked = error.empty() ? app::checkRunConfig(config, tool.ranks) : terrain::Result<void>{}; !checked) {
    error = (configPath.empty() ? "" : configPath + " with the flags given: ") + checked.error();
  }
  if (!tool.everyRankOk(error)) {
    return 1;
  }
  // Every rank draws what rank 0 does: the same configuration and drawing options.
  std::string drawing = app::formatRunConfig(config) + "\n[parterra-render]\n";
  for (const auto& [flag, on] : {std::pair{"lod_colours", lodColours},
                                 {"bounds", bounds},
                                 {"wireframe", wireframe},
                                 {"select_only", selectOnly}}) {
    drawing += std::string(flag) + " = " + (on ? "true" : "false") + "\n";
  }
  drawing += "thresholds = " + std::to_string(thresholds.size()) + "\n";
  for (const double t : thresholds) {
    drawing += std::to_string(t) + "\n";
  }
  if (!tool.agree("run configuration", drawing)) {
    return 1;
  }
  app::RunOptions setup = app::runOptions(config);
  setup.cache.dropPageCache = dropCache;
  setup.render.lodColours = lodColours;
  setup.render.tileBounds = bounds;
  setup.render.wireframe = wireframe;

  app::Run opened;
  if (!app::openStore(tool, storePath, config, opened)) {
    return 1;
  }
  if (selectOnly) {
    app::selectOnly(*opened.store, storePath, *opened.path, config, setup.render.selection, stdout);
    return 0;
  }
  if (!app::openRenderer(tool, config, setup.cache, setup.render, outDir, thresholds.empty(), opened)) {
    return 1;
  }
  if (comm != nullptr && config.mode != parallel::Mode::Single) {
    return app::flyRanks(tool, opened, config, setup.render, outDir, compareTo);
  }
  std::fprintf(stderr, "parterra-render: %s, %s path, %d frames at %dx%d, %.2f px, on %s\n", storePath.c_str(),
               config.path.c_str(), config.frames, config.width, config.height, config.threshold,
               opened.context->renderer().c_str());
  if (!thresholds.empty()) {
    auto compared =
        app::speedAgainstError(*opened.renderer, *opened.path, config, setup.render, thresholds, outDir, stdout);
    return compared ? 0 : tool.fail(compared.error());
  }
  auto flown = app::flyOneRank(tool, opened, config, setup.cache, setup.render, outDir, compareTo, stdout);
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
