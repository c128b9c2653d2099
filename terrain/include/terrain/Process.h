#pragma once
// Small process-level helpers shared by the tools: memory sizes given on a
// command line, what a path holds, and what the process holds in memory
// (Linux /proc).

#include <terrain/Result.h>

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace terrain {

// The one byte-size parser of every tool and configuration: "512M", "512m",
// "512MB", "512MiB", "1.5G", "65536", "64 K" -> bytes, K M G T powers of 1024
// in any case. No sign, exponent, hex or leading space; nullopt when
// malformed, a fraction of a byte, or over 2^64 - 1 (never wraps).
std::optional<std::uint64_t> parseBytes(std::string_view text);
// The one splitter of list options ("0.5,1,2", "1:2,3:1.5", "W,S,E,N"): the
// items between commas, in order; nullopt when any is empty ("", "1,,2",
// "1," and ",1" all are), so a slip is an error, never a dropped item.
std::optional<std::vector<std::string_view>> splitList(std::string_view text);
// All of `text` as a number (std::from_chars: no leading space, no trailing
// text; "inf" and "nan" are numbers, the caller bounds them); nullopt otherwise.
std::optional<double> parseNumber(std::string_view text);
// `text` with ASCII letters in lower case (unit suffixes: "MiB", "Gbit").
std::string lowerAscii(std::string_view text);
// parseBytes for options that must be positive; false if malformed or 0.
bool parseByteSize(const std::string& text, std::uint64_t& bytes);
// What is at `path`, for messages that say what was found instead of what
// was expected: "does not exist", "is a directory", "is a regular file",
// "is a FIFO", "is a character device", "is a block device", "is a
// socket", "is a link to nothing", or "cannot be examined (REASON)".
std::string pathKind(const std::string& path);
// Temporary outputs (".partial" names) removed when the process is
// interrupted: removePartialsOnSignal(tool), called at the top of main before
// any thread starts, blocks SIGINT, SIGTERM and SIGHUP in every thread and
// waits for them on its own thread, which removes every registered path,
// says so on stderr and exits with 128 + the signal. Writers register a
// temporary path while they write it. Thread-safe. It also ignores SIGXFSZ,
// so a write past a file-size limit (ulimit -f) fails with EFBIG through
// the writer's checked path (its message, its clean-up) instead of killing
// the process.
void removePartialsOnSignal(const char* tool);
void registerPartial(const std::string& path);
void forgetPartial(const std::string& path);
// A temporary output file while it is written: registered for removal on a
// signal, and removed when the writer leaves its scope (an error, an
// exception unwinding) unless it was renamed into place and kept().
class PartialFile {
public:
  explicit PartialFile(std::string path);
  ~PartialFile();
  PartialFile(const PartialFile&) = delete;
  PartialFile& operator=(const PartialFile&) = delete;
  const std::string& path() const { return path_; }
  void keep() { keep_ = true; } // renamed: nothing to remove
private:
  std::string path_;
  bool keep_ = false;
};
// Removes the ".partial-PID" siblings of `path` whose process is gone
// (a crash or a kill -9 left them); returns the paths removed.
std::vector<std::string> removeStalePartials(const std::string& path);
// An exclusive lock on an output that one run writes (a folder of frames, a
// store being built), held while the object lives, so a second run on the
// same output is refused, naming the holder. The lock is the file `path`,
// flock'ed (the kernel releases it with its process, however it ends) and
// holding its holder's "TOOL (pid PID)"; it is removed on release, and on
// SIGINT, SIGTERM or SIGHUP with the partial outputs (registerPartial).
// Movable; one thread at a time.
class OutputLock {
public:
  // `what` names the output in messages: "render-out: in use by
  // parterra-render (pid 1234) ...".
  static Result<OutputLock> acquire(const std::string& path, const std::string& what);
  OutputLock(OutputLock&& other) noexcept;
  OutputLock& operator=(OutputLock&& other) noexcept;
  OutputLock(const OutputLock&) = delete;
  OutputLock& operator=(const OutputLock&) = delete;
  ~OutputLock();

private:
  OutputLock() = default;
  void release();
  int fd_ = -1;
  std::string path_;
};
// Whether `path` names `directory` itself or something under it (links and
// ".." resolved as far as the path exists): an output that would overwrite
// the store being read.
bool isWithin(const std::string& path, const std::string& directory);
// `bytes` as the file `path`: written to "<path>.partial-PID", every write
// and the close checked (a full disk is an error, not a short file), then
// renamed over `path`. On error nothing is left but what was there before.
Result<void> writeFileAtomically(const std::string& path, std::string_view bytes);
// Resident memory now (VmRSS) and at its peak so far (VmHWM), bytes.
std::uint64_t residentBytes();
std::uint64_t peakResidentBytes();
// A whole-process memory budget of at most `cap` that the real limits
// allow: what the process holds now plus a share of the tightest headroom,
// half of the address space left under ulimit -v (allocators and stacks
// reserve more than they touch), 4/5 of the memory cgroup's limit less its
// usage, 4/5 of the system's available memory. `limit` says which limit set
// it when it is below `cap` (empty otherwise).
struct MemoryBudget {
  std::uint64_t bytes = 0;
  std::string limit;
};
MemoryBudget defaultMemoryBudget(std::uint64_t cap);
// Under an address-space limit (ulimit -v), keeps malloc to two arenas: each
// thread's own arena reserves 64 MiB of address space, which would exhaust
// such a limit long before the memory is used. Call first in main.
void fitAllocatorToAddressSpaceLimit();
// A renderer's frames allocate and free the same large buffers every frame
// (read-backs, coded and decoded images, the assembled frame). glibc's
// malloc gives blocks over its mmap threshold (128 KiB at first, raised
// only as such blocks are freed) back to the kernel, and trims the heap's
// top over 128 KiB, so each frame page-faults them in afresh: measured at
// 6 ranks on Puget Sound Zoom sort-first, 1280x1024, read-back 10.3 ms, decode
// 9.8 and assemble 11.4 of CPU a frame, against 0.2, 1.4 and 0.8 with the
// memory kept. Keeps blocks under 32 MiB on the heap and up to 256 MiB free
// at its top, for reuse. Call first in main, before threads start; false
// when the allocator is not glibc's (a sanitizer's, say).
bool keepFreedMemoryForReuse();

} // namespace terrain
