#include <terrain/Process.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <mutex>
#include <optional>
#include <set>
#include <system_error>
#include <thread>
#include <utility>
#include <vector>

#include <fcntl.h>
#include <malloc.h>
#include <pthread.h>
#include <signal.h>
#include <sys/file.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <unistd.h>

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

std::optional<std::vector<std::string_view>> splitList(std::string_view text) {
  std::vector<std::string_view> items;
  for (;;) {
    const std::size_t comma = text.find(',');
    items.push_back(text.substr(0, comma));
    if (items.back().empty()) {
      return std::nullopt;
    }
    if (comma == std::string_view::npos) {
      return items;
    }
    text = text.substr(comma + 1);
  }
}

std::optional<double> parseNumber(std::string_view text) {
  double v = 0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
  if (ec != std::errc{} || end != text.data() + text.size() || text.empty()) {
    return std::nullopt;
  }
  return v;
}

std::string lowerAscii(std::string_view s) {
  std::string out(s);
  for (char& c : out) {
    if (c >= 'A' && c <= 'Z') {
      c = static_cast<char>(c - 'A' + 'a');
    }
  }
  return out;
}

// "512M", "512m", "512MB", "512MiB", "1.5G", "65536", "64 K": bytes, the
// prefixes K M G T powers of 1024 in any case. No sign, exponent or leading
// space; nullopt when malformed or over 2^64 - 1.
std::optional<std::uint64_t> parseBytes(std::string_view s) {
  const char* p = s.data();
  const char* end = s.data() + s.size();
  std::uint64_t whole = 0;
  auto [rest, ec] = std::from_chars(p, end, whole);
  if (ec != std::errc{}) {
    return std::nullopt;
  }
  double fraction = 0;
  if (rest != end && *rest == '.') {
    const char* digits = rest + 1;
    const char* digitsEnd = std::find_if(digits, end, [](char c) { return c < '0' || c > '9'; });
    if (digitsEnd == digits || digitsEnd - digits > 18) {
      return std::nullopt;
    }
    std::string decimal = "0." + std::string(digits, digitsEnd);
    std::from_chars(decimal.data(), decimal.data() + decimal.size(), fraction);
    rest = digitsEnd;
  }
  while (rest != end && *rest == ' ') {
    ++rest;
  }
  const std::string unit = lowerAscii(std::string_view(rest, static_cast<std::size_t>(end - rest)));
  constexpr std::array<std::pair<std::string_view, unsigned>, 5> kPrefixes = {
      {{"", 0}, {"k", 10}, {"m", 20}, {"g", 30}, {"t", 40}}};
  std::optional<unsigned> shift;
  for (const auto& [prefix, bits] : kPrefixes) {
    if (unit == prefix || unit == std::string(prefix) + "b" ||
        (!prefix.empty() && unit == std::string(prefix) + "ib")) {
      shift = bits;
    }
  }
  if (!shift || (*shift == 0 && fraction != 0)) {
    return std::nullopt; // unknown unit, or a fraction of a byte
  }
  const std::uint64_t scale = std::uint64_t{1} << *shift;
  if (whole > std::numeric_limits<std::uint64_t>::max() / scale) {
    return std::nullopt;
  }
  // fraction * scale is below 2^40, exact in a double to well under a byte.
  const auto extra = static_cast<std::uint64_t>(std::llround(fraction * static_cast<double>(scale)));
  if (whole * scale > std::numeric_limits<std::uint64_t>::max() - extra) {
    return std::nullopt;
  }
  return whole * scale + extra;
}

bool parseByteSize(const std::string& text, std::uint64_t& bytes) {
  const std::optional<std::uint64_t> v = parseBytes(text);
  if (!v || *v == 0) {
    return false;
  }
  bytes = *v;
  return true;
}

std::uint64_t residentBytes() { return procStatusBytes("VmRSS:"); }
std::uint64_t peakResidentBytes() { return procStatusBytes("VmHWM:"); }

