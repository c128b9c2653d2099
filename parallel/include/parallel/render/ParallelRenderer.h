#pragma once
// ParallelRenderer: one frame drawn by every rank of a communicator together
// (thesis ch. 4.2): sort-first vertical strips or sort-last data ranges over
// the per-frame rendering set, then compositing onto rank 0.
//
// Per frame, collectively:
//  1. rank 0 broadcasts the frame header: frame number, camera, mode and the
//     decomposition (strip splits or range bounds); every rank checks it;
//  2. every rank selects the same rendering set from the camera and options
//     alone (no rank's GPU residency enters it), so LOD, which uses the full
//     viewport's pixel size, agrees across strip seams and ranges;
//  3. each rank takes its share: the tiles whose screen rectangle meets its
//     strip (sort-first), or whose cost midpoint lies in its range of the set
//     laid on [0, 1] by triangle cost in the set's Z order (sort-last);
//  4. it prepares and draws its share (a tile not on its GPU is drawn from
//     its nearest resident ancestor's sub-grid), reads back its strip
//     (colour) or the full frame (colour and depth);
//  5. with `roi`, the GPU marks the 16x16 blocks that hold drawn pixels and
//     only a few rectangles around them are read back (Roi.h); the
//     compositor brings the pixel regions to rank 0 in the frame's codec
//     (depth test with the shared reversed-Z mapping, ties to the lower rank);
//  6. every rank's trace (stage CPU times, transfers) goes to rank 0, whose
//     link model replays them: the frame time N one-core nodes on the
//     modelled network would see; with its balancing report (times,
//     triangles, bytes loaded and, for cache-aware, the tiles it holds),
//     from which rank 0's balancer (loadbalance/) splits the next frame,
//     and the mesh counts of the tiles it loaded (MeshCounts.h), with which
//     rank 0 costs the next sets by what their adaptive meshes draw.
// One object per rank, used from the thread that owns the GL context.

#include <parallel/Codec.h>
#include <parallel/CodecChooser.h>
#include <parallel/Communicator.h>
#include <parallel/Compositor.h>
#include <parallel/LinkModel.h>
#include <parallel/Roi.h>
#include <parallel/RunConfig.h>
#include <parallel/Trace.h>

#include <terrain/Camera.h>
#include <terrain/FrameStats.h>
#include <terrain/Image.h>
#include <terrain/Result.h>
#include <terrain/TileCache.h>
#include <terrain/gl/TerrainRenderer.h>

#include <loadbalance/Balancer.h>
#include <loadbalance/FillShares.h>

#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace parallel {

// What a viewer switches between frames, sent in every header so that every
// rank draws the frame alike (parterra-view's keys 1, 2, 3, 4 and R).
struct DrawToggles {
  bool wireframe = false;
  bool lodColours = false;
  bool tileBounds = false;
  bool rankColours = false; // each rank tints its tiles (thesis fig. 5.12)
  bool roi = false;         // region-of-interest read-back (RunConfig::roi)
  std::uint8_t bits() const;
  static DrawToggles fromBits(std::uint8_t bits); // bits() of a DrawToggles; higher bits are ignored
  bool operator==(const DrawToggles&) const = default;
};

// What rank 0 sends every rank before a frame.
struct FrameHeader {
  std::int32_t frame = 0;
  bool stop = false; // no frame: the run ends
  terrain::Camera camera;
  Mode mode = Mode::Single;
  std::vector<std::int32_t> splits; // sort-first: N + 1 column bounds, 0 .. width
  std::vector<double> ranges;       // sort-last: N + 1 range bounds, 0 .. 1
  std::uint8_t compositor = 0;      // index into ParallelRenderer::candidates (rank 0 picks it)
  CodecId codec = CodecId::none;    // the codec of every compositing message (rank 0 picks it under auto)
  std::uint16_t probes = 0;         // codec = auto: bit c: after the frame every rank tries codec c on its image
  DrawToggles toggles;              // how the frame is drawn and read back
  std::vector<std::byte> serialise() const;
  // Checks every field (sizes, finite numbers, bounds in order) against the run.
  static terrain::Result<FrameHeader> parse(const std::vector<std::byte>& bytes, int ranks);
};

struct ParallelFrame {
  terrain::Image image;                   // rank 0: the composited frame; elsewhere empty
  std::vector<terrain::FrameStats> ranks; // this rank's statistics
  std::vector<std::string> rankLines;     // rank 0: every rank's statistics as JSON lines, in rank order
  double virtualFrameMs = 0;              // rank 0: the link model's frame time
};

