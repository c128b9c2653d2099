// The Communicator over MPI: the only file of parterra that includes mpi.h.

#include <parallel/MpiCommunicator.h>

#include <mpi.h>

#include <terrain/Process.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <new>
#include <optional>
#include <string>

namespace parallel {

namespace {

void check(int code, const std::string& what) {
  if (code != MPI_SUCCESS) {
    char text[MPI_MAX_ERROR_STRING] = {};
    int length = 0;
    MPI_Error_string(code, text, &length);
    throw CommunicatorError(what + ": " + std::string(text, std::size_t(length)));
  }
}

int count(std::size_t bytes, const std::string& what) {
  if (bytes > maxMessageBytes) {
    throw CommunicatorError(what + ": " + std::to_string(bytes) + " bytes, over the 2 GiB limit of one message");
  }
  return int(bytes);
}

} // namespace

MpiSession::MpiSession(int& argc, char**& argv) {
  int provided = MPI_THREAD_SINGLE;
  check(MPI_Init_thread(&argc, &argv, MPI_THREAD_FUNNELED, &provided), "MPI_Init_thread");
  if (provided < MPI_THREAD_FUNNELED) {
    MPI_Finalize();
    throw CommunicatorError("MPI gives thread level " + std::to_string(provided) + ", parterra needs FUNNELED");
  }
}

MpiSession::~MpiSession() { MPI_Finalize(); }

struct MpiCommunicator::Impl {
  MPI_Comm comm = MPI_COMM_NULL;
  int rank = 0;
  int size = 1;
  int localRank = 0; // among the ranks that share this node's memory
  int localSize = 1;
  std::vector<std::vector<std::byte>> pending; // buffers owned until flush()
  std::vector<MPI_Request> requests;
};

MpiCommunicator::MpiCommunicator() : impl_(std::make_unique<Impl>()) {
  check(MPI_Comm_dup(MPI_COMM_WORLD, &impl_->comm), "MPI_Comm_dup");
  check(MPI_Comm_set_errhandler(impl_->comm, MPI_ERRORS_RETURN), "MPI_Comm_set_errhandler");
  check(MPI_Comm_rank(impl_->comm, &impl_->rank), "MPI_Comm_rank");
  check(MPI_Comm_size(impl_->comm, &impl_->size), "MPI_Comm_size");
  MPI_Comm node = MPI_COMM_NULL;
  check(MPI_Comm_split_type(impl_->comm, MPI_COMM_TYPE_SHARED, impl_->rank, MPI_INFO_NULL, &node),
        "MPI_Comm_split_type");
  check(MPI_Comm_rank(node, &impl_->localRank), "MPI_Comm_rank");
  check(MPI_Comm_size(node, &impl_->localSize), "MPI_Comm_size");
  MPI_Comm_free(&node);
}

MpiCommunicator::~MpiCommunicator() {
  if (!impl_->requests.empty()) {
    MPI_Waitall(int(impl_->requests.size()), impl_->requests.data(), MPI_STATUSES_IGNORE);
  }
  MPI_Comm_free(&impl_->comm);
}

int MpiCommunicator::rank() const { return impl_->rank; }
int MpiCommunicator::size() const { return impl_->size; }
int MpiCommunicator::localRank() const { return impl_->localRank; }
int MpiCommunicator::localSize() const { return impl_->localSize; }

void MpiCommunicator::post(int to, int tag, std::vector<std::byte> data) {
  const std::string what = "MPI_Isend to rank " + std::to_string(to) + " tag " + std::to_string(tag);
  const int n = count(data.size(), what);
  impl_->pending.push_back(std::move(data));
  MPI_Request request = MPI_REQUEST_NULL;
  const int code = MPI_Isend(impl_->pending.back().data(), n, MPI_BYTE, to, tag, impl_->comm, &request);
  if (code != MPI_SUCCESS) {
    impl_->pending.pop_back();
    check(code, what);
  }
  impl_->requests.push_back(request);
}

std::vector<std::byte> MpiCommunicator::receive(int from, int tag) {
  const std::string what = "receive from rank " + std::to_string(from) + " tag " + std::to_string(tag);
  MPI_Message message = MPI_MESSAGE_NULL;
  MPI_Status status;
  check(MPI_Mprobe(from, tag, impl_->comm, &message, &status), what);
  int n = 0;
  check(MPI_Get_count(&status, MPI_BYTE, &n), what);
  if (n == MPI_UNDEFINED || n < 0) {
    throw CommunicatorError(what + ": a message over the 2 GiB limit");
  }
  std::vector<std::byte> data(static_cast<std::size_t>(n));
  check(MPI_Mrecv(data.data(), n, MPI_BYTE, &message, MPI_STATUS_IGNORE), what);
  return data;
}

void MpiCommunicator::flush() {
  if (impl_->requests.empty()) {
    return;
  }
  const int code = MPI_Waitall(int(impl_->requests.size()), impl_->requests.data(), MPI_STATUSES_IGNORE);
  impl_->requests.clear();
  impl_->pending.clear();
  check(code, "MPI_Waitall");
}

void MpiCommunicator::broadcast(std::vector<std::byte>& data, int root) {
  std::uint64_t n = data.size();
  check(MPI_Bcast(&n, 1, MPI_UINT64_T, root, impl_->comm), "MPI_Bcast of the size");
  const int bytes = count(std::size_t(n), "MPI_Bcast");
  if (impl_->rank != root) {
    data.resize(std::size_t(n));
  }
  check(MPI_Bcast(data.data(), bytes, MPI_BYTE, root, impl_->comm), "MPI_Bcast");
}

std::vector<std::vector<std::byte>> MpiCommunicator::gather(std::vector<std::byte> mine, int root) {
  // Every rank learns every size, so all of them refuse a gather over 2 GiB together.
  const std::uint64_t mySize = mine.size();
  std::vector<std::uint64_t> sizes(std::size_t(impl_->size));
  check(MPI_Allgather(&mySize, 1, MPI_UINT64_T, sizes.data(), 1, MPI_UINT64_T, impl_->comm), "MPI_Allgather");
  std::vector<int> counts(sizes.size());
  std::vector<int> offsets(sizes.size());
  std::uint64_t total = 0;
  for (std::size_t r = 0; r < sizes.size(); ++r) {
    if (sizes[r] > maxMessageBytes || total + sizes[r] > maxMessageBytes) {
      throw CommunicatorError("gather: " + std::to_string(total + sizes[r]) + " bytes or more, over the 2 GiB limit");
    }
    counts[r] = int(sizes[r]);
    offsets[r] = int(total);
    total += sizes[r];
  }
  std::vector<std::byte> all(impl_->rank == root ? std::size_t(total) : 0);
  check(MPI_Gatherv(mine.data(), int(mySize), MPI_BYTE, all.data(), counts.data(), offsets.data(), MPI_BYTE, root,
                    impl_->comm),
        "MPI_Gatherv");
  std::vector<std::vector<std::byte>> result;
  if (impl_->rank == root) {
    result.reserve(sizes.size());
    for (std::size_t r = 0; r < sizes.size(); ++r) {
      const auto* begin = all.data() + offsets[r];
      result.emplace_back(begin, begin + counts[r]);
    }
  }
  return result;
}

bool MpiCommunicator::allOk(bool mine) {
  int local = mine ? 1 : 0;
  int global = 0;
  check(MPI_Allreduce(&local, &global, 1, MPI_INT, MPI_LAND, impl_->comm), "MPI_Allreduce");
  return global != 0;
}

void MpiCommunicator::barrier() { check(MPI_Barrier(impl_->comm), "MPI_Barrier"); }

void MpiCommunicator::abort(int code) {
  MPI_Abort(impl_->comm, code);
  std::abort(); // MPI_Abort does not return; the compiler does not know
}

int mainUnderMpi(int argc, char** argv, std::string_view tool,
                 const std::function<int(int argc, char** argv, Communicator* comm)>& run) {
  const std::string name(tool);
  (void)terrain::keepFreedMemoryForReuse(); // a frame's buffers, reused (without it frames page-fault them)
  std::optional<MpiSession> mpi;
  std::unique_ptr<MpiCommunicator> comm;
  int rank = 0;
  try {
    if (std::getenv("OMPI_COMM_WORLD_SIZE") != nullptr) {
      mpi.emplace(argc, argv);
      comm = std::make_unique<MpiCommunicator>();
      rank = comm->rank();
    }
    return run(argc, argv, comm.get());
  } catch (const std::bad_alloc&) {
    std::fprintf(stderr, "%s: error: rank %d: out of memory\n", name.c_str(), rank);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: error: rank %d: %s\n", name.c_str(), rank, e.what());
  }
  if (comm != nullptr) {
    comm->abort(1);
  }
  return 1;
}

} // namespace parallel
