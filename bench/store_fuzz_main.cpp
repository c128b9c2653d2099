// parterra-store-fuzz: a seeded mutation fuzzer of the store and path
// readers (StoreFuzz.h): the tile decoder, the index and manifest readers and
// the keyframe parser. Per target it makes valid inputs (encoded tiles of
// every sample type and codec, whole indexes of the fuzz grid, manifests of
// the three frame kinds, the built-in paths and absolute keyframes), mutates
// them (byte edits, splices, and for the text formats the format's tokens and
// numbers at the edges) and runs the reader. Run it under ASan and UBSan for
// bad reads; it checks the invariants of every accepted input itself and that
// every unmutated input is accepted. An input that aborts inside a library
// (an assertion) is written to store-fuzz-crash.bin.
//
//   parterra-store-fuzz [--target NAME|all] [--executions N] [--seed S] [--corpus DIR] [--replay DIR]...

#include "FuzzSupport.h"
#include "StoreFuzz.h"

#include <CLI/CLI.hpp>

#include <algorithm>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <random>
#include <string>
#include <vector>

#include <fcntl.h>
#include <unistd.h>

using parterra::bench::StoreTarget;

namespace {

// The input being run, for the abort handler: an assertion inside a
// library aborts before the harness can say what it ran.
const std::vector<std::byte>* running = nullptr;

extern "C" void writeRunningInput(int sig) {
  if (running != nullptr) {
    const int fd = ::open("store-fuzz-crash.bin", O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (fd >= 0) {
      const ssize_t ignored = ::write(fd, running->data(), running->size());
      (void)ignored;
      ::close(fd);
    }
    static constexpr char note[] = "parterra-store-fuzz: the input that aborted is in store-fuzz-crash.bin\n";
    const ssize_t ignored = ::write(2, note, sizeof note - 1);
    (void)ignored;
  }
  std::signal(sig, SIG_DFL);
  std::raise(sig);
}

void mutate(std::vector<std::byte>& body, StoreTarget target, const std::vector<std::vector<std::byte>>& pool,
            std::mt19937_64& rng) {
  const auto words = parterra::bench::storeDictionary(target);
  const int edits = 1 + int(rng() % 4);
  for (int e = 0; e < edits; ++e) {
    const std::size_t at = body.empty() ? 0 : rng() % body.size();
    if (!words.empty() && rng() % 5 < 2) { // a token of the format, inserted or in place of a number
      const std::string_view w = words[rng() % words.size()];
      const auto* p = reinterpret_cast<const std::byte*>(w.data());
      std::size_t end = at;
      if (rng() % 2 == 0) {
        auto digit = [&](std::size_t i) {
          const char c = static_cast<char>(body[i]);
          return (c >= '0' && c <= '9') || c == '.' || c == '-' || c == 'e' || c == '+';
        };
        while (end < body.size() && digit(end)) {
          ++end;
        }
      }
      body.erase(body.begin() + std::ptrdiff_t(at), body.begin() + std::ptrdiff_t(end));
      body.insert(body.begin() + std::ptrdiff_t(at), p, p + w.size());
    } else if (target == StoreTarget::tile && rng() % 8 == 0 && body.size() >= 4) {
      body[rng() % 4] = std::byte(rng()); // another type, codec or size for the payload
    } else {
      const auto& other = pool[rng() % pool.size()];
      parterra::bench::mutateOnce(body, std::span(other).subspan(std::min<std::size_t>(1, other.size())), rng);
    }
  }
}

// Fuzzes one target; returns false when an unmutated input is refused.
bool fuzzTarget(StoreTarget target, long long executions, std::uint64_t seed, const std::string& corpus) {
  const std::string name(parterra::bench::storeTargetName(target));
  std::mt19937_64 rng(seed * 0x9e3779b97f4a7c15ULL + std::uint64_t(target));
  const auto pool = parterra::bench::storeSeeds(target, rng);
  long long accepted = 0;
  int saved = 0;
  const auto start = std::chrono::steady_clock::now();
  std::vector<std::byte> body;
  for (long long e = 0; e < executions; ++e) {
    const auto& s = pool[rng() % pool.size()];
    body.assign(s.begin() + 1, s.end());
    const bool pristine = rng() % 64 == 0;
    if (!pristine) {
      mutate(body, target, pool, rng);
    }
    const auto input = parterra::bench::storeFuzzInput(target, body);
    running = &input;
    const bool ok = parterra::bench::runStoreFuzzCase(input);
    running = nullptr;
    accepted += ok ? 1 : 0;
    if (pristine && !ok) {
      std::cerr << name << ": a valid input is refused\n";
      if (!corpus.empty()) {
        parterra::bench::writeBytes(std::filesystem::path(corpus) / (name + "-refused.bin"), input);
      }
      return false;
    }
    if (!pristine && ok && !corpus.empty() && saved < 4 && input != s) {
      // A damaged input that is still accepted: an interesting seed.
      parterra::bench::writeBytes(
          std::filesystem::path(corpus) / (name + "-accepted-" + std::to_string(saved++) + ".bin"), input);
    }
  }
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::printf("%-10s %12lld executions %10.1f s %12.0f exec/s %6.2f%% accepted\n", name.c_str(), executions, seconds,
              double(executions) / std::max(seconds, 1e-9),
              100.0 * double(accepted) / double(std::max(executions, 1LL)));
  std::fflush(stdout);
  if (!corpus.empty()) { // the valid inputs
    for (std::size_t i = 0; i < pool.size() && i < 8; ++i) {
      parterra::bench::writeBytes(std::filesystem::path(corpus) / (name + "-valid-" + std::to_string(i) + ".bin"),
                                  pool[i]);
    }
  }
  return true;
}

} // namespace

int main(int argc, char** argv) {
  CLI::App app{"parterra-store-fuzz: seeded mutation fuzzing of the tile decoder, the index and manifest readers "
               "and the keyframe parser"};
  std::string targetName = "all";
  parterra::bench::FuzzOptions options;
  app.add_option("--target", targetName, "tile, index, manifest, keyframes, or all");
  parterra::bench::addFuzzOptions(app, options, "inputs per target");
  CLI11_PARSE(app, argc, argv);

  if (!options.replay.empty()) {
    return parterra::bench::replayInputs("parterra-store-fuzz", options.replay, parterra::bench::runStoreFuzzCase);
  }

  std::vector<StoreTarget> targets;
  if (targetName == "all") {
    for (int i = 0; i < parterra::bench::storeTargetCount; ++i) {
      targets.push_back(StoreTarget(i));
    }
  } else if (const auto t = parterra::bench::storeTargetByName(targetName)) {
    targets.push_back(*t);
  } else {
    std::cerr << "parterra-store-fuzz: --target: unknown target '" << targetName
              << "' (expected tile, index, manifest, keyframes or all)\n";
    return 2;
  }
  if (!options.corpus.empty()) {
    std::filesystem::create_directories(options.corpus);
  }
  std::signal(SIGABRT, writeRunningInput);
  const auto start = std::chrono::steady_clock::now();
  bool ok = true;
  for (const StoreTarget t : targets) {
    ok = fuzzTarget(t, options.executions, options.seed, options.corpus) && ok;
  }
  std::printf("total %.1f s\n", std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
  return ok ? 0 : 1;
}
