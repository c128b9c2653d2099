#pragma once
// Opening a run on every rank, one step at a time, each step checked on
// every rank (Tool::everyRankOk), so a step that fails anywhere ends the run
// everywhere with rank 0 naming who failed and why:
//
//   openStore     the tile store and the camera path (config.path);
//   openRenderer  a lock on the output folder (rank 0: a second run into it
//                 is refused, naming this one), the offscreen GL context (recorded with the configuration
//                 in OUT/run.json, rank 0 printing every rank's), the RAM
//                 pool and the renderer, and with `prime` the coarse levels.
//
// Then one rank flies alone (flyOneRank) or all ranks fly together
// (FrameLoop.h: parallelRenderer, flyParallel).

#include <app/RunConfig.h>
#include <app/Tool.h>

#include <terrain/CameraPath.h>
#include <terrain/Process.h>
#include <terrain/Result.h>
#include <terrain/TileCache.h>
#include <terrain/TileStore.h>
#include <terrain/gl/OffscreenContext.h>
#include <terrain/gl/TerrainRenderer.h>

#include <cstdio>
#include <memory>
#include <optional>
#include <string>

namespace app {

// What openStore and then openRenderer open on one rank, used on the thread that opened
// it (its GL context is current there). It owns everything it holds; the members are
// destroyed in reverse order, the renderer first and the store last.
struct Run {
  std::optional<terrain::OutputLock> outputLock; // rank 0: OUT/.parterra.lock while the run writes OUT
  std::string storePath;
  std::unique_ptr<terrain::TileStore> store;
  std::optional<terrain::CameraPath> path;
  std::unique_ptr<terrain::gl::OffscreenContext> context;
  std::unique_ptr<terrain::TileCache> cache;
  std::unique_ptr<terrain::gl::TerrainRenderer> renderer;
};

// What makes two copies of a store the same store, as lines of text (for
// Tool::agree): the grid, the heights' scale, the frame, and fingerprints of
// the manifest (without its generator and date) and of the index.
std::string storeIdentity(const terrain::TileStore& store);

// Whether the frames in `compareTo` (a folder of frame-NNNN.png, empty:
// none) can be compared with this run's: its first frame is there and has
// the run's size. Before rendering, so a mismatch is an error, not a PSNR.
terrain::Result<void> checkComparable(const std::string& compareTo, const RunConfig& config);

// The frames are drawn, but they are not what the store holds: a failed
// run, said as one. "" when every tile read; else the error, its reads
// named by the warnings before it.
std::string readFailures(const terrain::TileCache& cache);

// false: a rank failed (rank 0 said why). openStore also checks that every
// rank opened the same store (storeIdentity).
bool openStore(const Tool& tool, const std::string& storePath, const RunConfig& config, Run& run);
bool openRenderer(const Tool& tool, const RunConfig& config, const terrain::CacheOptions& cache,
                  const terrain::gl::RenderOptions& options, const std::string& outDir, bool prime, Run& run);

// One rank flies the path (terrain::gl::flyPath: frames, stats.jsonl) and
// prints the summary (settling, memory, median and 99th percentile) to
// `out`, and with `compareTo` the difference against its frames. An error:
// the flight failed, or tiles could not be read (the frames are written).
terrain::Result<void> flyOneRank(const Tool& tool, Run& run, const RunConfig& config,
                                 const terrain::CacheOptions& cacheOptions, const terrain::gl::RenderOptions& options,
                                 const std::string& outDir, const std::string& compareTo, std::FILE* out);

// Every rank flies the path together (parallelRenderer, flyParallel);
// rank 0 prints the summary table. Returns the exit status; a failed frame
// aborts every rank.
int flyRanks(const Tool& tool, Run& run, const RunConfig& config, const terrain::gl::RenderOptions& options,
             const std::string& outDir, const std::string& compareTo);

} // namespace app