namespace {

// The first number in `path`, if it holds one ("max" and the like: none).
std::optional<std::uint64_t> fileNumber(const std::string& path) {
  std::ifstream in(path);
  std::string text;
  if (!(in >> text)) {
    return std::nullopt;
  }
  std::uint64_t v = 0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
  if (ec != std::errc() || end != text.data() + text.size()) {
    return std::nullopt;
  }
  return v;
}

// "MemAvailable:  N kB" of /proc/meminfo, in bytes.
std::optional<std::uint64_t> availableMemory() {
  std::ifstream meminfo("/proc/meminfo");
  std::string line;
  while (std::getline(meminfo, line)) {
    if (line.rfind("MemAvailable:", 0) == 0) {
      return std::stoull(line.substr(13)) * 1024;
    }
  }
  return std::nullopt;
}

// The memory cgroup's limit and usage: v2 (memory.max, memory.current) or
// v1 (memory.limit_in_bytes, memory.usage_in_bytes), at the cgroup root a
// container sees and at this process's own cgroup path where it is visible.
std::optional<std::pair<std::uint64_t, std::uint64_t>> cgroupMemory() {
  std::vector<std::string> dirs = {"/sys/fs/cgroup", "/sys/fs/cgroup/memory"};
  std::ifstream self("/proc/self/cgroup");
  std::string line;
  while (std::getline(self, line)) {
    const auto colon = line.find(':'), second = line.find(':', colon + 1);
    if (colon == std::string::npos || second == std::string::npos) {
      continue;
    }
    const std::string controllers = line.substr(colon + 1, second - colon - 1), path = line.substr(second + 1);
    if (controllers.empty()) {
      dirs.push_back("/sys/fs/cgroup" + path); // v2
    } else if (controllers.find("memory") != std::string::npos) {
      dirs.push_back("/sys/fs/cgroup/memory" + path);
    }
  }
  std::optional<std::pair<std::uint64_t, std::uint64_t>> tightest;
  for (const auto& d : dirs) {
    for (const auto& [limitFile, usageFile] : {std::pair<const char*, const char*>{"/memory.max", "/memory.current"},
                                               {"/memory.limit_in_bytes", "/memory.usage_in_bytes"}}) {
      const auto limit = fileNumber(d + limitFile), usage = fileNumber(d + usageFile);
      // v1 writes "no limit" as a number near 2^63.
      if (limit && usage && *limit < (std::uint64_t{1} << 60) &&
          (!tightest || *limit - std::min(*limit, *usage) < tightest->first - tightest->second)) {
        tightest = std::pair{*limit, std::min(*limit, *usage)};
      }
    }
  }
  return tightest;
}

std::string mebibytes(std::uint64_t bytes) { return std::to_string(bytes >> 20) + " MiB"; }

} // namespace

void fitAllocatorToAddressSpaceLimit() {
  rlimit as{};
  if (::getrlimit(RLIMIT_AS, &as) == 0 && as.rlim_cur != RLIM_INFINITY) {
    ::mallopt(M_ARENA_MAX, 2);
  }
}

bool keepFreedMemoryForReuse() {
  // 32 MiB: glibc's largest mmap threshold on 64 bits (a frame's colour and
  // depth at 2560x1600 is 31.25 MiB); setting it also stops its moving.
  constexpr int kMmapThreshold = 32 << 20;
  constexpr int kTrimThreshold = 256 << 20;
  return ::mallopt(M_MMAP_THRESHOLD, kMmapThreshold) == 1 && ::mallopt(M_TRIM_THRESHOLD, kTrimThreshold) == 1;
}

MemoryBudget defaultMemoryBudget(std::uint64_t cap) {
  MemoryBudget budget{cap, ""};
  const std::uint64_t resident = residentBytes();
  auto consider = [&](std::uint64_t bytes, const std::string& why) {
    if (bytes < budget.bytes) {
      budget = {bytes, why};
    }
  };
  rlimit as{};
  if (::getrlimit(RLIMIT_AS, &as) == 0 && as.rlim_cur != RLIM_INFINITY) {
    // Half of the address space left: allocators and thread stacks reserve
    // more address space than they touch.
    const std::uint64_t mapped = procStatusBytes("VmSize:"), limit = as.rlim_cur;
    consider(resident + (limit - std::min(limit, mapped)) / 2,
             "ulimit -v allows " + mebibytes(limit) + ", " + mebibytes(mapped) + " of it mapped already");
  }
  if (const auto cgroup = cgroupMemory()) {
    consider(resident + (cgroup->first - cgroup->second) / 5 * 4,
             "the memory cgroup allows " + mebibytes(cgroup->first) + ", " + mebibytes(cgroup->second) + " in use");
  }
  if (const auto available = availableMemory()) {
    consider(resident + *available / 5 * 4, "the system has " + mebibytes(*available) + " available");
  }
  return budget;
}

} // namespace terrain

