#pragma once
// BalanceStats: one frame's load-balancing figures on one rank of a parallel
// run (stats.jsonl's balancer fields): which balancer split the frame, the
// time of the stages this rank's share drove, and, on rank 0, the frame's
// bounds, how even the split came out and what it cost. Plain data; the
// parallel frame fills it, the statistics writer writes it.

#include <loadbalance/Balancer.h>

#include <string>
#include <utility>
#include <vector>

namespace loadbalance {

struct BalanceStats {
  std::string balancer; // the strategy's name (Balancer::name); empty: not a balanced run
  double renderMs = 0;  // this rank: select .. read-back, fetch waits included (what the virtual cluster replays)
  double slowdown = 1;  // this rank's emulated factor (RunConfig::slowdown)
  // Rank 0 only (empty / 0 elsewhere):
  std::vector<double> bounds; // the split: sort-first columns, sort-last range bounds
  double imbalance = 0;       // slowest rank's renderMs over the mean
  double balanceMs = 0;       // the balancer's CPU time for this frame's split
  double fillWeight = 0;      // the fill weight the split used (lod-aware, cache-aware; fitted with auto)
  std::vector<Tile> setTiles; // FrameOptions::recordSet: the frame's rendering set on sort-first's axis (columns)
  // mode = "auto", on the frames rank 0 checked its choice: what it runs from
  // this frame on, and each candidate's predicted frame time (ms).
  std::string autoChoice;
  std::vector<std::pair<std::string, double>> autoPredictedMs;
};

} // namespace loadbalance
