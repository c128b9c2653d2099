#pragma once
// Small process-level helpers shared by the tools: memory sizes given on a
// command line, and what the process holds in memory (Linux /proc).

#include <cstdint>
#include <string>

namespace terrain {

// "512M", "2G", "64K", "1048576" (also KiB/MiB/GiB) -> bytes; false if malformed or not positive.
bool parseByteSize(const std::string& text, std::uint64_t& bytes);
// Resident memory now (VmRSS) and at its peak so far (VmHWM), bytes.
std::uint64_t residentBytes();
std::uint64_t peakResidentBytes();

} // namespace terrain
