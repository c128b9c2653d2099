#pragma once
// Partial images for the compositing tests, generated from a seed so that
// every rank (and every MPI process) can regenerate every rank's image, and
// the brute-force reference: per pixel, the colour of the lowest rank among
// those with the largest depth.

#include <parallel/Decomposition.h>
#include <parallel/PixelRegion.h>

#include <terrain/Image.h>

#include <algorithm>
#include <array>
#include <bit>
#include <cstdint>
#include <cstring>
#include <limits>
#include <random>
#include <string>
#include <vector>

namespace parterra::test {

enum class Scene {
  random,       // 0-4 regions per rank, overlapping, depth with sky holes, quantised depths (ties), some colour-only
  background,   // every rank: no regions, or regions whose depth is 0 everywhere
  onePixel,     // one rank has one pixel, the others nothing
  equalDepth,   // every rank covers the viewport at the same depth: the lowest rank must win everywhere
  edges,        // regions along the four edges and in the corners
  sortFirst,    // rank i: its vertical strip, colour only
  fullCoverage, // rank i: one region over the viewport with depth > 0 everywhere (exact plan sizes)
};

inline const char* sceneName(Scene s) {
  switch (s) {
  case Scene::random: return "random";
  case Scene::background: return "background";
  case Scene::onePixel: return "onePixel";
  case Scene::equalDepth: return "equalDepth";
  case Scene::edges: return "edges";
  case Scene::sortFirst: return "sortFirst";
  case Scene::fullCoverage: return "fullCoverage";
  }
  return "?";
}

inline parallel::PixelRegion filledRegion(std::mt19937_64& rng, terrain::ScreenRect rect, bool withDepth,
                                          double skyShare, int depthLevels) {
  parallel::PixelRegion r;
  r.rect = rect;
  const std::size_t n = std::size_t(rect.area());
  r.rgba.resize(n * 4);
  std::uniform_int_distribution<int> byte(0, 255);
  for (auto& c : r.rgba) {
    c = std::uint8_t(byte(rng));
  }
  if (withDepth) {
    r.depth.resize(n);
    std::uniform_real_distribution<double> unit(0.0, 1.0);
    std::uniform_int_distribution<int> level(1, depthLevels);
    for (auto& d : r.depth) {
      if (unit(rng) < skyShare) {
        d = 0.0f;
      } else {
        d = depthLevels > 0 ? float(level(rng)) / float(depthLevels) : float(0.001 + unit(rng));
      }
    }
  }
  return r;
}

inline terrain::ScreenRect randomRect(std::mt19937_64& rng, int w, int h) {
  std::uniform_int_distribution<int> xs(0, w);
  std::uniform_int_distribution<int> ys(0, h);
  int x0 = xs(rng);
  int x1 = xs(rng);
  int y0 = ys(rng);
  int y1 = ys(rng);
  return {std::min(x0, x1), std::min(y0, y1), std::max(x0, x1), std::max(y0, y1)};
}

// Rank `rank`'s image of `ranks`: the same on every process for the same arguments.
inline parallel::PartialImage partialImage(Scene scene, std::uint64_t seed, int rank, int ranks, int w, int h) {
  std::mt19937_64 rng(seed * 1000003ULL + std::uint64_t(rank) * 7919ULL + std::uint64_t(scene));
  parallel::PartialImage image;
  image.width = w;
  image.height = h;
  std::uniform_int_distribution<int> pick(0, 99);
  switch (scene) {
  case Scene::random: {
    const int regions = pick(rng) % 5;
    for (int i = 0; i < regions; ++i) {
      const bool withDepth = pick(rng) >= 15;
      const int levels = pick(rng) < 50 ? 4 : 0; // few levels: many ties between ranks
      image.regions.push_back(filledRegion(rng, randomRect(rng, w, h), withDepth, 0.2, levels));
    }
    break;
  }
  case Scene::background:
    if (rank % 2 == 1) {
      image.regions.push_back(filledRegion(rng, randomRect(rng, w, h), true, 1.0, 0));
    }
    break;
  case Scene::onePixel:
    if (rank == ranks / 2) {
      std::uniform_int_distribution<int> xs(0, w - 1);
      std::uniform_int_distribution<int> ys(0, h - 1);
      const int x = xs(rng);
      const int y = ys(rng);
      image.regions.push_back(filledRegion(rng, {x, y, x + 1, y + 1}, true, 0.0, 4));
    }
    break;
  case Scene::equalDepth: {
    parallel::PixelRegion r = filledRegion(rng, {0, 0, w, h}, true, 0.0, 1);
    std::fill(r.depth.begin(), r.depth.end(), 0.5f);
    image.regions.push_back(std::move(r));
    break;
  }
  case Scene::edges: {
    const int t = std::max(1, std::min(w, h) / 4);
    const terrain::ScreenRect rects[] = {{0, 0, w, t},     {0, h - t, w, h}, {0, 0, t, h},
                                         {w - t, 0, w, h}, {0, 0, 1, 1},     {w - 1, h - 1, w, h}};
    const auto& rect = rects[std::size_t(rank) % 6];
    image.regions.push_back(filledRegion(rng, rect, rank % 3 != 2, 0.1, 3));
    break;
  }
  case Scene::sortFirst:
    image.regions.push_back(filledRegion(rng, parallel::verticalStrips(w, h, ranks)[std::size_t(rank)], false, 0, 0));
    break;
  case Scene::fullCoverage: image.regions.push_back(filledRegion(rng, {0, 0, w, h}, true, 0.0, 0)); break;
  }
  return image;
}

// The brute-force compositor: nearest depth wins, the lowest rank (and earlier region) on ties;
// a colour-only region counts as nearest; depth 0 and no region are background.
inline terrain::Image referenceComposite(const std::vector<parallel::PartialImage>& ranks,
                                         std::array<std::uint8_t, 4> background) {
  terrain::Image out;
  out.width = ranks.at(0).width;
  out.height = ranks.at(0).height;
  out.rgba.resize(out.pixels() * 4);
  bool anyDepth = false;
  for (const auto& image : ranks) {
    for (const auto& r : image.regions) {
      anyDepth = anyDepth || (r.hasDepth() && !r.rect.empty());
    }
  }
  if (anyDepth) {
    out.depth.resize(out.pixels());
  }
  const float nearest = std::numeric_limits<float>::infinity();
  for (int y = 0; y < out.height; ++y) {
    for (int x = 0; x < out.width; ++x) {
      float best = 0.0f;
      const std::uint8_t* colour = background.data();
      for (const auto& image : ranks) {
        for (const auto& r : image.regions) {
          if (x < r.rect.x0 || x >= r.rect.x1 || y < r.rect.y0 || y >= r.rect.y1) {
            continue;
          }
          const std::size_t i =
              std::size_t(y - r.rect.y0) * std::size_t(r.rect.x1 - r.rect.x0) + std::size_t(x - r.rect.x0);
          const float d = r.hasDepth() ? r.depth[i] : nearest;
          if (d > best) {
            best = d;
            colour = &r.rgba[4 * i];
          }
        }
      }
      const std::size_t o = std::size_t(y) * std::size_t(out.width) + std::size_t(x);
      std::memcpy(&out.rgba[4 * o], colour, 4);
      if (anyDepth) {
        out.depth[o] = best < nearest ? best : 0.0f;
      }
    }
  }
  return out;
}

// Bit-exact comparison (depth compared as bits); empty when equal, else what differs first.
inline std::string imageDifference(const terrain::Image& a, const terrain::Image& b) {
  if (a.width != b.width || a.height != b.height) {
    return "size " + std::to_string(a.width) + "x" + std::to_string(a.height) + " vs " + std::to_string(b.width) + "x" +
           std::to_string(b.height);
  }
  if (a.depth.size() != b.depth.size()) {
    return "depth planes of " + std::to_string(a.depth.size()) + " and " + std::to_string(b.depth.size()) + " values";
  }
  for (std::size_t i = 0; i < a.pixels(); ++i) {
    const int x = int(i % std::size_t(a.width));
    const int y = int(i / std::size_t(a.width));
    if (std::memcmp(&a.rgba[4 * i], &b.rgba[4 * i], 4) != 0) {
      return "colour at (" + std::to_string(x) + "," + std::to_string(y) + ")";
    }
    if (!a.depth.empty() && std::bit_cast<std::uint32_t>(a.depth[i]) != std::bit_cast<std::uint32_t>(b.depth[i])) {
      return "depth at (" + std::to_string(x) + "," + std::to_string(y) + "): " + std::to_string(a.depth[i]) + " vs " +
             std::to_string(b.depth[i]);
    }
  }
  return {};
}

} // namespace parterra::test
