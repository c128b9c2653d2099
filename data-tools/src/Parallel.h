#pragma once
// parallelFor: the data tools' one way to spread independent work over threads.

#include <algorithm>
#include <atomic>
#include <cstddef>
#include <exception>
#include <mutex>
#include <system_error>
#include <thread>
#include <vector>

namespace datatools {

// Runs fn(i) for i in [0, n) on up to `threads` threads; when the process
// may not start that many (std::system_error), on those it could start, or
// on this thread alone. The first exception thrown by fn stops the remaining
// work and is rethrown here once every started thread has ended: an
// out-of-memory in a worker reaches the tool's boundary instead of
// terminating the process.
template <typename Fn> void parallelFor(std::size_t n, int threads, Fn&& fn) {
  const std::size_t workers = std::min<std::size_t>(std::max(threads, 1), n);
  if (workers <= 1) {
    for (std::size_t i = 0; i < n; ++i) {
      fn(i);
    }
    return;
  }
  std::atomic<std::size_t> next{0};
  std::mutex failureMutex;
  std::exception_ptr failure;
  auto fail = [&](std::exception_ptr e) {
    const std::lock_guard lock(failureMutex);
    if (!failure) {
      failure = std::move(e);
    }
    next = n; // no new work
  };
  std::vector<std::thread> pool;
  pool.reserve(workers);
  for (std::size_t w = 0; w < workers; ++w) {
    try {
      pool.emplace_back([&] {
        try {
          for (std::size_t i = next++; i < n; i = next++) {
            fn(i);
          }
        } catch (...) {
          fail(std::current_exception());
        }
      });
    } catch (const std::system_error&) {
      break; // no more threads: the ones started share the work
    }
  }
  if (pool.empty()) {
    for (std::size_t i = 0; i < n; ++i) { // not even one: this thread does it all
      fn(i);
    }
    return;
  }
  for (auto& t : pool) {
    t.join();
  }
  if (failure) {
    std::rethrow_exception(failure);
  }
}

} // namespace datatools
