#pragma once
// flyParallel: the distributed frame loop. Rank 0 flies the camera path and
// drives every frame; all ranks draw their shares (ParallelRenderer); rank 0
// writes the frames (PNG, every `config.every`th), one JSON line of
// statistics per rank and frame (stats.jsonl, renamed into place when the
// run is complete), and returns a summary table. Collective: every rank
// calls it with the same configuration.

#include <app/RunConfig.h>

#include <parallel/Communicator.h>
#include <parallel/render/FrameOptions.h>
#include <parallel/render/ParallelRenderer.h>

#include <terrain/CameraPath.h>
#include <terrain/Result.h>
#include <terrain/TileCache.h>
#include <terrain/gl/TerrainRenderer.h>

#include <string>

namespace app {

using parallel::Communicator;
using parallel::ParallelRenderer;

// What flyParallel returns: rank 0's figures of the flight (the other ranks'
// summaries keep the defaults).
struct FlightSummary {
  std::string table;            // rank 0: markdown summary (wall and virtual-cluster frame times, stages, bytes)
  double medianWallMs = 0;      // rank 0
  double medianVirtualMs = 0;   // rank 0
  double maxDifferingShare = 0; // rank 0, with a reference folder: the largest share of differing pixels
  double minPsnr = 99;
};

// The tile cache's and the renderer's options a run configuration sets:
// budgets, storage model, threshold and meshes (the tools add their flags'
// drawing options and page-cache dropping).
struct RunOptions {
  terrain::CacheOptions cache;
  terrain::gl::RenderOptions render;
};
RunOptions runOptions(const RunConfig& config);
// The parallel frame's options: the configuration's names parsed into the
// strategies' ids, once (a configuration checkRunConfig passed has no
// unknown name; others are an error naming the key).
terrain::Result<parallel::FrameOptions> frameOptions(const RunConfig& config);
// This rank's part of the run's parallel frames over its GL renderer.
terrain::Result<std::unique_ptr<ParallelRenderer>> parallelRenderer(Communicator& comm,
                                                                    terrain::gl::TerrainRenderer& renderer,
                                                                    terrain::TileCache& cache, const RunConfig& config,
                                                                    const terrain::gl::RenderOptions& options);

// Every rank but 0: draws its share of the frames rank 0 sets up until rank
// 0 ends the run (ParallelRenderer::stop). How a rank other than 0 takes
// part in flyParallel and in parterra-view's interactive flight.
terrain::Result<void> followFrames(ParallelRenderer& renderer);

// `compareTo`: a folder of reference frames (frame-NNNN.png) to compare the
// written frames with ("" for none).
terrain::Result<FlightSummary> flyParallel(Communicator& comm, ParallelRenderer& renderer,
                                           const terrain::CameraPath& path, const RunConfig& config,
                                           const std::string& outDir, const std::string& compareTo);

} // namespace app
