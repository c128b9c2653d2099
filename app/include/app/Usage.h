#pragma once
// The exit status of a command line the tools' parser refused.

namespace app {

// `cliStatus`: CLI11's own code for a refused command line (0 after --help
// and --version). Every usage error exits 2, whatever CLI11 called it
// (README: exit codes).
inline int usageStatus(int cliStatus) { return cliStatus == 0 ? 0 : 2; }

} // namespace app
