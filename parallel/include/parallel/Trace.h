#pragma once
// Trace: what one rank did in one frame, in order: compute stages with their
// CPU time, and every message with its peer, tag and size. The frame loop
// records select/draw/readback before compositing; compositors append their
// own events. Rank 0 gathers every rank's trace (gatherTraces) for the
// statistics, and LinkModel.h replays them on a modelled network.
//
// Event kinds and what their ms mean:
//   compute  CPU ms of a stage on this rank's thread (the replay advances the
//            rank's clock by it)
//   send     a message posted to `peer`; ms: wall time to post (stage transmit)
//   receive  a message taken from `peer`; ms: wall time blocked (stage wait)
//   flush    waited for every posted send to leave; ms: wall time (stage transmit)
// The wall times of send/receive/flush are what the real machine measured;
// the replay ignores them and models the transfers instead.
//
// Not thread-safe: one Trace per rank and frame, filled by that rank's thread.

#include <parallel/Communicator.h>

#include <terrain/Result.h>

#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace parallel {

// The stage names parterra records; callers may add their own (up to
// maxStageName printable ASCII characters).
namespace stage {
inline constexpr std::string_view clear = "clear";
inline constexpr std::string_view draw = "draw";
inline constexpr std::string_view readback = "readback";
inline constexpr std::string_view compress = "compress";
inline constexpr std::string_view transmit = "transmit";
inline constexpr std::string_view wait = "wait";
inline constexpr std::string_view decompress = "decompress";
inline constexpr std::string_view composite = "composite";
inline constexpr std::string_view assemble = "assemble";
} // namespace stage
inline constexpr std::size_t maxStageName = 64;

enum class EventKind : std::uint8_t { compute = 0, send = 1, receive = 2, flush = 3 };

struct TraceEvent {
  EventKind kind = EventKind::compute;
  std::string stage;      // see namespace stage
  double ms = 0;          // see the table above
  int peer = -1;          // send: destination, receive: source; else -1
  int tag = -1;           // send/receive; else -1
  std::int64_t bytes = 0; // send/receive
  bool operator==(const TraceEvent&) const = default;
};

struct Trace {
  int rank = 0;
  std::int64_t frame = 0;
  std::vector<TraceEvent> events;
  // This rank's compositing messages: their size uncoded (every region raw)
  // and as sent, for the codec's ratio. Local figures: not serialised.
  std::int64_t messageBytesRaw = 0;
  std::int64_t messageBytesCoded = 0;

  void compute(std::string_view stageName, double ms);
  void send(int to, int tag, std::int64_t bytes, double postMs);
  void receive(int from, int tag, std::int64_t bytes, double waitMs);
  void flush(double ms);

  double stageMs(std::string_view stageName) const;                // sum of the ms of the events of that stage
  std::vector<std::pair<std::string, double>> stageTotals() const; // in order of first appearance
  std::int64_t bytesSent() const;
  std::int64_t bytesReceived() const;
  bool operator==(const Trace&) const = default;
};

// Renumbers the peers of `trace`'s messages from event `from` on: a peer p
// of some ranks (a group, a plan) becomes ranks[p] of the whole run.
void mapPeers(Trace& trace, std::size_t from, const std::vector<int>& ranks);

std::vector<std::byte> toBytes(const Trace& trace);
// Checks every field: kinds, stage names (printable, <= maxStageName), finite
// ms >= 0, peers >= -1, byte counts >= 0, no trailing bytes.
terrain::Result<Trace> parseTrace(std::span<const std::byte> bytes);

// Collective: on root every rank's trace in rank order (an error names the
// rank whose bytes did not parse); elsewhere an empty vector.
terrain::Result<std::vector<Trace>> gatherTraces(Communicator& comm, const Trace& mine, int root);

} // namespace parallel
