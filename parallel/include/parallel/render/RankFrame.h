#pragma once
// RankFrame: one rank's part of a parallel frame (thesis ch. 4.2), as named
// stages, from the frame header rank 0 broadcast to this rank's report:
//
//   share      select the frame's rendering set from the camera alone (the
//              same set on every rank, so LOD agrees across strip seams and
//              ranges) and take this rank's share of it (shareOf);
//   settle     with wait_for_tiles (or complete), wait for the share's tiles;
//   upload     prepare the share: upload what arrived, ask for the rest;
//   draw       clear the window (sort-first: the strip; sort-last: the
//              frame) and draw the share, tinted with rank colours;
//   read back  with ROI only the blocks that hold drawn pixels (Roi.h),
//              else the whole window: colour, and depth in sort-last;
//   composite  the frame's compositor brings every rank's pixel regions to
//              rank 0 in the frame's codec (hybrid: within each group to
//              its leader, then the leaders' strips to rank 0);
//   report     after the frame (not timed): the codec probes, the
//              statistics by layer, the balancing report, the new mesh
//              counts and fill records, and the trace, as a RankReport.
//
// Stage CPU times go to the frame's trace (what the link model replays);
// a rank's emulated slowdown scales upload .. read-back. The renderer is
// reached only through RankRenderer, so the frame runs in-process on a CPU
// renderer as well as on GL. One object per rank, on that rank's thread;
// collective only in the composite stage.

#include <parallel/Communicator.h>
#include <parallel/Compositor.h>
#include <parallel/Roi.h>
#include <parallel/render/FrameHeader.h>
#include <parallel/render/FrameOptions.h>
#include <parallel/render/RankRenderer.h>
#include <parallel/render/RankReport.h>

#include <terrain/Image.h>
#include <terrain/Result.h>

#include <array>
#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

namespace parallel {

// What rank 0's coordinator did for a frame before its header went out: the
// set it selected (every rank selects the same one) and the split's cost.
struct Preselection {
  int frame = -1;
  terrain::RenderingSet set;
  double selectMs = 0;   // rank 0's CPU time selecting it
  double balanceMs = 0;  // the balancer's CPU time
  double fillWeight = 0; // the fill weight the split used
};

// The three compositors a header's `compositor` index picks from, in order:
// serial, direct-send, binary-swap (the same list on every rank).
std::vector<std::unique_ptr<Compositor>> compositorCandidates(const CompositorOptions& options);
// The options every rank's compositors are made with for a run on `ranks` ranks.
CompositorOptions compositorOptions(const FrameOptions& options, int ranks);

// What run() gives for one frame.
struct RankOutcome {
  terrain::Image image; // rank 0: the composited frame; elsewhere empty
  RankReport report;    // this rank's, for rank 0
};

// Holds references to `comm` and `renderer`, which must outlive it; owns this
// rank's compositors and its ROI history.
class RankFrame {
public:
  // `background`: the sky as the renderer clears it (every compositor fills it in where no rank drew).
  RankFrame(Communicator& comm, RankRenderer& renderer, const FrameOptions& options,
            std::array<std::uint8_t, 4> background);

  // This rank's stages of frame `header` (parsed and checked), collective
  // in the compositing. `pre`: rank 0's preselection for this frame, or
  // null. `startedMs`: the wall time the frame began (before the header's
  // broadcast), for frame_ms where nothing is timed after it.
  terrain::Result<RankOutcome> run(const FrameHeader& header, Preselection* pre, double startedMs);
  const terrain::RenderingSet& set() const { return set_; }

private:
  struct Work; // one frame's state between the stages
  terrain::Result<void> share(const FrameHeader& h, Preselection* pre, Work& w);
  terrain::Result<void> upload(Work& w);
  void draw(const FrameHeader& h, Work& w);
  void readBack(const FrameHeader& h, Work& w);
  terrain::Result<terrain::Image> composite(const FrameHeader& h, Work& w);
  // Hybrid: the strip composited within the group, then the groups' strips assembled at rank 0.
  terrain::Result<terrain::Image> compositeHybrid(const FrameHeader& h, Compositor& compositor, Work& w);
  RankReport report(const FrameHeader& h, Work& w);
  // The compositor of frame `h`: radix-k with the header's factors (made
  // once per factorisation), or the candidate of its kind.
  Compositor& compositorOf(const FrameHeader& h);
  // After the frame: one codec (a bit of the header's probes) on a sample of this rank's own image.
  CodingSample probeCodec(CodecId codec, const PartialImage& partial) const;

  Communicator& comm_;
  RankRenderer& renderer_;
  FrameOptions options_;
  std::vector<std::unique_ptr<Compositor>> compositors_;
  std::map<std::vector<std::int32_t>, std::unique_ptr<Compositor>> radixK_; // by the header's factors
  std::array<std::uint8_t, 4> background_;
  bool reportHeld_ = false; // the balancer reads the tiles each rank holds (Balancer::needsResidency)
  double slowdown_ = 1;     // this rank's emulated factor on upload .. read-back
  RoiTracker roiTracker_;
  RoiOptions roiOptions_;
  terrain::RenderingSet set_;
  std::int64_t loadsBefore_ = 0, tilesLoaded_ = 0; // the pool's loads: before this frame, in it
};

} // namespace parallel
