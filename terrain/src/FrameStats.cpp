#include <terrain/FrameStats.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>

namespace terrain {

void FrameStats::writeStages(nlohmann::ordered_json& j) const {
  j["frame"] = frame;
  j["rank"] = rank;
  j["select_ms"] = selectMs;
  j["fetch_wait_ms"] = fetchWaitMs;
  j["upload_ms"] = uploadMs;
  j["clear_ms"] = clearMs;
  j["draw_ms"] = drawMs;
  j["readback_ms"] = readbackMs;
}

void FrameStats::writeCounts(nlohmann::ordered_json& j) const {
  j["triangles"] = triangles;
  j["set_triangles"] = setTriangles;
  j["share_pixels"] = sharePixels;
  if (fragments >= 0) {
    j["fragments"] = fragments;
  }
  j["tiles"] = tiles;
  j["substitutions"] = substitutions;
  j["missing"] = missing;
  j["tiles_per_level"] = tilesPerLevel;
  j["cache_hits"] = hits;
  j["cache_misses"] = misses;
  j["bytes_read"] = bytesRead;
  j["max_screen_error"] = maxScreenError;
  j["set_hash"] = setHash;
  j["uploads"] = uploads;
  j["rebuilds"] = rebuilds;
  j["fetch_pending"] = fetchPending;
  j["gpu_bytes"] = gpuBytes;
  j["ram_bytes"] = ramBytes;
}

std::string FrameStats::json() const {
  nlohmann::ordered_json j;
  writeStages(j);
  for (const char* stage : {"compress_ms", "transmit_ms", "wait_ms", "decompress_ms", "composite_ms", "assemble_ms"}) {
    j[stage] = 0.0;
  }
  j["frame_ms"] = frameMs;
  j["virtual_frame_ms"] = 0.0;
  j["bytes_sent"] = std::uint64_t{0};
  j["bytes_received"] = std::uint64_t{0};
  writeCounts(j);
  return j.dump();
}

double median(std::vector<double> values) {
  if (values.empty()) {
    return 0;
  }
  std::sort(values.begin(), values.end());
  const std::size_t n = values.size();
  return n % 2 == 1 ? values[n / 2] : 0.5 * (values[n / 2 - 1] + values[n / 2]);
}

double percentile(std::vector<double> values, double p) {
  if (values.empty()) {
    return 0;
  }
  std::sort(values.begin(), values.end());
  return values[static_cast<std::size_t>(std::lround(p * double(values.size() - 1)))];
}

} // namespace terrain
