#pragma once
// One frame's statistics on one rank: one JSON line each (stats.jsonl).
//
// Stage names are the thesis's (ch. 4-5): clear, draw, readback, compress,
// transmit, wait, decompress, composite, assemble; before them select,
// upload (GPU uploads and the fetch hand-off) and fetch_wait (only when a
// frame waits for its tiles). On one rank the compositing stages are 0.
// Times are milliseconds; `virtual_frame_ms` is the frame time N one-core
// nodes on the modelled network would see (parallel runs only).

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace terrain {

struct FrameStats {
  int frame = 0;
  int rank = 0;
  double selectMs = 0;
  double fetchWaitMs = 0; // time spent waiting for tiles (only complete renders wait)
  double uploadMs = 0;
  double clearMs = 0;
  double drawMs = 0;
  double readbackMs = 0;
  double compressMs = 0;
  double transmitMs = 0;
  double waitMs = 0;
  double decompressMs = 0;
  double compositeMs = 0;
  double assembleMs = 0;
  std::string compositor;     // the algorithm that composited this frame (parallel runs)
  std::string codec;          // the image codec of this frame's messages (parallel runs)
  double codecRatio = 0;      // this rank's messages: bytes uncoded / bytes sent (0: it sent none)
  double roiMs = 0;           // region of interest: the occupancy mask and the split (0: not run)
  int roiRegions = -1;        // rectangles read back after detection; -1: no detection this frame
  std::int64_t roiPixels = 0; // pixels read back (the whole window without ROI)
  // Load balancing (parallel runs): the balancer, this rank's time of the
  // stages its share drives (select .. read-back, fetch waits: what the
  // virtual cluster replays), its emulated slowdown; rank 0 also has the
  // frame's split bounds (sort-first columns, sort-last range bounds), the
  // imbalance (slowest rank's render_ms over the mean) and its own cost.
  std::string balancer;
  double renderMs = 0;
  double slowdown = 1;
  std::vector<double> bounds;
  double imbalance = 0;
  double balanceMs = 0;
  double fillWeight = 0;     // rank 0: the fill weight the balancer used (lod-aware, cache-aware; fitted with auto)
  double frameMs = 0;        // wall time of the whole frame on this rank
  double virtualFrameMs = 0; // modelled cluster frame time (rank 0 of a parallel run)
  // Per stage as the trace holds it, in the order the stages ran: process
  // CPU time of compute stages (on a one-core node, the stage's time), wall
  // time blocked or posting for transmit and wait. What the model replays.
  std::vector<std::pair<std::string, double>> tracedMs;
  std::uint64_t bytesSent = 0;
  std::uint64_t bytesReceived = 0;
  std::int64_t triangles = 0; // drawn by this rank
  // What the whole rendering set costs as this rank prices it: each tile's
  // adaptive mesh at its tolerance, from the mesh counts it holds (rank 0
  // of a parallel run: every rank's), estimated for tiles none has loaded.
  std::int64_t setTriangles = 0;
  // Pixels of its drawn tiles' screen rectangles within its window, summed
  // (overlaps counted each time): the fill the balancers' fill_weight prices.
  std::int64_t sharePixels = 0;
  // With fill = "fragments": the fragments its drawing passed the depth
  // test with (an occlusion query per tile); -1: not measured.
  std::int64_t fragments = -1;
  int tiles = 0;         // drawn by this rank (substitutes included)
  int substitutions = 0; // tiles drawn from a resident ancestor's sub-grid
  int missing = 0;       // tiles with nothing resident to draw them from
  std::vector<int> tilesPerLevel;
  std::vector<std::int64_t> hits; // RAM pool, this frame, per level
  std::vector<std::int64_t> misses;
  std::uint64_t bytesRead = 0; // store bytes read by the loaders this frame
  double maxScreenError = 0;
  std::uint64_t setHash = 0;    // fingerprint of the frame's rendering set (parallel runs: equal on every rank)
  int uploads = 0;              // tiles uploaded this frame
  int rebuilds = 0;             // meshes rebuilt with a neighbour's samples for their edge normals
  std::size_t fetchPending = 0; // tiles wanted but not yet on the GPU
  std::uint64_t gpuBytes = 0;
  std::uint64_t ramBytes = 0;
  std::string json() const;
};

// Summaries of per-frame figures (0 for none): the median, and the value at
// fraction p of the sorted figures (the nearest rank).
double median(std::vector<double> values);
double percentile(std::vector<double> values, double p);

} // namespace terrain
