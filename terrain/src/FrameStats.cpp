#include <terrain/FrameStats.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>

namespace terrain {

std::string FrameStats::json() const {
  nlohmann::ordered_json j;
  j["frame"] = frame;
  j["rank"] = rank;
  j["select_ms"] = selectMs;
  j["fetch_wait_ms"] = fetchWaitMs;
  j["upload_ms"] = uploadMs;
  j["clear_ms"] = clearMs;
  j["draw_ms"] = drawMs;
  j["readback_ms"] = readbackMs;
  j["compress_ms"] = compressMs;
  j["transmit_ms"] = transmitMs;
  j["wait_ms"] = waitMs;
  j["decompress_ms"] = decompressMs;
  j["composite_ms"] = compositeMs;
  j["assemble_ms"] = assembleMs;
  if (!compositor.empty()) {
    j["compositor"] = compositor;
  }
  if (!codec.empty()) {
    j["codec"] = codec;
    j["codec_ratio"] = codecRatio;
    j["roi_ms"] = roiMs;
    j["roi_regions"] = roiRegions;
    j["roi_pixels"] = roiPixels;
  }
  if (!balancer.empty()) {
    j["balancer"] = balancer;
    j["render_ms"] = renderMs;
    j["slowdown"] = slowdown;
    if (!bounds.empty()) {
      j["bounds"] = bounds;
      j["imbalance"] = imbalance;
      j["balance_ms"] = balanceMs;
      j["fill_weight"] = fillWeight;
    }
  }
  j["frame_ms"] = frameMs;
  j["virtual_frame_ms"] = virtualFrameMs;
  if (!tracedMs.empty()) {
    nlohmann::ordered_json cpu = nlohmann::ordered_json::object();
    for (const auto& [stage, ms] : tracedMs) {
      cpu[stage] = ms;
    }
    j["traced_ms"] = cpu;
  }
  j["bytes_sent"] = bytesSent;
  j["bytes_received"] = bytesReceived;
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