namespace terrain {

std::string pathKind(const std::string& path) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::file_status status = fs::status(path, ec);
  if (status.type() == fs::file_type::not_found) {
    return fs::is_symlink(fs::symlink_status(path, ec)) ? "is a link to nothing" : "does not exist";
  }
  if (ec) {
    return "cannot be examined (" + ec.message() + ")";
  }
  switch (status.type()) {
  case fs::file_type::directory: return "is a directory";
  case fs::file_type::regular: return "is a regular file";
  case fs::file_type::fifo: return "is a FIFO";
  case fs::file_type::character: return "is a character device";
  case fs::file_type::block: return "is a block device";
  case fs::file_type::socket: return "is a socket";
  default: return "is not a file or a directory";
  }
}

} // namespace terrain

namespace terrain {

namespace {

std::mutex& partialsMutex() {
  static std::mutex m;
  return m;
}
std::set<std::string>& partials() {
  static std::set<std::string> paths;
  return paths;
}

} // namespace

void registerPartial(const std::string& path) {
  const std::lock_guard lock(partialsMutex());
  partials().insert(path);
}

void forgetPartial(const std::string& path) {
  const std::lock_guard lock(partialsMutex());
  partials().erase(path);
}

void removePartialsOnSignal(const char* tool) {
  std::signal(SIGXFSZ, SIG_IGN); // a write past ulimit -f then fails (EFBIG) where it is checked
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGINT);
  sigaddset(&set, SIGTERM);
  sigaddset(&set, SIGHUP);
  if (pthread_sigmask(SIG_BLOCK, &set, nullptr) != 0) {
    return; // signals keep their default action: partial outputs stay behind, as before
  }
  std::thread([set, tool] {
    int sig = 0;
    while (sigwait(&set, &sig) != 0) {
    }
    const std::lock_guard lock(partialsMutex());
    for (const std::string& p : partials()) {
      std::error_code ec;
      std::filesystem::remove_all(p, ec);
      std::fprintf(stderr, "%s: interrupted (%s): removed %s\n", tool, strsignal(sig), p.c_str());
    }
    std::fflush(stderr);
    std::_Exit(128 + sig);
  }).detach();
}

std::vector<std::string> removeStalePartials(const std::string& path) {
  namespace fs = std::filesystem;
  std::vector<std::string> removed;
  std::string base = fs::absolute(path).lexically_normal().string();
  while (!base.empty() && base.back() == '/') {
    base.pop_back();
  }
  const fs::path parent = fs::path(base).parent_path();
  const std::string prefix = fs::path(base).filename().string() + ".partial-";
  std::error_code ec;
  for (const fs::directory_entry& e : fs::directory_iterator(parent, ec)) {
    const std::string name = e.path().filename().string();
    if (name.rfind(prefix, 0) != 0) {
      continue;
    }
    const std::string digits = name.substr(prefix.size());
    long pid = 0;
    const auto [end, err] = std::from_chars(digits.data(), digits.data() + digits.size(), pid);
    if (err != std::errc{} || end != digits.data() + digits.size() || pid <= 0 || pid == long(::getpid())) {
      continue;
    }
    if (::kill(pid_t(pid), 0) == -1 && errno == ESRCH) {
      std::error_code removeError;
      fs::remove_all(e.path(), removeError);
      if (!removeError) {
        removed.push_back(e.path().string());
      }
    }
  }
  return removed;
}

PartialFile::PartialFile(std::string path) : path_(std::move(path)) { registerPartial(path_); }

PartialFile::~PartialFile() {
  forgetPartial(path_);
  if (!keep_) {
    std::error_code ec;
    std::filesystem::remove(path_, ec);
  }
}

