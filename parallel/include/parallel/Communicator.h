#pragma once
// Communicator: the eleven operations parterra's distributed code uses between
// ranks, in the spirit of IceT's communicator table. The core (compositing,
// trace gathering, the frame loop) talks only to this interface; it is
// implemented in-process on threads (InProcessCluster.h, for tests) and over
// MPI (MpiCommunicator.h, library parallel_mpi), so no core file includes
// mpi.h.
//
// Threading: one Communicator belongs to one rank and is called from one
// thread at a time (the rank's frame-loop thread).
//
// Ordering: messages from one rank to another with the same tag arrive in the
// order they were posted (MPI's non-overtaking rule). Collectives must be
// called by every rank in the same order. Collectives never match
// point-to-point messages.
//
// Failures of the transport (a receive that times out in-process, an abort,
// a message over the 2 GiB limit, an MPI error) throw CommunicatorError: they
// end the run, so a tool catches it in main and calls abort(). Bad pixel or
// trace data is not a transport failure: parsers return it as a Result.

#include <cstddef>
#include <stdexcept>
#include <vector>

namespace parallel {

// Tag ranges, one per subsystem, so that two subsystems' messages in flight
// between the same two ranks never match each other's receives. Tags are in
// [0, maxTag]; MPI guarantees at least 32767.
namespace tags {
inline constexpr int frameLoopBegin = 0;     // 0-99: the frame loop (camera, splits, commands)
inline constexpr int compositingBegin = 100; // 100-199: compositors (each algorithm's tags in its .cpp)
inline constexpr int traceBegin = 200;       // 200-299: trace and statistics gathering
inline constexpr int loadBalanceBegin = 300; // 300-399: load balancers
inline constexpr int rankGroupBegin = 400;   // 400-499: a RankGroup's collectives
inline constexpr int maxTag = 32767;
} // namespace tags

// Messages are limited to what one MPI call with an int count can carry.
inline constexpr std::size_t maxMessageBytes = 0x7fffffff;

class CommunicatorError : public std::runtime_error {
public:
  using std::runtime_error::runtime_error;
};

class Communicator {
public:
  Communicator() = default;
  Communicator(const Communicator&) = delete;
  Communicator& operator=(const Communicator&) = delete;
  virtual ~Communicator() = default;

  virtual int rank() const = 0;
  virtual int size() const = 0;
  // This rank's index among the ranks on its node (which GPU it takes); in
  // one process every rank is on the one node.
  virtual int localRank() const { return rank(); }

  // Non-blocking: takes the bytes (any length up to maxMessageBytes); the
  // send completes by flush(). Sending to oneself is allowed.
  virtual void post(int to, int tag, std::vector<std::byte> data) = 0;
  // Blocking: the next message from `from` with `tag`, of any length.
  virtual std::vector<std::byte> receive(int from, int tag) = 0;
  // Returns when every message this rank posted has left (its buffer is free).
  virtual void flush() = 0;

  // Collective: `data` of any length on root; on return every rank holds it.
  virtual void broadcast(std::vector<std::byte>& data, int root) = 0;
  // Collective: on root, every rank's bytes in rank order; elsewhere empty.
  virtual std::vector<std::vector<std::byte>> gather(std::vector<std::byte> mine, int root) = 0;
  // Collective AND: true on every rank when every rank passed true ("did every rank open the store").
  virtual bool allOk(bool mine) = 0;
  virtual void barrier() = 0;

  // Ends the whole run with `code` (MPI_Abort). In-process it throws
  // ClusterAborted here and in every rank waiting in a call.
  [[noreturn]] virtual void abort(int code) = 0;
};

} // namespace parallel
