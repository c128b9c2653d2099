#pragma once
// Tool: what a tool's main knows of its process, and the two ways it ends a
// step: an error every rank meets alike (bad flags, a bad configuration),
// said once by rank 0; and a collective check that every rank succeeded at
// a step, rank 0 naming each rank that did not (parallel/RankChecks.h).
// One per process, on its main thread.

#include <app/Usage.h>
#include <parallel/Communicator.h>

#include <CLI/CLI.hpp>

#include <string>

namespace app {

struct Tool {
  // `comm`: null without mpirun; borrowed, it must outlive the Tool.
  Tool(std::string name, parallel::Communicator* comm);
  std::string name;
  parallel::Communicator* comm = nullptr;
  int rank = 0;      // this process's rank (0 without mpirun)
  int ranks = 1;     // ranks launched
  int localRank = 0; // this rank's index among the ranks on its node

  // Prints "NAME: error: MESSAGE" on rank 0; returns 1, the exit status.
  int fail(const std::string& message) const;
  // Collective: whether every rank succeeded (`error` empty: this rank did).
  bool everyRankOk(const std::string& error) const;
  // Collective: parses the command line, and ends the parse alike on every
  // rank. Returns -1 when every rank parsed, else the exit status every rank
  // returns: rank 0 prints the help or the error once when the ranks met it
  // alike, else every rank's error naming the rank. The status is 0 after
  // --help and --version, else 2 (a usage error: usageStatus).
  int parse(CLI::App& cli, int argc, char** argv) const;
  // Collective: whether every rank's `mine` equals rank 0's (its effective
  // configuration, its store's identity); rank 0 names the rank and the
  // first line that differs (parallel::ranksAgree).
  bool agree(const std::string& what, const std::string& mine) const;
};

} // namespace app
