#pragma once
// InProcessCluster: N ranks as N threads of one process, for tests and for
// running the distributed code without mpirun.
//
// post() moves the bytes into the receiver's mailbox at once (flush() has
// nothing to wait for). receive() waits at most the receive timeout and then
// throws CommunicatorError, so a test with a missing message fails instead of
// hanging; it also throws at once when the sender has already returned
// without posting the message. When any rank throws (or calls abort()), the
// run ends: every rank waiting in, or later entering, a communicator call
// throws ClusterAborted, and run() rethrows the first exception.

#include <parallel/Communicator.h>

#include <chrono>
#include <functional>
#include <string>

namespace parallel {

class ClusterAborted : public CommunicatorError {
public:
  ClusterAborted(int code, const std::string& what) : CommunicatorError(what), code_(code) {}
  int code() const { return code_; } // the abort() code; -1 when a rank failed with an exception
private:
  int code_;
};

class InProcessCluster {
public:
  // Runs body on n >= 1 threads, rank i on thread i, each with its own
  // Communicator, and returns when every rank has returned. Rethrows the
  // first exception any rank threw (std::invalid_argument for n < 1).
  static void run(int n, const std::function<void(Communicator&)>& body,
                  std::chrono::milliseconds receiveTimeout = std::chrono::seconds(60));
};

} // namespace parallel
