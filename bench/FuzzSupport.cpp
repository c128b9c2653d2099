#include "FuzzSupport.h"

#include <CLI/CLI.hpp>

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <iterator>
#include <stdexcept>

namespace parterra::bench {

void mutateOnce(std::vector<std::byte>& bytes, std::span<const std::byte> other, std::mt19937_64& rng) {
  const std::size_t size = bytes.size();
  const std::size_t at = size == 0 ? 0 : rng() % size;
  switch (rng() % 7) {
  case 0:
    if (size > 0) {
      bytes[at] ^= std::byte(1U << (rng() % 8));
    }
    break;
  case 1:
    if (size > 0) {
      static constexpr std::uint8_t interesting[] = {0x00, 0x01, 0x7f, 0x80, 0xfe, 0xff};
      bytes[at] = std::byte(rng() % 2 == 0 ? interesting[rng() % 6] : std::uint8_t(rng()));
    }
    break;
  case 2: bytes.resize(at); break; // truncation
  case 3: {                        // extension
    const std::size_t more = 1 + rng() % 16;
    for (std::size_t k = 0; k < more; ++k) {
      bytes.push_back(std::byte(rng()));
    }
    break;
  }
  case 4: // splice: the tail of another input
    if (!other.empty()) {
      const std::size_t from = rng() % other.size();
      bytes.resize(at);
      bytes.insert(bytes.end(), other.begin() + std::ptrdiff_t(from), other.end());
    }
    break;
  case 5: // delete a chunk
    if (size > 0) {
      const std::size_t len = 1 + rng() % std::min<std::size_t>(size - at, 8);
      bytes.erase(bytes.begin() + std::ptrdiff_t(at), bytes.begin() + std::ptrdiff_t(at + len));
    }
    break;
  default: // duplicate a chunk
    if (size > 0) {
      const std::size_t len = 1 + rng() % std::min<std::size_t>(size - at, 8);
      const std::vector<std::byte> chunk(bytes.begin() + std::ptrdiff_t(at), bytes.begin() + std::ptrdiff_t(at + len));
      bytes.insert(bytes.begin() + std::ptrdiff_t(at), chunk.begin(), chunk.end());
    }
    break;
  }
}

std::vector<std::filesystem::path> inputFiles(const std::vector<std::string>& where) {
  std::vector<std::filesystem::path> paths;
  for (const auto& w : where) {
    if (std::filesystem::is_directory(w)) {
      std::vector<std::filesystem::path> inside;
      for (const auto& entry : std::filesystem::directory_iterator(w)) {
        inside.push_back(entry.path());
      }
      std::sort(inside.begin(), inside.end());
      paths.insert(paths.end(), inside.begin(), inside.end());
    } else if (std::filesystem::is_regular_file(w)) {
      paths.emplace_back(w);
    } else {
      throw std::runtime_error(w + ": no such file or directory of inputs");
    }
  }
  return paths;
}

std::vector<std::byte> readBytes(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  const std::vector<char> chars((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::vector<std::byte> bytes(chars.size());
  std::transform(chars.begin(), chars.end(), bytes.begin(), [](char c) { return std::byte(c); });
  return bytes;
}

bool writeBytes(const std::filesystem::path& path, std::span<const std::byte> bytes) {
  std::ofstream out(path, std::ios::binary);
  out.write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(bytes.size()));
  return bool(out);
}

void addFuzzOptions(CLI::App& app, FuzzOptions& options, const std::string& unit) {
  app.add_option("--executions", options.executions, unit + " to run")->check(CLI::NonNegativeNumber);
  app.add_option("--seed", options.seed, "random seed");
  app.add_option("--corpus", options.corpus, "directory to write seeds and failing inputs to");
  app.add_option("--replay", options.replay, "run every file of these directories (or files) and exit");
}

int replayInputs(const std::string& tool, const std::vector<std::string>& where,
                 const std::function<bool(std::span<const std::byte>)>& run) {
  std::vector<std::filesystem::path> paths;
  try {
    paths = inputFiles(where);
  } catch (const std::exception& e) {
    std::cerr << tool << ": --replay: " << e.what() << "\n";
    return 2;
  }
  int accepted = 0;
  for (const auto& path : paths) {
    accepted += run(readBytes(path)) ? 1 : 0;
  }
  std::printf("replayed %zu inputs, %d accepted\n", paths.size(), accepted);
  return paths.empty() ? 1 : 0;
}

} // namespace parterra::bench
