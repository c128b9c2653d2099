#pragma once
// ParallelRenderer: one frame drawn by every rank of a communicator together
// (thesis ch. 4.2): sort-first vertical strips or sort-last data ranges over
// the per-frame rendering set, then compositing onto rank 0. It joins the
// frame's parts, each testable alone:
//
//   rank 0: FrameCoordinator::header  -- FrameHeader (broadcast) -->
//   every rank: RankFrame::run (share, settle, upload, draw, read back,
//               composite, report)    -- RankReport (gathered) -->
//   rank 0: FrameCoordinator::collect (checks, mesh counts, fills, link
//           model, codec and compositor learning, rank 0's statistics).
//
// See doc/architecture.md for one frame's path, and doc/parallel.md,
// doc/compositing.md and doc/balancing.md for the algorithms.
// One object per rank, used from the thread that owns the rank's renderer
// (the GL context's). It holds references to `comm` and the renderer (over
// GL: the TerrainRenderer and its TileCache), which must outlive it, and owns
// the rank's RankFrame and, on rank 0, the FrameCoordinator.

#include <parallel/CodecChooser.h>
#include <parallel/Communicator.h>
#include <parallel/render/FrameCoordinator.h>
#include <parallel/render/FrameHeader.h>
#include <parallel/render/FrameOptions.h>
#include <parallel/render/RankFrame.h>
#include <parallel/render/RankRenderer.h>
#include <parallel/render/RankStats.h>

#include <terrain/Camera.h>
#include <terrain/Image.h>
#include <terrain/Result.h>
#include <terrain/TileCache.h>
#include <terrain/gl/TerrainRenderer.h>

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace parallel {

// What renderFrame gives for one frame.
struct ParallelFrame {
  terrain::Image image;         // rank 0: the composited frame; elsewhere empty
  std::vector<RankStats> ranks; // rank 0: every rank's statistics, in rank order; elsewhere this rank's
  double virtualFrameMs = 0;    // rank 0: the link model's frame time
};

class ParallelRenderer {
public:
  // Over the GL renderer and its RAM pool (the tools).
  static terrain::Result<std::unique_ptr<ParallelRenderer>>
  create(Communicator& comm, terrain::gl::TerrainRenderer& renderer, terrain::TileCache& cache,
         const FrameOptions& frameOptions, const terrain::gl::RenderOptions& options);
  // Over any rank renderer (tests run the frame in-process on a CPU one).
  // `renderer` must outlive the ParallelRenderer.
  static terrain::Result<std::unique_ptr<ParallelRenderer>>
  create(Communicator& comm, RankRenderer& renderer, const FrameOptions& options, const DrawToggles& toggles = {});
  // Rank 0: the header of the next frame (FrameCoordinator::header); elsewhere an empty one.
  FrameHeader header(int frame, const terrain::Camera& camera);
  // Collective. Rank 0 passes the header (others pass anything: they
  // receive it). Returns with `stop` true when rank 0 ended the run.
  terrain::Result<ParallelFrame> renderFrame(const FrameHeader& header, bool& stop);
  // Rank 0 ends the run: every other rank's renderFrame returns stop.
  void stop();
  // Rank 0: how the next headers' frames are drawn. At first as the run
  // configuration and the render options say (rank colours, ROI; wireframe,
  // LOD colours, tile bounds).
  void setToggles(const DrawToggles& toggles) { toggles_ = toggles; }

  const terrain::RenderingSet& lastSet() const { return frame_->set(); }
  // Rank 0: the configured compositor ("auto" when picked per frame), what
  // it measured, and the codec chooser (null for a fixed codec).
  std::string_view compositorName() const;
  std::vector<std::pair<std::string, double>> compositingEstimates() const;
  const CodecChooser* codecChooser() const;
  std::array<std::uint8_t, 4> background() const { return background_; }

private:
  ParallelRenderer(Communicator& comm, const FrameOptions& options) : comm_(comm), options_(options) {}
  Communicator& comm_;
  FrameOptions options_;
  std::unique_ptr<GlRankRenderer> gl_; // create() over GL: the adapter the frame draws through
  DrawToggles toggles_;
  std::unique_ptr<RankFrame> frame_;
  std::unique_ptr<FrameCoordinator> coordinator_; // rank 0
  Preselection pre_;                              // rank 0: what header() did for the frame it set up
  std::array<std::uint8_t, 4> background_{0, 0, 0, 255};
};

} // namespace parallel
