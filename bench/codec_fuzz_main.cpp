// parterra-codec-fuzz: a seeded mutation fuzzer of the codecs' decoders
// (CodecFuzz.h). Per codec it encodes random small regions (1..64 a side,
// with and without depth, background-heavy, smooth and noisy), mutates the
// payloads (bit flips, byte sets, truncation, extension, splices, corrupted
// run headers and length fields) and decodes them through the codec and
// parsePartialImage. Run it under ASan for out-of-bounds reads; it checks the
// invariants of every successful decode itself and that unmutated lossless
// payloads round-trip exactly.
//
//   parterra-codec-fuzz [--codec NAME|all] [--executions N] [--seed S] [--corpus DIR] [--replay DIR]...

#include "CodecFuzz.h"
#include "FuzzSupport.h"

#include <CLI/CLI.hpp>

#include <algorithm>
#include <array>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <random>
#include <string>
#include <vector>

using parallel::CodecId;
using parallel::PixelRegion;
using parterra::bench::fuzzInput;
using parterra::bench::mutateOnce;
using parterra::bench::parseFuzzInput;
using parterra::bench::runFuzzCase;
using parterra::bench::writeBytes;

namespace {

constexpr std::array<std::uint8_t, 4> kBackground{110, 150, 230, 255};

struct Seed {
  int width = 1;
  int height = 1;
  bool withDepth = false;
  PixelRegion region;
  std::vector<std::byte> payload;
};

Seed randomSeed(const parallel::Codec& codec, std::mt19937_64& rng) {
  Seed s;
  s.width = 1 + int(rng() % 64);
  s.height = 1 + int(rng() % 64);
  if (rng() % 4 == 0) { // small ones often: most damage is found near the edges
    s.width = 1 + int(rng() % 4);
    s.height = 1 + int(rng() % 4);
  }
  s.withDepth = rng() % 2 == 0;
  s.region.rect = {3, 1, 3 + s.width, 1 + s.height};
  const std::size_t n = std::size_t(s.width) * std::size_t(s.height);
  s.region.rgba.resize(4 * n);
  if (s.withDepth) {
    s.region.depth.resize(n);
  }
  const int style = int(rng() % 3); // 0 background-heavy, 1 smooth, 2 noise
  const double sky = style == 0 ? 0.9 : style == 1 ? 0.3 : 0.1;
  std::uniform_real_distribution<double> unit(0, 1);
  for (std::size_t i = 0; i < n; ++i) {
    std::uint8_t* p = &s.region.rgba[4 * i];
    const bool background = unit(rng) < sky || (style == 1 && (i / 7) % 3 == 0);
    if (background) {
      std::memcpy(p, kBackground.data(), 4);
    } else if (style == 2) {
      for (int k = 0; k < 4; ++k) {
        p[k] = std::uint8_t(rng());
      }
    } else {
      p[0] = std::uint8_t(60 + i % 40);
      p[1] = std::uint8_t(100 + i / 9 % 30);
      p[2] = 50;
      p[3] = rng() % 50 == 0 ? 128 : 255;
    }
    if (s.withDepth) {
      s.region.depth[i] = background ? 0.0f : float(0.1 + 0.8 * (style == 2 ? unit(rng) : double(i % 97) / 97.0));
    }
  }
  codec.encode(s.region, kBackground, s.payload);
  return s;
}

void mutate(std::vector<std::byte>& bytes, const std::vector<Seed>& pool, std::mt19937_64& rng) {
  const int edits = 1 + int(rng() % 4);
  for (int e = 0; e < edits; ++e) {
    const std::size_t size = bytes.size();
    const std::size_t at = size == 0 ? 0 : rng() % size;
    switch (rng() % 9) {
    case 0: // a huge run header (LEB128) in place
      if (size > 0) {
        static constexpr std::uint8_t huge[] = {0xff, 0xff, 0xff, 0xff, 0x0f};
        for (std::size_t k = 0; k < 5 && at + k < size; ++k) {
          bytes[at + k] = std::byte(huge[k]);
        }
      }
      break;
    case 1: // a length field: the first u32 (lz4, zstd), grown or shrunk
      if (size >= 4) {
        std::uint32_t v;
        std::memcpy(&v, bytes.data(), 4);
        v = rng() % 2 == 0 ? v + std::uint32_t(rng() % 8) - 4U : std::uint32_t(rng());
        std::memcpy(bytes.data(), &v, 4);
      }
      break;
    default: mutateOnce(bytes, pool[rng() % pool.size()].payload, rng); break;
    }
  }
}

// Fuzzes one codec; returns false when an unmutated payload does not round-trip.
bool fuzzCodec(CodecId id, long long executions, std::uint64_t seed, const std::string& corpus) {
  const parallel::Codec& codec = parallel::codecFor(id);
  std::mt19937_64 rng(seed * 0x9e3779b97f4a7c15ULL + std::uint64_t(id));
  std::vector<Seed> pool;
  pool.reserve(64);
  for (int i = 0; i < 64; ++i) {
    pool.push_back(randomSeed(codec, rng));
  }
  long long accepted = 0;
  int saved = 0;
  const auto start = std::chrono::steady_clock::now();
  std::vector<std::byte> bytes;
  for (long long e = 0; e < executions; ++e) {
    if (e % 512 == 511) {
      pool[rng() % pool.size()] = randomSeed(codec, rng);
    }
    const Seed& s = pool[rng() % pool.size()];
    bytes = s.payload;
    const bool pristine = rng() % 64 == 0;
    if (!pristine) {
      mutate(bytes, pool, rng);
    }
    int width = s.width;
    int height = s.height;
    bool withDepth = s.withDepth;
    if (!pristine && rng() % 16 == 0) { // the payload of another size or flag
      width = 1 + int(rng() % 64);
      height = 1 + int(rng() % 64);
      withDepth = rng() % 2 == 0;
    }
    const auto input = fuzzInput(id, width, height, withDepth, bytes);
    const bool ok = runFuzzCase(parseFuzzInput(input));
    accepted += ok ? 1 : 0;
    if (pristine) {
      PixelRegion back;
      back.rect = s.region.rect;
      if (!ok || !codec.decode(s.payload, back, s.withDepth).ok() || back.depth != s.region.depth ||
          (codec.lossless() && back.rgba != s.region.rgba)) {
        std::cerr << codec.name() << ": a valid " << s.width << "x" << s.height << " payload does not round-trip\n";
        if (!corpus.empty()) {
          writeBytes(std::filesystem::path(corpus) / (std::string(codec.name()) + "-roundtrip.bin"), input);
        }
        return false;
      }
    } else if (ok && !corpus.empty() && saved < 4 && bytes != s.payload) {
      // A damaged payload that still decodes: an interesting seed.
      writeBytes(std::filesystem::path(corpus) /
                     (std::string(codec.name()) + "-accepted-" + std::to_string(saved++) + ".bin"),
                 input);
    }
  }
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::printf("%-14s %12lld executions %10.1f s %12.0f exec/s %6.2f%% accepted\n", std::string(codec.name()).c_str(),
              executions, seconds, double(executions) / std::max(seconds, 1e-9),
              100.0 * double(accepted) / double(std::max(executions, 1LL)));
  std::fflush(stdout);
  if (!corpus.empty()) { // a valid payload of each codec
    const Seed& s = pool.front();
    writeBytes(std::filesystem::path(corpus) / (std::string(codec.name()) + "-valid.bin"),
               fuzzInput(id, s.width, s.height, s.withDepth, s.payload));
  }
  return true;
}

} // namespace

