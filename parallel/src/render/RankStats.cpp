#include <parallel/render/RankStats.h>

#include <nlohmann/json.hpp>

namespace parallel {

std::string statsLine(const RankStats& stats, const std::vector<std::pair<std::string, double>>& extra) {
  const CompositeStats& c = stats.composite;
  const loadbalance::BalanceStats& b = stats.balance;
  nlohmann::ordered_json j;
  stats.frame.writeStages(j);
  j["compress_ms"] = c.compressMs;
  j["transmit_ms"] = c.transmitMs;
  j["wait_ms"] = c.waitMs;
  j["decompress_ms"] = c.decompressMs;
  j["composite_ms"] = c.compositeMs;
  j["assemble_ms"] = c.assembleMs;
  if (!c.compositor.empty()) {
    j["compositor"] = c.compositor;
  }
  if (!c.codec.empty()) {
    j["codec"] = c.codec;
    j["codec_ratio"] = c.codecRatio;
    j["roi_ms"] = c.roiMs;
    j["roi_regions"] = c.roiRegions;
    j["roi_pixels"] = c.roiPixels;
  }
  if (!b.balancer.empty()) {
    j["balancer"] = b.balancer;
    j["render_ms"] = b.renderMs;
    j["slowdown"] = b.slowdown;
    if (!b.bounds.empty()) {
      j["bounds"] = b.bounds;
      j["imbalance"] = b.imbalance;
      j["balance_ms"] = b.balanceMs;
      j["fill_weight"] = b.fillWeight;
    }
    if (!b.autoChoice.empty()) {
      j["auto_choice"] = b.autoChoice;
      nlohmann::ordered_json predicted = nlohmann::ordered_json::object();
      for (const auto& [candidate, ms] : b.autoPredictedMs) {
        predicted[candidate] = ms;
      }
      j["auto_predicted_ms"] = std::move(predicted);
    }
    if (!b.setTiles.empty()) {
      nlohmann::ordered_json tiles = nlohmann::ordered_json::array();
      for (const loadbalance::Tile& t : b.setTiles) {
        tiles.push_back({t.key, t.begin, t.end, t.triangles, t.bytes, t.pixels});
      }
      j["set_tiles"] = std::move(tiles);
    }
  }
  j["frame_ms"] = stats.frame.frameMs;
  j["virtual_frame_ms"] = c.virtualFrameMs;
  if (!c.tracedMs.empty()) {
    nlohmann::ordered_json traced = nlohmann::ordered_json::object();
    for (const auto& [stage, ms] : c.tracedMs) {
      traced[stage] = ms;
    }
    j["traced_ms"] = traced;
  }
  j["bytes_sent"] = c.bytesSent;
  j["bytes_received"] = c.bytesReceived;
  stats.frame.writeCounts(j);
  for (const auto& [key, value] : extra) {
    j[key] = value;
  }
  return j.dump();
}

} // namespace parallel
