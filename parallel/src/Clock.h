#pragma once
// The two clocks of a trace: the calling thread's CPU time (so that ranks
// running as threads of one process do not count each other's work) and the
// wall clock (for time blocked in the network).

#include <chrono>
#include <ctime>

namespace parallel::detail {

inline double threadCpuMs() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return double(t.tv_sec) * 1e3 + double(t.tv_nsec) * 1e-6;
}

// The whole process's CPU time (a rank's worker threads included, as
// llvmpipe's): on a one-core node, the time a stage would take.
inline double processCpuMs() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return double(t.tv_sec) * 1e3 + double(t.tv_nsec) * 1e-6;
}

inline double wallMs() {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

} // namespace parallel::detail
