#include <app/Tool.h>

#include <parallel/RankChecks.h>

#include <cstdio>

namespace app {

Tool::Tool(std::string toolName, parallel::Communicator* communicator) : name(std::move(toolName)), comm(communicator) {
  if (comm != nullptr) {
    rank = comm->rank();
    ranks = comm->size();
    localRank = comm->localRank();
  }
}

int Tool::fail(const std::string& message) const {
  if (rank == 0) {
    std::fprintf(stderr, "%s: error: %s\n", name.c_str(), message.c_str());
  }
  return 1;
}

bool Tool::everyRankOk(const std::string& error) const { return parallel::everyRankOk(comm, error, name); }

} // namespace app
