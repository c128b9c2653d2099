#include <app/Version.h>

#include <terrain/StoreFormat.h>

#include "parterra/GitCommit.h"

namespace app {

std::string versionText(const std::string& tool) {
  return tool + " " PARTERRA_VERSION " (commit " PARTERRA_GIT_COMMIT "), store format " +
         std::to_string(terrain::kFormatVersion) + " (reads " + std::to_string(terrain::kOldestReadableVersion) +
         " to " + std::to_string(terrain::kFormatVersion) + ")";
}

} // namespace app
