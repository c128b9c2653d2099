#include <terrain/Process.h>

#include <cstring>
#include <fstream>

namespace terrain {

namespace {

// A "Vm...:  N kB" line of /proc/self/status, in bytes.
std::uint64_t procStatusBytes(const char* key) {
  std::ifstream status("/proc/self/status");
  std::string line;
  const std::size_t n = std::strlen(key);
  while (std::getline(status, line)) {
    if (line.compare(0, n, key) == 0) {
      return std::stoull(line.substr(n)) * 1024;
    }
  }
  return 0;
}

} // namespace

bool parseByteSize(const std::string& text, std::uint64_t& bytes) {
  std::size_t used = 0;
  double v = 0;
  try {
    v = std::stod(text, &used);
  } catch (...) {
    return false;
  }
  const std::string suffix = text.substr(used);
  double mult = 1;
  if (suffix == "K" || suffix == "k" || suffix == "KiB") {
    mult = 1024.0;
  } else if (suffix == "M" || suffix == "MiB") {
    mult = 1024.0 * 1024;
  } else if (suffix == "G" || suffix == "GiB") {
    mult = 1024.0 * 1024 * 1024;
  } else if (!suffix.empty()) {
    return false;
  }
  if (!(v > 0)) {
    return false;
  }
  bytes = static_cast<std::uint64_t>(v * mult);
  return true;
}

std::uint64_t residentBytes() { return procStatusBytes("VmRSS:"); }
std::uint64_t peakResidentBytes() { return procStatusBytes("VmHWM:"); }

} // namespace terrain
