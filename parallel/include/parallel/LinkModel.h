#pragma once
// LinkModel: replays per-rank traces as if each rank were a one-core node on
// a switched network, to tell the frame time N nodes on 1 Gbit would see
// (the machine we run on has 2 cores and shared memory).
//
// The replay:
// - Each rank has a clock starting at 0 and runs its events in order.
//   compute events advance its clock by their ms.
// - A send occupies the sender's outgoing link and the receiver's incoming
//   link, one transfer at a time per link direction, for latency +
//   bytes / bandwidth. It starts no earlier than the sender's clock and both
//   links being free; links serve transfers in the order they were posted
//   (by the poster's clock, ties to the lower rank). Posting does not advance
//   the sender's clock. A send to oneself arrives at once and uses no link.
// - A receive sets the receiver's clock to max(its clock, arrival). Sends
//   are matched to receives by (from, to, tag, order).
// - A flush sets the rank's clock to the end of its last posted transfer.
// - A rank finishes at max(its clock after its last event, the end of its
//   last outgoing transfer); the frame time is the latest finish.
// Deterministic. A receive no send matches, a send no receive matches or a
// peer outside the ranks is an error, never a hang.

#include <parallel/Trace.h>

#include <terrain/Result.h>

#include <vector>

namespace parallel {

struct LinkModel {
  double bandwidth = 115e6; // bytes/s: 1 Gbit Ethernet as netperf measured it in the thesis (section 4.2)
  double latency = 50e-6;   // s per message
  double transferMs(double bytes) const { return 1e3 * (latency + bytes / bandwidth); }
};

// What replay() gives.
struct ReplayResult {
  std::vector<double> finishMs; // per rank
  double frameMs = 0;           // the latest finish
};

// perRank[i] is rank i's trace of one frame.
terrain::Result<ReplayResult> replay(const std::vector<Trace>& perRank, const LinkModel& link = {});

} // namespace parallel
