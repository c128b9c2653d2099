// parterra-codec-bench: encode and decode throughput (MB/s of raw region
// bytes: 4 per pixel, 8 with depth) and compression ratio of every codec on
// 1280x1024 regions: noise, smooth terrain-like colour, a sparse sort-last
// partial image, full coverage with terrain-like depth, and the PNG files
// named in PARTERRA_BENCH_IMAGES (colon-separated files or directories;
// colour only, background the top-left pixel's colour).

#include <parallel/Codec.h>
#include <parallel/PixelRegion.h>

#include <terrain/gl/ImageFile.h>

#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

using parallel::CodecId;
using parallel::PixelRegion;

namespace {

constexpr int kWidth = 1280, kHeight = 1024;
constexpr std::array<std::uint8_t, 4> kSky{110, 150, 230, 255};

struct Input {
  std::string name;
  PixelRegion region;
  std::array<std::uint8_t, 4> background = kSky;
};

PixelRegion blank(bool withDepth) {
  PixelRegion r;
  r.rect = {0, 0, kWidth, kHeight};
  const std::size_t n = std::size_t(kWidth) * kHeight;
  r.rgba.resize(4 * n);
  if (withDepth) {
    r.depth.resize(n);
  }
  return r;
}

// Smooth colour and relief-like variation, as terrain shading gives.
void terrainColour(std::uint8_t* p, int x, int y, std::mt19937_64& rng) {
  const double h = std::sin(x * 0.021) * std::cos(y * 0.017) + 0.5 * std::sin((x + 2 * y) * 0.05);
  const int shade = int(20 * h) + int(rng() % 3);
  p[0] = std::uint8_t(std::clamp(90 + shade + y / 16, 0, 255));
  p[1] = std::uint8_t(std::clamp(110 + shade, 0, 255));
  p[2] = std::uint8_t(std::clamp(60 + shade / 2, 0, 255));
  p[3] = 255;
}

// Reversed-Z depth of a bumpy ground plane seen at a low angle: linear in y, plus relief.
float terrainDepth(int x, int y) {
  const double ground = 0.0005 + 0.9 * double(y) / kHeight;
  return float(ground * (1.0 + 0.02 * std::sin(x * 0.013) * std::sin(y * 0.029)));
}

std::vector<Input> syntheticInputs() {
  std::vector<Input> inputs;
  std::mt19937_64 rng(5);
  {
    Input in{"noise", blank(true)};
    for (auto& c : in.region.rgba) {
      c = std::uint8_t(rng());
    }
    for (auto& d : in.region.depth) {
      d = float(rng() % (1U << 24)) / float(1U << 24);
    }
    inputs.push_back(std::move(in));
  }
  {
    Input in{"gradient", blank(false)}; // sort-first: colour only
    for (int y = 0; y < kHeight; ++y) {
      for (int x = 0; x < kWidth; ++x) {
        terrainColour(&in.region.rgba[4 * (std::size_t(y) * kWidth + std::size_t(x))], x, y, rng);
      }
    }
    inputs.push_back(std::move(in));
  }
  {
    Input in{"sparse", blank(true)}; // sort-last: a quarter of the frame drawn
    for (int y = 0; y < kHeight; ++y) {
      for (int x = 0; x < kWidth; ++x) {
        const std::size_t i = std::size_t(y) * kWidth + std::size_t(x);
        const bool drawn = y > kHeight / 3 && ((x / 160 + y / 128) % 3 == 0);
        if (drawn) {
          terrainColour(&in.region.rgba[4 * i], x, y, rng);
          in.region.depth[i] = terrainDepth(x, y);
        } else {
          std::memcpy(&in.region.rgba[4 * i], kSky.data(), 4);
        }
      }
    }
    inputs.push_back(std::move(in));
  }
  {
    Input in{"depth", blank(true)}; // full coverage below a horizon, with depth
    for (int y = 0; y < kHeight; ++y) {
      for (int x = 0; x < kWidth; ++x) {
        const std::size_t i = std::size_t(y) * kWidth + std::size_t(x);
        if (y < kHeight / 5) {
          std::memcpy(&in.region.rgba[4 * i], kSky.data(), 4);
        } else {
          terrainColour(&in.region.rgba[4 * i], x, y, rng);
          in.region.depth[i] = terrainDepth(x, y);
        }
      }
    }
    inputs.push_back(std::move(in));
  }
  return inputs;
}

std::vector<Input> pngInputs() {
  std::vector<Input> inputs;
  const char* env = std::getenv("PARTERRA_BENCH_IMAGES");
  if (env == nullptr) {
    return inputs;
  }
  std::vector<std::filesystem::path> files;
  std::stringstream list(env);
  for (std::string item; std::getline(list, item, ':');) {
    if (std::filesystem::is_directory(item)) {
      for (const auto& e : std::filesystem::directory_iterator(item)) {
        if (e.path().extension() == ".png") {
          files.push_back(e.path());
        }
      }
    } else if (!item.empty()) {
      files.emplace_back(item);
    }
  }
  std::sort(files.begin(), files.end());
  for (const auto& file : files) {
    auto image = terrain::gl::readPng(file.string());
    if (!image.ok()) {
      std::cerr << "parterra-codec-bench: " << image.error() << "\n";
      continue;
    }
    Input in;
    in.name = "png:" + file.stem().string();
    in.region.rect = {0, 0, image->width, image->height};
    in.region.rgba = std::move(image->rgba);
    if (!in.region.rgba.empty()) {
      std::memcpy(in.background.data(), in.region.rgba.data(), 4);
    }
    inputs.push_back(std::move(in));
  }
  return inputs;
}

void encodeBenchmark(benchmark::State& state, const parallel::Codec* codec, const Input* in) {
  std::vector<std::byte> out;
  for (auto _ : state) {
    out.clear();
    codec->encode(in->region, in->background, out);
    benchmark::DoNotOptimize(out.data());
  }
  state.SetBytesProcessed(std::int64_t(state.iterations()) * std::int64_t(parallel::rawBytes(in->region)));
  state.counters["ratio"] = double(parallel::rawBytes(in->region)) / double(std::max<std::size_t>(out.size(), 1));
}

void decodeBenchmark(benchmark::State& state, const parallel::Codec* codec, const Input* in) {
  std::vector<std::byte> payload;
  codec->encode(in->region, in->background, payload);
  for (auto _ : state) {
    PixelRegion r; // a fresh region, as the parser decodes into
    r.rect = in->region.rect;
    if (!codec->decode(payload, r, in->region.hasDepth()).ok()) {
      state.SkipWithError("decode failed");
      break;
    }
    benchmark::DoNotOptimize(r.rgba.data());
  }
  state.SetBytesProcessed(std::int64_t(state.iterations()) * std::int64_t(parallel::rawBytes(in->region)));
  state.counters["ratio"] = double(parallel::rawBytes(in->region)) / double(std::max<std::size_t>(payload.size(), 1));
}

} // namespace

int main(int argc, char** argv) {
  static std::vector<Input> inputs = syntheticInputs();
  for (auto& in : pngInputs()) {
    inputs.push_back(std::move(in));
  }
  for (int i = 0; i < parallel::codecCount; ++i) {
    const parallel::Codec* codec = &parallel::codecFor(CodecId(i));
    for (const Input& in : inputs) {
      const std::string name = std::string(codec->name()) + "/" + in.name;
      benchmark::RegisterBenchmark((name + "/encode").c_str(), encodeBenchmark, codec, &in)
          ->Unit(benchmark::kMillisecond);
      benchmark::RegisterBenchmark((name + "/decode").c_str(), decodeBenchmark, codec, &in)
          ->Unit(benchmark::kMillisecond);
    }
  }
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
