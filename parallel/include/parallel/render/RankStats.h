#pragma once
// RankStats: one rank's statistics of one parallel frame, by layer: the
// single-rank stages (terrain::FrameStats), the compositing figures
// (CompositeStats, below) and the balancing figures
// (loadbalance::BalanceStats). Each rank fills its own and sends it to rank
// 0 in binary inside its RankReport; statsLine writes it as the JSON line of
// stats.jsonl, once, at the file (field names and order: doc/renderer.md).

#include <terrain/FrameStats.h>

#include <loadbalance/BalanceStats.h>

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace parallel {

// What the compositing side of a frame did on one rank: the algorithm and
// codec, the region of interest, the compositing stages (the thesis's
// compress .. assemble, from the rank's trace) and the transfers.
struct CompositeStats {
  std::string compositor;     // the algorithm that composited this frame
  std::string codec;          // the image codec of this frame's messages
  double codecRatio = 0;      // this rank's messages: bytes uncoded / bytes sent (0: it sent none)
  double roiMs = 0;           // region of interest: the occupancy mask and the split (0: not run)
  int roiRegions = -1;        // rectangles read back after detection; -1: no detection this frame
  std::int64_t roiPixels = 0; // pixels read back (the whole window without ROI)
  double compressMs = 0;
  double transmitMs = 0;
  double waitMs = 0;
  double decompressMs = 0;
  double compositeMs = 0;
  double assembleMs = 0;
  double virtualFrameMs = 0; // rank 0: the link model's frame time (N one-core nodes on the modelled network)
  // Per stage as the trace holds it, in the order the stages ran: process
  // CPU time of compute stages (on a one-core node, the stage's time), wall
  // time blocked or posting for transmit and wait. What the model replays.
  std::vector<std::pair<std::string, double>> tracedMs;
  std::uint64_t bytesSent = 0;
  std::uint64_t bytesReceived = 0;
};

struct RankStats {
  terrain::FrameStats frame;
  CompositeStats composite;
  loadbalance::BalanceStats balance;
};

// The stats.jsonl line of one rank's frame, with `extra` fields (rank 0's
// comparison with a reference, for one) appended in order.
std::string statsLine(const RankStats& stats, const std::vector<std::pair<std::string, double>>& extra = {});

} // namespace parallel
