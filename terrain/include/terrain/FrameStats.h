#pragma once
// One frame's statistics on one rank, of the single-rank stages: one JSON
// line each (stats.jsonl). A parallel run's line adds the compositing and
// balancing figures (parallel::RankStats, loadbalance::BalanceStats) and is
// written by parallel::statsLine, around this struct's two groups of fields.
//
// Stage names are the thesis's (ch. 4-5): select, upload (GPU uploads and
// the fetch hand-off), fetch_wait (only when a frame waits for its tiles),
// clear, draw, readback; after them a parallel run's compress, transmit,
// wait, decompress, composite and assemble (0 in a single-rank line).
// Times are milliseconds.

#include <nlohmann/json_fwd.hpp>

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
  double frameMs = 0;         // wall time of the whole frame on this rank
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
  // The single-rank line: the stages, the compositing stages and
  // transfers as 0, the frame time and the counts.
  std::string json() const;
  // The line's two groups, for a writer that puts other layers' fields
  // between them: frame, rank and the stages select_ms .. readback_ms; and
  // the counts, triangles .. ram_bytes.
  void writeStages(nlohmann::ordered_json& line) const;
  void writeCounts(nlohmann::ordered_json& line) const;
};

// Summaries of per-frame figures (0 for none): the median, and the value at
// fraction p of the sorted figures (the nearest rank).
double median(std::vector<double> values);
double percentile(std::vector<double> values, double p);

} // namespace terrain