class ParallelRenderer {
public:
  static terrain::Result<std::unique_ptr<ParallelRenderer>> create(Communicator& comm,
                                                                   terrain::gl::TerrainRenderer& renderer,
                                                                   terrain::TileCache& cache, const RunConfig& config,
                                                                   const terrain::gl::RenderOptions& options);
  // Rank 0: the header of the next frame with this run's decomposition and
  // compositor. With `compositor = "auto"` in sort-last, rank 0 picks it per
  // frame: first the link model's plan (autoChoice), then each other
  // algorithm once, then the one whose measured compositing time is lowest
  // (running mean), probing the others again every 16 frames as the images
  // change. Compositing time is the modelled frame time beyond the slowest
  // rank's drawing (select .. readback): what the algorithm adds.
  //
  // With `codec = "auto"`, rank 0 also picks the codec (CodecChooser.h):
  // after every frame (outside the timed part) each rank codes and decodes a
  // quarter of the rows of each of its regions once more with the header's
  // probes (after the first frame every codec, then one a frame in turn) and
  // reports them with its messages' bytes as sent; rank 0 replays the frame
  // once per codec with its messages re-coded and the next frame uses the
  // fastest. The lossy codecs compete only with `lossy = true`; the first
  // frame uses lz4.
  //
  // The decomposition comes from the configured balancer (loadbalance/):
  // rank 0 selects the frame's rendering set here (the same set every rank
  // selects) and gives it, with every rank's last report, to the balancer;
  // the selection and the balancer's CPU time are rank 0's in the frame's
  // trace. Sort-last ranges are over the set's tiles by count, in Z order:
  // bound b of a set of n tiles is the position b / n.
  FrameHeader header(int frame, const terrain::Camera& camera);
  // Collective. Rank 0 passes the header (others pass anything: they
  // receive it). Returns false in `stop` when rank 0 ended the run.
  terrain::Result<ParallelFrame> renderFrame(const FrameHeader& header, bool& stop);
  // Rank 0 ends the run: every other rank's renderFrame returns stop.
  void stop();
  // Rank 0: how the next headers' frames are drawn. At first as the run
  // configuration and the render options say (rank colours, ROI; wireframe,
  // LOD colours, tile bounds).
  void setToggles(const DrawToggles& toggles) { toggles_ = toggles; }

  // The share of `set` rank `rank` draws under `header`, sort-last's tiles
  // cut into `tileParts` units (tests: shares cover the rendering set, each
  // tile's parts exactly once).
  static std::vector<terrain::RenderTile> share(const terrain::RenderingSet& set, const FrameHeader& header, int rank,
                                                int tileParts);
  const terrain::RenderingSet& lastSet() const { return set_; }
  // The configured compositor ("auto" when rank 0 picks per frame).
  std::string_view compositorName() const;
  // Compositing time per candidate as rank 0 measured it (ms; 0: not yet).
  std::vector<std::pair<std::string, double>> compositingEstimates() const;
  // codec = "auto": rank 0's choice and what it learned (null for a fixed codec).
  const CodecChooser* codecChooser() const { return codecs_ ? &*codecs_ : nullptr; }
  std::array<std::uint8_t, 4> background() const { return background_; }

private:
  ParallelRenderer(Communicator& comm, terrain::gl::TerrainRenderer& renderer, terrain::TileCache& cache,
                   const RunConfig& config, const terrain::gl::RenderOptions& options);
  Communicator& comm_;
  terrain::gl::TerrainRenderer& renderer_;
  terrain::TileCache& cache_;
  RunConfig config_;
  terrain::gl::RenderOptions options_;
  DrawToggles toggles_;
  std::vector<std::unique_ptr<Compositor>> candidates_; // serial, direct-send, binary-swap
  int fixed_ = -1;                                      // the configured one; -1: auto
  struct Estimate {
    double ms = 0;
    int samples = 0;
    int lastUsed = -1000;
  };
  std::vector<Estimate> estimates_;
  int planned_ = 0; // the link model's first choice
  // Of `order`: the first never measured, else the lowest measured time,
  // or every 16 frames the one measured longest ago; marks it used in `frame`.
  static int chooseMeasured(const std::vector<int>& order, std::vector<Estimate>& estimates, int frame);
  // After the frame: one codec (a bit of header.probes) on a sample of this rank's own image.
  CodingSample probeCodec(CodecId codec, const PartialImage& partial) const;
  int fixedCodec_ = -1;                // the configured codec; -1: auto
  std::optional<CodecChooser> codecs_; // rank 0, codec = "auto"
  // Load balancing (rank 0): the strategy, every rank's last report, the
  // last header's bounds, and what header() did for the frame it set up.
  std::unique_ptr<loadbalance::Balancer> balancer_;
  std::vector<loadbalance::RankReport> reports_;
  FrameHeader last_;
  int preselected_ = -1; // the frame whose rendering set header() selected into set_
  double headerSelectMs_ = 0, balanceMs_ = 0;
  double fillWeight_ = 0;                          // the fill weight the balancer used for the frame header() set up
  loadbalance::FillShares fillShares_;             // fill = "fragments": every rank's measured tiles
  double slowdown_ = 1;                            // this rank's emulated factor on upload .. read-back
  std::int64_t loadsBefore_ = 0, tilesLoaded_ = 0; // the pool's loads: before this frame, in it
  loadbalance::Frame balanceFrame(const FrameHeader& h) const;
  // The frame's rendering set, costed with this rank's mesh counts (the same tiles on every rank).
  terrain::RenderingSet selectSet(const terrain::Camera& camera) const;
  // This rank's report of the frame just drawn (after it: not timed).
  loadbalance::RankReport report(const Trace& trace, const terrain::FrameStats& stats) const;
  RoiTracker roiTracker_;
  RoiOptions roiOptions_;
  LinkModel link_;
  terrain::RenderingSet set_;
  std::array<std::uint8_t, 4> background_{0, 0, 0, 255};
};

} // namespace parallel
