#include <app/Tool.h>

#include <parallel/RankChecks.h>

#include <algorithm>
#include <cstdio>
#include <optional>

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

int Tool::parse(CLI::App& cli, int argc, char** argv) const {
  std::optional<CLI::ParseError> error;
  try {
    cli.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    error = e;
  }
  const CLI::ParseError* failed = error ? &*error : nullptr;
  if (comm == nullptr) {
    return failed != nullptr ? usageStatus(cli.exit(*failed)) : -1;
  }
  if (comm->allOk(failed == nullptr)) {
    return -1;
  }
  // Some rank did not parse: its exit code (0: --help) and message, on rank 0.
  const std::string mine =
      failed == nullptr ? "" : std::to_string(failed->get_exit_code()) + " " + std::string(failed->what());
  const std::vector<std::string> all = parallel::gatherText(comm, mine);
  const bool onlyHelp = comm->allOk(failed == nullptr || failed->get_exit_code() == 0);
  if (rank == 0) {
    const bool alike = std::all_of(all.begin(), all.end(), [&](const std::string& e) { return e == all.front(); });
    if (alike && failed != nullptr) {
      (void)cli.exit(*failed); // the help, or CLI11's message and usage, once
    } else {
      for (std::size_t k = 0; k < all.size(); ++k) {
        if (!all[k].empty() && all[k].rfind("0 ", 0) != 0) {
          std::fprintf(stderr, "%s: error: rank %zu: %s\n", name.c_str(), k,
                       all[k].substr(all[k].find(' ') + 1).c_str());
        }
      }
    }
  }
  return onlyHelp ? 0 : failed != nullptr ? usageStatus(failed->get_exit_code()) : 1;
}

bool Tool::agree(const std::string& what, const std::string& mine) const {
  auto agreed = parallel::ranksAgree(comm, what, mine);
  if (!agreed && rank == 0) {
    std::fprintf(stderr, "%s: error: %s\n", name.c_str(), agreed.error().c_str());
  }
  return agreed.ok();
}

} // namespace app
