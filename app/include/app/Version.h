#pragma once
// What --version prints on every tool.

#include <string>

namespace app {

// "TOOL 0.1.0 (commit 1a2b3c4d5e6f), store format 2 (reads 1 to 2)": the
// project's version, the git commit it was built from and the tile-store
// format it writes and reads.
std::string versionText(const std::string& tool);

} // namespace app
