#pragma once
// Shared helpers of the test suites: the real-data folder, scratch
// directories and running the CLI.

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <sys/wait.h>
#include <unistd.h>
#include <vector>

namespace parterra::test {

namespace fs = std::filesystem;

// The real DEMs: $PARTERRA_DATA, default ../shared/data beside the checkout.
inline fs::path dataDir() {
  const char* env = std::getenv("PARTERRA_DATA");
  return env != nullptr && *env != 0 ? fs::path(env) : fs::path(PARTERRA_SOURCE_DIR) / ".." / "shared" / "data";
}

inline bool inCi() {
  const char* ci = std::getenv("CI");
  return ci != nullptr && std::string(ci) == "true";
}

// Path of a real data file; skips the test when it is missing, or fails it in CI.
// NOLINTBEGIN(bugprone-macro-parentheses): `var` names a declaration
#define PARTERRA_REQUIRE_DATA(var, relative)                                                                           \
  const std::string var = (parterra::test::dataDir() / (relative)).string();                                           \
  if (!std::filesystem::exists(var)) {                                                                                 \
    if (parterra::test::inCi()) {                                                                                      \
      FAIL() << "real test data missing in CI: " << var << " (set PARTERRA_DATA)";                                     \
    }                                                                                                                  \
    GTEST_SKIP() << "real test data missing: " << var << " (set PARTERRA_DATA)";                                       \
  }
// NOLINTEND(bugprone-macro-parentheses)

// Whether this build runs under AddressSanitizer (the asan preset, .ci/run's
// sanitizer pass). Its shadow memory and quarantine are resident memory too,
// so checks of the tools' own memory budgets do not hold there.
#if defined(__SANITIZE_ADDRESS__)
inline constexpr bool kUnderAddressSanitizer = true;
#else
inline constexpr bool kUnderAddressSanitizer = false;
#endif
// Whether malloc is a sanitizer's own (AddressSanitizer or ThreadSanitizer),
// which glibc's malloc options do not reach.
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
inline constexpr bool kSanitizerAllocator = true;
#else
inline constexpr bool kSanitizerAllocator = false;
#endif
#define PARTERRA_SKIP_MEMORY_BUDGET_UNDER_ASAN()                                                                       \
  if (parterra::test::kUnderAddressSanitizer) {                                                                        \
    GTEST_SKIP() << "memory budgets count resident memory, which AddressSanitizer's shadow and quarantine inflate";    \
  }

// A fresh scratch directory per test, removed afterwards.
class ScratchDir {
public:
  ScratchDir() {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    path_ = fs::path(::testing::TempDir()) / ("parterra-" + std::string(info->test_suite_name()) + "-" + info->name() +
                                              "-" + std::to_string(::getpid()));
    fs::remove_all(path_);
    fs::create_directories(path_);
  }
  ~ScratchDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  ScratchDir(const ScratchDir&) = delete;
  ScratchDir& operator=(const ScratchDir&) = delete;
  std::string operator/(const std::string& name) const { return (path_ / name).string(); }
  const fs::path& path() const { return path_; }
  // Entries of the directory, for "nothing half-written" checks.
  std::vector<std::string> list() const {
    std::vector<std::string> names;
    for (const auto& e : fs::directory_iterator(path_)) {
      names.push_back(e.path().filename().string());
    }
    std::sort(names.begin(), names.end());
    return names;
  }

private:
  fs::path path_;
};

struct CommandResult {
  int exitCode = -1;
  std::string output; // stdout and stderr together
};

// Runs a shell command, stdout and stderr together.
inline CommandResult runCommand(const std::string& commandLine) {
  const std::string command = commandLine + " 2>&1";
  CommandResult r;
  FILE* pipe = ::popen(command.c_str(), "r");
  if (pipe == nullptr) {
    return r;
  }
  std::array<char, 4096> buf{};
  std::size_t n = 0;
  while ((n = std::fread(buf.data(), 1, buf.size(), pipe)) > 0) {
    r.output.append(buf.data(), n);
  }
  const int status = ::pclose(pipe);
  r.exitCode = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

// Runs parterra-tile with `args` (already shell-quoted where needed).
inline CommandResult runTile(const std::string& args) {
  return runCommand(std::string(PARTERRA_TILE_EXE) + " --quiet " + args);
}

inline std::string quote(const std::string& s) { return "'" + s + "'"; }

// The start of a command line that runs what follows on `ranks` ranks
// under mpirun (as root too, oversubscribed on this 2-core machine), ended
// after `seconds` (exit code 124) so that a hang fails the test instead of
// stalling the suite. `wrapper` runs mpirun itself, e.g. "xvfb-run -a " for
// a display.
inline std::string mpirun(int ranks, const std::string& wrapper = "", int seconds = 300) {
  return "OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_rmaps_base_oversubscribe=1 " + wrapper +
         "timeout " + std::to_string(seconds) + " mpirun --oversubscribe --bind-to none -n " + std::to_string(ranks) +
         " ";
}

} // namespace parterra::test
