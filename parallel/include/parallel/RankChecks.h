#pragma once
// Start-up checks every rank of a tool takes together: each step (open the
// store, make a GL context, ...) ends with everyRankOk, so a step that fails
// on any rank ends the run on every rank, with rank 0 naming each rank that
// failed and why, and none is left waiting for the others.
//
// `comm` is null for a tool run without mpirun: the checks are then local.

#include <parallel/Communicator.h>

#include <terrain/Result.h>

#include <string>
#include <string_view>
#include <vector>

namespace parallel {

// Collective: every rank's `mine`, in rank order, on rank 0 (elsewhere
// empty); without a communicator, `mine` alone.
std::vector<std::string> gatherText(Communicator* comm, const std::string& mine);

// Collective: whether every rank succeeded at a step (`error` empty: this
// rank did). Rank 0 prints "TOOL: error: rank K: ERROR" for each rank that
// did not, or "TOOL: error: ERROR (every rank)" once when every rank failed
// alike; without a communicator, "TOOL: error: ERROR".
bool everyRankOk(Communicator* comm, const std::string& error, std::string_view tool);

// Collective: whether every rank's `mine` (a text of lines: its effective
// configuration, its store's identity) equals rank 0's. When one differs,
// every rank returns the same error, naming the first such rank, `what`,
// and the first line that differs, its and rank 0's. Without a
// communicator, always agreed.
terrain::Result<void> ranksAgree(Communicator* comm, std::string_view what, const std::string& mine);

} // namespace parallel