Result<void> writeFileAtomically(const std::string& path, std::string_view bytes) {
  PartialFile temp(path + ".partial-" + std::to_string(::getpid()));
  std::FILE* file = std::fopen(temp.path().c_str(), "wb");
  if (file == nullptr) {
    return fail(path + ": cannot create (" + std::strerror(errno) + ")");
  }
  const bool written = std::fwrite(bytes.data(), 1, bytes.size(), file) == bytes.size();
  const int writeErrno = errno;
  const bool closed = std::fclose(file) == 0;
  if (!written || !closed) {
    return fail(path + ": write failed (" + std::strerror(!written ? writeErrno : errno) + ")");
  }
  std::error_code ec;
  std::filesystem::rename(temp.path(), path, ec);
  if (ec) {
    return fail(path + ": cannot rename into place (" + ec.message() + ")");
  }
  temp.keep();
  return {};
}

namespace {

// Who holds the lock file open at `fd`: its text, at most a line.
std::string lockHolder(int fd) {
  char text[256] = {};
  const ssize_t n = ::pread(fd, text, sizeof text - 1, 0);
  std::string holder(text, n > 0 ? std::size_t(n) : 0);
  holder = holder.substr(0, holder.find('\n'));
  return holder.empty() ? "another run" : holder;
}

bool sameFile(int fd, const std::string& path) {
  struct stat held {
  }, named{};
  return ::fstat(fd, &held) == 0 && ::stat(path.c_str(), &named) == 0 && held.st_dev == named.st_dev &&
         held.st_ino == named.st_ino;
}

} // namespace

Result<OutputLock> OutputLock::acquire(const std::string& path, const std::string& what) {
  // A holder may remove the file between our open and our lock, and a third
  // run make a new one: the lock counts only on the file the path names.
  for (int attempt = 0; attempt < 16; ++attempt) {
    const int fd = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (fd < 0) {
      return fail(what + ": cannot create its lock file " + path + " (" + std::strerror(errno) + ")");
    }
    if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
      const int error = errno;
      const std::string holder = lockHolder(fd);
      ::close(fd);
      if (error == EWOULDBLOCK) {
        return fail(what + ": in use by " + holder + ", which holds " + path +
                    " (wait for it to end, or write elsewhere)");
      }
      return fail(what + ": cannot lock " + path + " (" + std::strerror(error) + ")");
    }
    if (!sameFile(fd, path)) {
      ::close(fd);
      continue;
    }
    const std::string holder =
        std::string(program_invocation_short_name) + " (pid " + std::to_string(::getpid()) + ")\n";
    // Best effort: the holder's name is for messages, the lock is the flock.
    if (::ftruncate(fd, 0) != 0 || ::pwrite(fd, holder.data(), holder.size(), 0) < 0) {
      errno = 0;
    }
    registerPartial(path); // removed if the process is interrupted (removePartialsOnSignal)
    OutputLock lock;
    lock.fd_ = fd;
    lock.path_ = path;
    return lock;
  }
  return fail(what + ": cannot lock " + path + " (it was replaced again and again)");
}

OutputLock::OutputLock(OutputLock&& other) noexcept
    : fd_(std::exchange(other.fd_, -1)), path_(std::move(other.path_)) {}

OutputLock& OutputLock::operator=(OutputLock&& other) noexcept {
  if (this != &other) {
    release();
    fd_ = std::exchange(other.fd_, -1);
    path_ = std::move(other.path_);
  }
  return *this;
}

OutputLock::~OutputLock() { release(); }

void OutputLock::release() {
  if (fd_ >= 0) {
    forgetPartial(path_);
    // While still locked, and only the file this lock holds (the folder may
    // have been removed and another run hold a new lock file there): a
    // waiting run then retries on a new file.
    if (sameFile(fd_, path_)) {
      ::unlink(path_.c_str());
    }
    ::close(fd_);
    fd_ = -1;
  }
}

bool isWithin(const std::string& path, const std::string& directory) {
  std::error_code ec;
  const auto p = std::filesystem::weakly_canonical(std::filesystem::absolute(path, ec), ec);
  const auto d = std::filesystem::weakly_canonical(std::filesystem::absolute(directory, ec), ec);
  if (ec) {
    return false;
  }
  auto pi = p.begin();
  for (auto di = d.begin(); di != d.end(); ++di, ++pi) {
    if (di->empty()) {
      continue; // a trailing separator
    }
    if (pi == p.end() || *pi != *di) {
      return false;
    }
  }
  return true;
}

} // namespace terrain
