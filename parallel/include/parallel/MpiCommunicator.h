#pragma once
// The Communicator over MPI (library parallel_mpi; this header does not
// include mpi.h, so code that only holds a Communicator& needs no MPI).
//
// MpiSession initialises MPI for the process (MPI_THREAD_FUNNELED: only the
// thread that created the session calls MPI; loader threads never do) and
// finalises it; create it first in main and destroy it last. MpiCommunicator
// works on its own duplicate of MPI_COMM_WORLD, so its tags never meet
// another library's messages; destroy it before the session.
//
// post() is MPI_Isend with the buffer owned until flush() (MPI_Waitall);
// receive() is MPI_Mprobe + MPI_Get_count + MPI_Mrecv (a matched probe: the
// message measured is the one received); broadcast() sends the size first;
// gather() is MPI_Allgather of the sizes (so that every rank learns whether
// the gather fits in 2 GiB and all refuse together) plus MPI_Gatherv;
// allOk() is MPI_Allreduce(MPI_LAND). Messages and gathers over
// maxMessageBytes throw CommunicatorError (never truncated); so do MPI errors
// (the communicator returns them instead of aborting) with MPI's message.

#include <parallel/Communicator.h>

#include <functional>
#include <memory>
#include <string_view>

namespace parallel {

class MpiSession {
public:
  MpiSession(int& argc, char**& argv); // throws CommunicatorError when MPI cannot give MPI_THREAD_FUNNELED
  ~MpiSession();
  MpiSession(const MpiSession&) = delete;
  MpiSession& operator=(const MpiSession&) = delete;
};

class MpiCommunicator final : public Communicator {
public:
  MpiCommunicator();
  ~MpiCommunicator() override; // waits for the posted sends, then frees the duplicate communicator

  int rank() const override;
  int size() const override;
  // This rank's index among the ranks on its node (MPI_COMM_TYPE_SHARED), and
  // their count: what picks a rank's GPU.
  int localRank() const override;
  int localSize() const;
  void post(int to, int tag, std::vector<std::byte> data) override;
  std::vector<std::byte> receive(int from, int tag) override;
  void flush() override;
  void broadcast(std::vector<std::byte>& data, int root) override;
  std::vector<std::vector<std::byte>> gather(std::vector<std::byte> mine, int root) override;
  bool allOk(bool mine) override;
  void barrier() override;
  [[noreturn]] void abort(int code) override;

private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// A tool's main with MPI when launched by mpirun (Open MPI sets
// OMPI_COMM_WORLD_SIZE): `run` gets the world communicator, and without
// mpirun null, so the tool runs alone as it always has. An exception out of
// `run` (out of memory, a transport failure) is said as "TOOL: error: rank
// K: ..." and ends every rank's run (MPI_Abort), so no rank waits forever.
// Returns run's exit code, or 1.
int mainUnderMpi(int argc, char** argv, std::string_view tool,
                 const std::function<int(int argc, char** argv, Communicator* comm)>& run);

} // namespace parallel
