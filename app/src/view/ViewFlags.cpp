#include <app/view/ViewFlags.h>

#include <algorithm>
#include <array>
#include <sstream>
#include <string_view>

namespace app {
namespace {

// Keys that configure only how ranks share and send a frame: alone (one
// window, one renderer) they would mean nothing, so their flags are refused.
constexpr std::array<std::string_view, 14> kParallelOnly = {
    "compositor", "benchmark", "lossy", "fill_weight",           "fill",           "measured_costs",  "slowdown",
    "gl",         "gpu",       "ranks", "render.wait_for_tiles", "link.bandwidth", "link.latency_us", "render.every"};

// Keys the viewer does not take from the table: its --frames quits after N
// frames (a played path has the renderer's render.frames); it writes no
// frame series.
constexpr std::array<std::string_view, 3> kNotViewerFlags = {"ranks", "render.frames", "render.every"};

constexpr std::string_view kStartUnderMpi =
    ": configures a parallel run; start parterra-view under mpirun (mpirun -n N parterra-view ...)";

} // namespace

RunConfig viewDefaults(bool parallelRun) {
  RunConfig c;
  c.mode = Mode::SortLast;
  c.balancer = "lod-aware";
  if (!parallelRun) {
    c.codec = "lz4";
  }
  return c;
}

ViewFlags::ViewFlags(CLI::App& cli, bool parallelRun) : parallelRun_(parallelRun) {
  const RunConfig defaults = viewDefaults(parallelRun);
  width_ = defaults.width;
  height_ = defaults.height;
  cli.add_option("store", given_.storePath, "Tile store directory")->required();
  widthOption_ =
      cli.add_option("--width", width_, "Window width, pixels (--size's width)")->check(CLI::Range(16, 16384));
  heightOption_ =
      cli.add_option("--height", height_, "Window height, pixels (--size's height)")->check(CLI::Range(16, 16384));
  cli.add_option("--screenshot", given_.screenshot, "Where P (and --frames) writes the frame")->capture_default_str();
  cli.add_flag("--screenshot-overlay", given_.screenshotOverlay,
               "The screenshot as the window shows it: the overlay (text, compass, scale bar, legend) included");
  cli.add_option("--record", given_.recordPath,
                 "Where K writes the keyframes recorded so far (a keyframe file: parterra-render --path FILE flies it)")
      ->capture_default_str();
  cli.add_option("--frames", given_.frames,
                 "Quit after N frames, writing a screenshot (scripted runs, tests); 0: until the window closes")
      ->check(CLI::Range(0, 100000000))
      ->capture_default_str();
  cli.add_option(
      "--toggle", toggles_,
      "Toggles to start with: any of wireframe,lod,bounds,ranks,full,freeze,roi,codec,help (comma-separated)");
  ranksOption_ = cli.add_option("--ranks", given_.previewRanks,
                                "Rank colours ([4], --toggle ranks) alone: ranks that would share the frame "
                                "(1..8); under mpirun, mpirun's -n")
                     ->check(CLI::Range(1, 8))
                     ->capture_default_str();
  cli.add_option("--config", configPath_,
                 "Under mpirun: run configuration, TOML (configs/, doc/configs.md); the flags override it");
  cli.add_option("--set", settings_,
                 "Under mpirun: KEY=VALUE of the run configuration (doc/configs.md), e.g. compositor=binary-swap; "
                 "overrides the file and the flags")
      ->take_all();
  runFlags_.emplace(cli, defaults, std::vector<std::string_view>(kNotViewerFlags.begin(), kNotViewerFlags.end()));
}

terrain::Result<ViewOptions> ViewFlags::resolve(int ranks) const {
  ViewOptions view = given_;
  view.config = viewDefaults(parallelRun_);
  for (const RunConfigKey& k : runFlags_->given()) {
    view.playPath = view.playPath || k.key == "render.path";
  }
  for (const std::string& s : settings_) {
    view.playPath = view.playPath || s.rfind("render.path=", 0) == 0;
  }
  if (auto toggled = applyToggles(view); !toggled) {
    return terrain::fail(toggled.error());
  }
  auto resolved = parallelRun_ ? resolveParallel(view, ranks) : resolveAlone(view);
  if (!resolved) {
    return terrain::fail(resolved.error());
  }
  return view;
}

// The viewer's own toggles; ranks, full and roi are keys of the configuration.
terrain::Result<void> ViewFlags::applyToggles(ViewOptions& view) const {
  std::istringstream list(toggles_);
  for (std::string name; std::getline(list, name, ',');) {
    if (name == "wireframe") {
      view.wireframe = true;
    } else if (name == "lod") {
      view.lodColours = true;
    } else if (name == "bounds") {
      view.tileBounds = true;
    } else if (name == "freeze") {
      view.freezeSelection = true;
    } else if (name == "codec") {
      view.showCodec = true;
    } else if (name == "help") {
      view.showHelp = true;
    } else if (name != "ranks" && name != "full" && name != "roi" && !name.empty()) {
      return terrain::fail("--toggle: unknown '" + name +
                           "' (expected wireframe, lod, bounds, ranks, full, freeze, roi, codec, help)");
    }
  }
  return {};
}

namespace {

// The flags given over `config`: the table's, then --width/--height, then
// the toggles that are keys; each error names its flag.
terrain::Result<void> applyFlags(RunConfig& config, const RunFlags& flags, const std::string& toggles, int width,
                                 int height, bool widthGiven, bool heightGiven) {
  if (auto set = flags.applyTo(config); !set) {
    return set;
  }
  if (widthGiven || heightGiven) {
    const std::string size =
        std::to_string(widthGiven ? width : config.width) + "x" + std::to_string(heightGiven ? height : config.height);
    if (auto set = setRunConfigField(config, "render.size", size); !set) {
      return terrain::fail(std::string(widthGiven ? "--width" : "--height") + ": " + set.error());
    }
  }
  std::istringstream list(toggles);
  for (std::string name; std::getline(list, name, ',');) {
    const auto* key = name == "ranks" ? "render.rank_colours" : name == "full" ? "render.meshes" : nullptr;
    key = name == "roi" ? "roi" : key;
    if (key != nullptr) {
      if (auto set = setRunConfigField(config, key, name == "full" ? "full" : "true"); !set) {
        return terrain::fail("--toggle " + name + ": " + set.error());
      }
    }
  }
  return {};
}

} // namespace

terrain::Result<void> ViewFlags::resolveAlone(ViewOptions& view) const {
  if (!configPath_.empty() || !settings_.empty()) {
    return terrain::fail(std::string(configPath_.empty() ? "--set" : "--config") + std::string(kStartUnderMpi));
  }
  for (const RunConfigKey& k : runFlags_->given()) {
    if (std::find(kParallelOnly.begin(), kParallelOnly.end(), k.key) != kParallelOnly.end()) {
      return terrain::fail("--" + std::string(k.flag) + std::string(kStartUnderMpi));
    }
  }
  RunConfig& config = view.config;
  if (auto set = applyFlags(config, *runFlags_, toggles_, width_, height_, widthOption_->count() > 0,
                            heightOption_->count() > 0);
      !set) {
    return set;
  }
  if (config.mode == Mode::Single || config.mode == Mode::Hybrid || config.mode == Mode::Auto) {
    const std::string name(parallel::modeName(config.mode));
    return terrain::fail(
        "--mode " + name + ": alone, rank colours show sort-first (strips) or sort-last (data ranges)" +
        (config.mode != Mode::Single ? "; " + name + " runs under mpirun (mpirun -n N parterra-view)" : ""));
  }
  if (config.balancer != "static" && config.balancer != "lod-aware") {
    return terrain::fail("--balancer " + config.balancer +
                         ": alone, rank colours show static or lod-aware (time-based and cache-aware need a parallel "
                         "run's times: mpirun -n N parterra-view, or parterra-render --rank-colours)");
  }
  if (config.codec == "auto") {
    return terrain::fail("--codec: auto picks per frame in parallel runs; name one codec");
  }
  auto codec = parallel::codecByName(config.codec);
  if (!codec) {
    return terrain::fail("--codec: " + codec.error());
  }
  view.previewCodec = *codec;
  return checkRunConfig(config, 1);
}

terrain::Result<void> ViewFlags::resolveParallel(ViewOptions& view, int ranks) const {
  if (ranksOption_->count() > 0) {
    return terrain::fail("--ranks: under mpirun the ranks are mpirun's -n (" + std::to_string(ranks) + ")");
  }
  if (view.freezeSelection) {
    return terrain::fail("--toggle freeze: one rank only (under mpirun every rank selects from the camera)");
  }
  // A file starts from configs.md's defaults, as parterra-render reads it.
  RunConfig& config = view.config;
  if (!configPath_.empty()) {
    auto loaded = loadRunConfig(configPath_);
    if (!loaded) {
      return terrain::fail(loaded.error());
    }
    config = *loaded;
  }
  if (auto set = applyFlags(config, *runFlags_, toggles_, width_, height_, widthOption_->count() > 0,
                            heightOption_->count() > 0);
      !set) {
    return set;
  }
  for (const std::string& s : settings_) {
    const auto eq = s.find('=');
    if (eq == std::string::npos || eq == 0) {
      return terrain::fail("--set " + s + ": expected KEY=VALUE, e.g. compositor=binary-swap");
    }
    if (auto set = setRunConfigField(config, s.substr(0, eq), s.substr(eq + 1)); !set) {
      return terrain::fail("--set " + s + ": " + set.error());
    }
    if (const std::string key = s.substr(0, eq); key == "render.frames" || key == "render.every") {
      return terrain::fail("--set " + s + ": parterra-view does not use " + key +
                           " (it writes no frame series; --frames N quits after N frames)");
    }
  }
  view.previewRanks = ranks;
  if (auto checked = checkRunConfig(config, ranks); !checked) {
    return terrain::fail((configPath_.empty() ? "" : configPath_ + " with the flags given: ") + checked.error());
  }
  return {};
}

} // namespace app