int main(int argc, char** argv) {
  CLI::App app{"parterra-codec-fuzz: seeded mutation fuzzing of the image codecs' decoders"};
  std::string codecName = "all";
  parterra::bench::FuzzOptions options;
  app.add_option("--codec", codecName, "codec to fuzz, or all");
  parterra::bench::addFuzzOptions(app, options, "decodes per codec");
  CLI11_PARSE(app, argc, argv);

  if (!options.replay.empty()) {
    return parterra::bench::replayInputs("parterra-codec-fuzz", options.replay, [](std::span<const std::byte> input) {
      return runFuzzCase(parseFuzzInput(input));
    });
  }

  std::vector<CodecId> ids;
  if (codecName == "all") {
    for (int i = 0; i < parallel::codecCount; ++i) {
      ids.push_back(CodecId(i));
    }
  } else {
    const auto id = parallel::codecByName(codecName);
    if (!id.ok()) {
      std::cerr << "parterra-codec-fuzz: " << id.error() << "\n";
      return 2;
    }
    ids.push_back(*id);
  }
  if (!options.corpus.empty()) {
    std::filesystem::create_directories(options.corpus);
  }
  const auto start = std::chrono::steady_clock::now();
  bool ok = true;
  for (const CodecId id : ids) {
    ok = fuzzCodec(id, options.executions, options.seed, options.corpus) && ok;
  }
  std::printf("total %.1f s\n", std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
  return ok ? 0 : 1;
}
