#pragma once
// What the seeded fuzzers (parterra-codec-fuzz, parterra-store-fuzz) share:
// generic byte edits and the corpus files they read and write.

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <random>
#include <span>
#include <string>
#include <vector>

namespace CLI {
class App;
}

namespace parterra::bench {

// The options every seeded fuzzer takes, after its own selection option.
struct FuzzOptions {
  long long executions = 10'000'000;
  std::uint64_t seed = 1;
  std::string corpus;              // where to write seeds and failing inputs
  std::vector<std::string> replay; // inputs to run instead of fuzzing
};
void addFuzzOptions(CLI::App& app, FuzzOptions& options, const std::string& unit);

// Runs every input of `where` (files, or the files of directories) through
// `run` and prints how many were accepted; the exit code: 0, 1 when there was
// nothing to run, 2 naming a path that does not exist.
int replayInputs(const std::string& tool, const std::vector<std::string>& where,
                 const std::function<bool(std::span<const std::byte>)>& run);

// One generic edit at a random place: a bit flip, an interesting or random
// byte, truncation, extension with random bytes, deletion or duplication of
// a chunk, or a splice of the tail of `other`.
void mutateOnce(std::vector<std::byte>& bytes, std::span<const std::byte> other, std::mt19937_64& rng);

// The files named, and the files in the directories named (sorted); throws
// std::runtime_error naming a path that is neither.
std::vector<std::filesystem::path> inputFiles(const std::vector<std::string>& where);
std::vector<std::byte> readBytes(const std::filesystem::path& path);
bool writeBytes(const std::filesystem::path& path, std::span<const std::byte> bytes);

} // namespace parterra::bench
