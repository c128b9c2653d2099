#pragma once
// ViewFlags: parterra-view's command line. The run configuration's flags come
// from its table (RunFlags), as parterra-render's do, over the viewer's
// defaults (viewDefaults); beside them the viewer's own: the store, the
// screenshot (--screenshot-overlay: with the overlay), --frames (quit after
// N), --record (K's keyframe file), --toggle, --ranks (rank colours alone),
// --width/--height (aliases of --size), --config and --set. --path plays
// the path (a built-in or a keyframe file) instead of starting where it starts.
//
// Alone, the flags that configure only a parallel run (the compositor, the
// links, ...) are refused, as --config and --set are; under mpirun the
// layers are those of parterra-render: the file (or, without one, the
// viewer's defaults), the flags given, --set.
//
// One per process, on its main thread; the options it adds point into it, so
// it must outlive the parse.

#include <app/RunConfig.h>
#include <app/RunFlags.h>

#include <parallel/Codec.h>

#include <terrain/Result.h>

#include <CLI/CLI.hpp>

#include <optional>
#include <string>
#include <vector>

namespace app {

// What one parterra-view run does, resolved from its flags.
struct ViewOptions {
  std::string storePath;
  std::string screenshot = "parterra-view.png";       // where P and the last scripted frame write
  int frames = 0;                                     // quit after N frames (a screenshot at the last); 0: never
  bool screenshotOverlay = false;                     // the screenshot as the window shows it, the overlay included
  std::string recordPath = "parterra-view-path.toml"; // where K writes the keyframes recorded
  bool playPath = false; // --path given: play config.path (built-in or keyframe file), Space pauses
  int previewRanks = 4;  // alone: ranks whose shares the rank colours show; under mpirun, the launch's
  // Alone: the codec the C overlay measures (config.codec, never auto).
  std::optional<parallel::CodecId> previewCodec;
  // Toggles the session starts with; rank colours, ROI and full meshes are
  // the configuration's (render.rank_colours, roi, render.meshes).
  bool wireframe = false, lodColours = false, tileBounds = false, freezeSelection = false, showCodec = false;
  bool showHelp = false; // the overlay's lines of the keys (H)
  RunConfig config;
};

// The viewer's run configuration before its flags: sort-last and lod-aware
// (so rank colours show a balanced split from the start), and alone the lz4
// codec (what the C overlay measures); otherwise configs.md's defaults.
RunConfig viewDefaults(bool parallelRun);

class ViewFlags {
public:
  ViewFlags(CLI::App& cli, bool parallelRun);
  // After the parse, on each rank: the options its flags give, or the error
  // (naming the flag) this rank meets; the caller ends every rank together
  // (Tool::everyRankOk). `ranks`: the ranks launched.
  [[nodiscard]] terrain::Result<ViewOptions> resolve(int ranks) const;

private:
  terrain::Result<void> applyToggles(ViewOptions& view) const;
  terrain::Result<void> resolveAlone(ViewOptions& view) const;
  terrain::Result<void> resolveParallel(ViewOptions& view, int ranks) const;

  bool parallelRun_;
  ViewOptions given_; // the viewer's own options, as parsed
  std::string toggles_, configPath_;
  std::vector<std::string> settings_;
  int width_ = 0, height_ = 0;
  CLI::Option* widthOption_ = nullptr;
  CLI::Option* heightOption_ = nullptr;
  CLI::Option* ranksOption_ = nullptr;
  std::optional<RunFlags> runFlags_;
};

} // namespace app
