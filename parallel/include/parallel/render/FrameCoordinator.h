#pragma once
// FrameCoordinator: rank 0's part of a parallel frame, apart from its own
// rank's stages (RankFrame). Before a frame it writes the header: the
// compositor (fixed, or under auto the link model's choice first, then each
// other once, then the fastest measured, probing the others every 16
// frames), the codec (fixed, or CodecChooser's pick and probes), and the
// decomposition, from the configured balancer's split of the frame's
// rendering set with every rank's last report. After the frame it takes
// every rank's RankReport, checks each (RankReport::parse), merges their
// mesh counts and fill records into rank 0's tables, replays the traces on
// the link model (the frame time N one-core nodes on the modelled network
// would see), lets the codec chooser and the compositor estimates learn from
// it, and completes rank 0's statistics (virtual time, imbalance, bounds).
//
// Only rank 0 has one; used from its frame-loop thread.

#include <parallel/CodecChooser.h>
#include <parallel/Compositor.h>
#include <parallel/Decomposition.h>
#include <parallel/LinkModel.h>
#include <parallel/ScalingModel.h>
#include <parallel/render/FrameHeader.h>
#include <parallel/render/RankFrame.h>
#include <parallel/render/RankRenderer.h>
#include <parallel/render/RankReport.h>

#include <loadbalance/Balancer.h>
#include <loadbalance/FillShares.h>

#include <terrain/Result.h>

#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace parallel {

// Every rank's figures of one frame, as rank 0 collected them.
struct CollectedFrame {
  std::vector<RankStats> ranks; // in rank order; rank 0's completed with the frame's figures
  double virtualFrameMs = 0;    // the link model's frame time
};

// mode = "auto": the configuration the frames run now, what chose it, and
// the ranks' last measurements the model's rates are fitted on.
struct AutoState {
  Mode mode = Mode::SortFirst; // frame 0 (nothing measured yet): sort-first, which needs no compositor
  int groups = 1;
  CompositorId compositor = CompositorId::serial;
  std::vector<int> radices; // radix-k: the factors the model found fastest for the whole frame
  CodecFigures codec;       // the codec the choice was priced with (codec = "auto"; else raw)
  int checked = -1;         // the frame of the last check (-1: none yet)
  bool report = false;      // this frame's statistics carry the check
  std::string choice; // the check's: what it runs (with the codec it was priced with; the chooser picks each frame's)
  std::vector<std::pair<std::string, double>> predictedMs;
  std::vector<std::vector<RankSample>> samples; // the last frames', every rank's
};

// Holds a reference to rank 0's RankRenderer, which must outlive it; owns the
// compositors, the balancer and the codec chooser.
class FrameCoordinator {
public:
  // `renderer`: rank 0's (it selects the frame's set and holds the mesh
  // counts the other ranks report into).
  FrameCoordinator(RankRenderer& renderer, const FrameOptions& options, int ranks);

  // The header of frame `frame` (see above), drawn as `toggles` say; what
  // the split did goes to `pre`, which rank 0's RankFrame uses.
  FrameHeader header(int frame, const terrain::Camera& camera, const DrawToggles& toggles, Preselection& pre);
  // After every rank ran `header`'s frame: their reports (rank order).
  terrain::Result<CollectedFrame> collect(const FrameHeader& header,
                                          const std::vector<std::vector<std::byte>>& reports);

  // The configured compositor ("auto" when one is picked per frame).
  std::string_view compositorName() const;
  // Compositing time per candidate as measured (ms; 0: not yet).
  std::vector<std::pair<std::string, double>> compositingEstimates() const;
  // codec = "auto": the chooser and what it learned (null for a fixed codec).
  const CodecChooser* codecChooser() const { return codecs_ ? &*codecs_ : nullptr; }

private:
  // The compositor of the next frame.
  CompositorId pickCompositor(int frame);
  // A balancer's split of `tiles` into `parts`: strips (columns) or ranges
  // (tile parts), from the last frame's bounds of the same parts (splits
  // or ranges; empty: none) and the parts' last reports.
  struct Split {
    std::vector<int> bounds; // parts + 1, rising from 0 to length
    int length = 0;          // the axis
  };
  Split split(loadbalance::Balancer& balancer, const std::vector<terrain::RenderTile>& tiles, bool strips, int parts,
              const std::vector<std::int32_t>& lastSplits, const std::vector<double>& lastRanges,
              const std::vector<loadbalance::RankReport>& reports, const terrain::Camera& camera) const;
  // A split's bounds as positions in [0, 1] (equal ranges on an empty axis), appended.
  static void appendRanges(std::vector<double>& ranges, const Split& split, int parts);
  // Hybrid: the strips across the groups, then each group's ranges of its strip's tiles.
  void splitHybrid(FrameHeader& h, const terrain::RenderingSet& set);

  // Every 16 frames (the first once frame 0 is measured): the candidate with
  // the least predicted frame time, kept unless it is 5 % slower than another.
  // `columns`: the set on sort-first's axis where the frame has it already (record_set); else made here.
  void chooseAuto(int frame, const terrain::RenderingSet& set, const terrain::Camera& camera,
                  const std::vector<loadbalance::Tile>* columns);
  // After a frame: every rank's window, share and time, for the next check's rates.
  void sampleRanks(const FrameHeader& h, const std::vector<RankReport>& reports);
  // Records what every checked report brought: mesh counts, fills, the balancing reports.
  void adopt(std::vector<RankReport>& reports);
  // Radix-k's factors for the frame `h` describes (empty: not radix-k).
  std::vector<std::int32_t> radicesFor(const FrameHeader& h) const;
  // The options every balancer of this coordinator is made with.
  loadbalance::BalancerOptions balancerOptions() const;
  // Hybrid in `groups` groups: the layout and a fresh balancer per group's ranges.
  void setGroups(int groups);

  RankRenderer& renderer_;
  FrameOptions options_;
  int ranks_;
  std::vector<std::unique_ptr<Compositor>> candidates_; // serial, direct-send, binary-swap, radix-k
  struct Estimate {
    double ms = 0;
    int samples = 0;
    int lastUsed = -1000;
  };
  std::vector<Estimate> estimates_;
  int planned_ = 0;                                 // the link model's first choice (compositor auto)
  std::optional<CodecChooser> codecs_;              // codec = "auto"
  std::unique_ptr<loadbalance::Balancer> balancer_; // sort-first, sort-last; hybrid: the strips
  std::vector<std::unique_ptr<loadbalance::Balancer>> groupBalancers_; // hybrid: each group's ranges
  HybridLayout layout_;                                                // hybrid's groups (else 1 group)
  std::optional<AutoState> auto_;                                      // mode = "auto"
  std::vector<loadbalance::RankReport> reports_;                       // every rank's last
  FrameHeader last_;                                                   // the last header's bounds
  std::vector<loadbalance::Tile> recorded_; // options.recordSet: the set of the frame in flight
  loadbalance::FillShares fillShares_;      // fill = "fragments": every rank's measured tiles
};

} // namespace parallel
