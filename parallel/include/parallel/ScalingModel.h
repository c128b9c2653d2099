#pragma once
// ScalingModel: the frame time of N one-core (or one-GPU) nodes predicted
// from a one-rank trace, for any mode, group count, compositor and network.
//
// The trace: a one-rank parallel run's statistics (`mpirun -n 1
// parterra-render --mode sort-last --record-set`): per frame the rendering
// set (each tile's screen columns, triangles, stored bytes and footprint in
// the viewport) and the traced CPU time of the rank's stages.
//
// The prediction, per frame:
//  1. the rates: clearing per window pixel as the trace measured it, and the
//     rest of the frames' render time (upload .. read-back, CPU) fitted as
//     triangles x b + footprint pixels x c (least squares through 0,
//     non-negative, or one of the two terms when that fits better;
//     fitRates), select time apart; (A term per tile drawn made the fit of
//     a few frames unstable and the 2-6-rank validation worse.) A one-rank trace has one
//     window size, so no other window term can be told from it; on llvmpipe
//     the rest scales with the share (the ranks of a sort-last run draw
//     their sixth in about a sixth of the time);
//  2. the split, as the run would make it: the configured balancer on the
//     trace's set (sort-first columns, sort-last ranges of tile parts,
//     hybrid both), and each rank's share of triangles (a strip draws every
//     tile it meets whole, a range its part) and of footprint (by columns
//     and parts);
//  3. each rank's trace: select, then its render time at the rates, then
//     the compositor's planned events (Compositor::plan; hybrid: each
//     group's plan on the strip, then the leaders' serial assembly), replayed
//     on the link model (LinkModel.h: one transfer at a time per link
//     direction, latency per message, many-to-one into one port).
// Drawing only: the slowest rank's select + render. Codecs by their
// figures (Scenario::codec: the bytes scaled by its ratio, its coding
// times); not modelled: ROI (full windows), fetches (a trace with --complete).

#include <parallel/CodecChooser.h> // CodecFigures
#include <parallel/Compositor.h>
#include <parallel/LinkModel.h>
#include <parallel/Mode.h>

#include <loadbalance/Balancer.h>

#include <terrain/Result.h>

#include <optional>
#include <string>
#include <vector>

namespace parallel {

// One frame of a one-rank trace.
struct TraceFrame {
  int frame = 0;
  int width = 0, height = 0;
  std::vector<loadbalance::Tile> tiles; // the set on sort-first's axis: begin/end are columns
  double selectMs = 0;                  // CPU: selecting the set
  double renderMs = 0;                  // CPU: upload, clear, draw, ROI, read-back (colour and depth)
  double clearMs = 0;                   // CPU: of which clearing the window
  double assembleMs = 0;                // CPU: assembling its own frame as the final image (compositing on one rank)
  double triangles() const;
  double pixels() const; // of the tiles' footprints
};

// What a rank's render stages cost (CPU ms).
struct RenderRates {
  double msPerWindowPixel = 0; // clearing, per pixel of its window
  double msPerTriangle = 0;
  double msPerPixel = 0; // filling, per pixel of footprint drawn
  double selectMs = 0;   // every rank selects the whole set (median of the trace)
  // The compositors' CPU rates are ScheduleModel's for merging and for
  // coding and parsing messages (measured here at 1280x1024); the assembly
  // of root's image is the trace's own (one rank assembles its frame: 2.6 ns
  // a byte at 1280x1024 here, 9x the coding's; priced as every copy, it made
  // every prediction 30-50 % too slow).
  double assembleNsPerByte = -1; // < 0: ScheduleModel's copyNsPerByte
  double ms(double windowPixels, double triangles, double pixels) const {
    return msPerWindowPixel * windowPixels + msPerTriangle * triangles + msPerPixel * pixels;
  }
};
// Fitted on the frames (see above); with one frame, triangles alone.
RenderRates fitRates(const std::vector<TraceFrame>& frames);

// What one rank of a parallel frame did: its window, its share, its time.
struct RankSample {
  double windowPixels = 0;
  double triangles = 0;
  double pixels = 0;   // of its share's footprints in its window
  double renderMs = 0; // CPU: fetch .. read-back
  double selectMs = 0;
};
// Fitted on a run's own ranks (FrameCoordinator under mode = "auto"): their
// windows differ (strips), so here the window term is fitted with the
// others: renderMs = window x a + triangles x b + pixels x c, non-negative,
// the best of the subsets the samples tell apart. Compositing rates stay
// ScheduleModel's.
RenderRates fitRates(const std::vector<RankSample>& samples);

// One configuration of N nodes.
struct Scenario {
  Mode mode = Mode::SortLast;
  int ranks = 1;
  int groups = 1;                         // hybrid
  std::optional<CompositorId> compositor; // sort-last, hybrid's groups; empty: autoChoice's
  std::vector<int> radices; // radix-k: its factors; empty: each factorisation tried, the fastest whole frame kept
  loadbalance::BalancerId balancer = loadbalance::BalancerId::staticSplit;
  int tileParts = 16;
  LinkModel link;
  CodecFigures codec; // the compositing messages' (sort-first's strips included)
};
// "sort-last 6 direct-send", "hybrid 6 (3x2) radix-k", "sort-first 3 lz4" ...
std::string describe(const Scenario& s);

struct Prediction {
  double frameMs = 0;     // the replayed frame
  double drawMs = 0;      // the slowest rank's select + render
  double bytesSent = 0;   // over every rank
  std::string compositor; // what composited (auto: its choice; radix-k with its factors)
  std::vector<int>
      radices; // radix-k: the factors replayed (the fastest whole frame's, when the scenario left them open)
};

// The frame on `s`'s nodes; an error for a scenario that cannot run
// (hybrid groups that do not divide the ranks, a replay that fails).
terrain::Result<Prediction> predict(const TraceFrame& frame, const RenderRates& rates, const Scenario& s);

} // namespace parallel
