#pragma once
// GDAL's messages kept for the errors the data tools return, not printed.

#include <cpl_error.h>

#include <string>

namespace datatools {

// While it lives, GDAL's messages on this thread are kept quiet; last() is
// the latest as " (GDAL: ...)", or "" when there is none.
class GdalErrors {
public:
  GdalErrors() {
    CPLErrorReset();
    CPLPushErrorHandler(CPLQuietErrorHandler);
  }
  ~GdalErrors() { CPLPopErrorHandler(); }
  GdalErrors(const GdalErrors&) = delete;
  GdalErrors& operator=(const GdalErrors&) = delete;
  static std::string last() {
    const char* msg = CPLGetLastErrorMsg();
    return msg != nullptr && *msg != 0 ? std::string(" (GDAL: ") + msg + ")" : std::string();
  }
};

} // namespace datatools
