#pragma once
// Start-up checks every rank of a tool takes together: each step (open the
// store, make a GL context, ...) ends with everyRankOk, so a step that fails
// on any rank ends the run on every rank, with rank 0 naming each rank that
// failed and why, and none is left waiting for the others.
//
// `comm` is null for a tool run without mpirun: the checks are then local.

#include <parallel/Communicator.h>

#include <string>
#include <string_view>
#include <vector>

namespace parallel {

// Collective: every rank's `mine`, in rank order, on rank 0 (elsewhere
// empty); without a communicator, `mine` alone.
std::vector<std::string> gatherText(Communicator* comm, const std::string& mine);

// Collective: whether every rank succeeded at a step (`error` empty: this
// rank did). Rank 0 prints "TOOL: error: rank K: ERROR" for each rank that
// did not; without a communicator, "TOOL: error: ERROR".
bool everyRankOk(Communicator* comm, const std::string& error, std::string_view tool);

} // namespace parallel
