#include <app/FrameLoop.h>

#include <parallel/Codec.h>

#include <terrain/Process.h>
#include <terrain/gl/Flight.h>
#include <terrain/gl/ImageFile.h>

#include <algorithm>
#include <array>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <unistd.h>

namespace app {

using namespace parallel;

namespace {

using terrain::median;

} // namespace

RunOptions runOptions(const RunConfig& config) {
  RunOptions o;
  o.cache.budgetBytes = config.ramBudget;
  o.cache.storage = terrain::StorageModel::named(config.storage);
  o.render.gpuBudgetBytes = config.gpuBudget;
  o.render.uploadBytesPerFrame = config.uploadBudget;
  o.render.selection.pixelThreshold = config.threshold;
  o.render.selection.triangleBudget = config.triangleBudget;
  o.render.adaptiveMeshes = config.meshes == "adaptive";
  return o;
}

terrain::Result<parallel::FrameOptions> frameOptions(const RunConfig& config) {
  parallel::FrameOptions o;
  o.mode = config.mode;
  o.groups = config.mode == Mode::Hybrid ? config.groups : 1; // 0: parallelRenderer's effectiveGroups
  o.width = config.width;
  o.height = config.height;
  if (config.compositor != "auto") {
    auto id = parseCompositor(config.compositor);
    if (!id) {
      return terrain::fail("compositor: " + id.error());
    }
    o.compositor = *id;
  }
  if (config.codec == "auto") {
    o.codec.reset();
  } else {
    auto id = codecByName(config.codec);
    if (!id) {
      return terrain::fail("codec: " + id.error());
    }
    o.codec = *id;
  }
  o.lossy = config.lossy;
  o.roi = config.roi;
  o.rankColours = config.rankColours;
  auto balancer = loadbalance::parseBalancer(config.balancer);
  auto fill = loadbalance::parseFill(config.fill);
  auto benchmark = parseBenchmark(config.benchmark);
  if (!balancer || !fill || !benchmark) {
    return terrain::fail(!balancer ? "balancer: " + balancer.error()
                         : !fill   ? "fill: " + fill.error()
                                   : "benchmark: " + benchmark.error());
  }
  o.balancer = *balancer;
  o.fill = *fill;
  o.benchmark = *benchmark;
  o.fillWeight = config.fillWeight;
  o.measuredCosts = config.measuredCosts;
  o.tileParts = config.tileParts;
  o.recordSet = config.recordSet;
  o.slowdown = config.slowdown;
  o.complete = config.complete;
  o.waitForTiles = config.waitForTiles;
  o.ramBudget = config.ramBudget;
  o.storage = terrain::StorageModel::named(config.storage);
  o.link.bandwidth = config.linkBandwidth;
  o.link.latency = config.linkLatency;
  return o;
}

terrain::Result<std::unique_ptr<ParallelRenderer>> parallelRenderer(Communicator& comm,
                                                                    terrain::gl::TerrainRenderer& renderer,
                                                                    terrain::TileCache& cache, const RunConfig& config,
                                                                    const terrain::gl::RenderOptions& options) {
  auto o = frameOptions(config);
  if (!o) {
    return terrain::fail(o.error());
  }
  o->groups = effectiveGroups(config, comm.size());
  return ParallelRenderer::create(comm, renderer, cache, *o, options);
}

terrain::Result<void> followFrames(ParallelRenderer& renderer) {
  for (bool stop = false; !stop;) {
    if (auto frame = renderer.renderFrame(FrameHeader{}, stop); !frame) {
      return terrain::fail(frame.error());
    }
  }
  return {};
}

namespace {

// What a parallel flight's summary reports, frame by frame (rank 0).
struct FlightTally {
  static constexpr std::size_t kStages = 12;
  // A rank's stages as the summary prints them, in order: name and time.
  static std::array<std::pair<const char*, double>, kStages> stagesOf(const RankStats& r) {
    const terrain::FrameStats& s = r.frame;
    const CompositeStats& c = r.composite;
    return {{{"select_ms", s.selectMs},
             {"upload_ms", s.uploadMs},
             {"clear_ms", s.clearMs},
             {"draw_ms", s.drawMs},
             {"roi_ms", c.roiMs},
             {"readback_ms", s.readbackMs},
             {"compress_ms", c.compressMs},
             {"transmit_ms", c.transmitMs},
             {"wait_ms", c.waitMs},
             {"decompress_ms", c.decompressMs},
             {"composite_ms", c.compositeMs},
             {"assemble_ms", c.assembleMs}}};
  }
  std::vector<double> wall, virt, sent, triangles, substitutions, ratios, roiShares;
  // Per stage, in stagesOf's order: its name and the slowest rank's time of each frame.
  std::vector<std::pair<const char*, std::vector<double>>> stageMax;
  std::map<std::string, int> codecsUsed;

  FlightTally() {
    for (const auto& [name, ms] : stagesOf(RankStats{})) {
      stageMax.emplace_back(name, std::vector<double>{});
    }
  }

  // One frame of every rank; `windowPixels`: the pixels the ranks' windows hold together.
  void add(const ParallelFrame& frame, double windowPixels) {
    double bytes = 0, tris = 0, subs = 0, raw = 0, coded = 0, readPixels = 0;
    std::array<double, kStages> worst{};
    for (std::size_t k = 0; k < frame.ranks.size(); ++k) {
      const CompositeStats& c = frame.ranks[k].composite;
      const terrain::FrameStats& s = frame.ranks[k].frame;
      const auto stages = stagesOf(frame.ranks[k]);
      for (std::size_t i = 0; i < kStages; ++i) {
        worst[i] = std::max(worst[i], stages[i].second);
      }
      bytes += double(c.bytesSent);
      if (c.codecRatio > 0) {
        raw += c.codecRatio * double(c.bytesSent);
        coded += double(c.bytesSent);
      }
      readPixels += double(c.roiPixels);
      if (k == 0) {
        codecsUsed[c.codec.empty() ? std::string("none") : c.codec] += 1;
      }
      tris += double(s.triangles);
      subs += double(s.substitutions);
    }
    for (std::size_t i = 0; i < kStages; ++i) {
      stageMax[i].second.push_back(worst[i]);
    }
    sent.push_back(bytes);
    ratios.push_back(coded > 0 ? raw / coded : 1.0);
    roiShares.push_back(readPixels / windowPixels);
    triangles.push_back(tris);
    substitutions.push_back(subs);
    wall.push_back(frame.ranks.front().frame.frameMs);
    virt.push_back(frame.virtualFrameMs);
  }
};

// The summary's markdown: the table row, the codec and ROI line, the stages
// and, under auto, what the compositor and codec choices measured.
std::string summaryTable(const FlightTally& t, const FlightSummary& summary, const ParallelRenderer& renderer,
                         const RunConfig& config, int ranks, const std::string& compareTo,
                         const std::string& statsPath) {
  char row[1024];
  std::string out =
      "| mode | ranks | compositor | median frame, wall (ms) | fps, wall | median frame, virtual (ms) | fps, virtual "
      "| MB sent per frame | triangles | substitutions |\n|---|---|---|---|---|---|---|---|---|---|\n";
  std::snprintf(row, sizeof row, "| %s | %d | %s | %.1f | %.2f | %.1f | %.2f | %.2f | %.0f | %.0f |\n",
                std::string(modeName(config.mode)).c_str(), ranks, std::string(renderer.compositorName()).c_str(),
                summary.medianWallMs, summary.medianWallMs > 0 ? 1000.0 / summary.medianWallMs : 0.0,
                summary.medianVirtualMs, summary.medianVirtualMs > 0 ? 1000.0 / summary.medianVirtualMs : 0.0,
                median(t.sent) / 1e6, median(t.triangles), median(t.substitutions));
  out += row;
  std::snprintf(row, sizeof row,
                "codec %s, ratio %.2f (median; bytes uncoded / sent); roi %s, read back %.1f %% of "
                "the windows (median)",
                config.codec.c_str(), median(t.ratios), config.roi ? "on" : "off", 100.0 * median(t.roiShares));
  out += row;
  if (config.codec == "auto") {
    out += "; frames per codec:";
    for (const auto& [name, count] : t.codecsUsed) {
      std::snprintf(row, sizeof row, " %s %d", name.c_str(), count);
      out += row;
    }
  }
  out += "\n";
  out += "median per stage, slowest rank (ms):";
  for (const auto& [s, values] : t.stageMax) {
    std::snprintf(row, sizeof row, " %.*s %.2f", int(std::strlen(s) - 3), s, median(values));
    out += row;
  }
  out += "\n";
  if (renderer.compositorName() == "auto") {
    out += "auto: compositing time per algorithm, measured (ms, running mean):";
    for (const auto& [name, ms] : renderer.compositingEstimates()) {
      std::snprintf(row, sizeof row, " %s %.1f", name.c_str(), ms);
      out += row;
    }
    out += "\n";
  }
  if (const CodecChooser* chooser = renderer.codecChooser()) {
    out += "auto codec, per codec: probed ratio, as sent over probed (ratio, code ms, decode ms), and the last "
           "frame's modelled ms re-coded with it:";
    const auto names = codecNames();
    for (std::size_t c = 0; c < names.size(); ++c) {
      const CodecChooser::Figures& p = chooser->probed(CodecId(c));
      if (p.samples == 0) {
        continue;
      }
      const CodecChooser::Figures& k = chooser->asSentOverProbed(CodecId(c));
      std::snprintf(row, sizeof row, " %s %.2f", std::string(names[c]).c_str(), p.ratio);
      out += row;
      if (k.samples > 0) {
        std::snprintf(row, sizeof row, " (%.2f %.2f %.2f)", k.ratio, k.encodeMsPerMB, k.decodeMsPerMB);
        out += row;
      }
      std::snprintf(row, sizeof row, " %.1f,", chooser->predictedMs(CodecId(c)));
      out += row;
    }
    out += "\n";
  }
  if (!compareTo.empty()) {
    std::snprintf(row, sizeof row, "against %s: at most %.4f %% of pixels differ in a frame, lowest PSNR %.1f dB\n",
                  compareTo.c_str(), 100.0 * summary.maxDifferingShare, summary.minPsnr);
    out += row;
  }
  std::snprintf(row, sizeof row, "statistics in %s\n", statsPath.c_str());
  out += row;
  return out;
}

} // namespace

terrain::Result<FlightSummary> flyParallel(Communicator& comm, ParallelRenderer& renderer,
                                           const terrain::CameraPath& path, const RunConfig& config,
                                           const std::string& outDir, const std::string& compareTo) {
  FlightSummary summary;
  bool stop = false;
  if (comm.rank() != 0) {
    if (auto followed = followFrames(renderer); !followed) {
      return terrain::fail(followed.error());
    }
    return summary;
  }
  std::error_code ec;
  std::filesystem::create_directories(outDir, ec);
  if (ec) {
    renderer.stop();
    return terrain::fail(outDir + ": cannot create (" + ec.message() + ")");
  }
  terrain::gl::FlightOutput out(outDir);
  if (!out.error().empty()) {
    renderer.stop();
    return terrain::fail(out.error());
  }
  FlightTally tally;
  const double windowPixels = double(config.width) * double(config.height) *
                              parallel::windowsPerFrame(config.mode, comm.size(), effectiveGroups(config, comm.size()));
  terrain::gl::FlightOptions flight;
  flight.frames = config.frames;
  flight.width = config.width;
  flight.height = config.height;
  flight.every = config.benchmark == "transmit-only" ? 0 : config.every; // transmit-only composes no frame
  ParallelFrame frame;
  bool drawFailed = false;
  auto flown = terrain::gl::flyFrames(
      path, flight, out,
      [&](int f, const terrain::Camera& camera, bool write) -> terrain::Result<terrain::gl::DrawnFrame> {
        auto drawn = renderer.renderFrame(renderer.header(f, camera), stop);
        if (!drawn) {
          drawFailed = true;
          return terrain::fail(drawn.error());
        }
        frame = std::move(*drawn);
        // A written frame compared with the reference, so that rank 0's
        // statistics line carries the difference.
        std::vector<std::pair<std::string, double>> extra;
        if (write && !compareTo.empty()) {
          auto reference = terrain::gl::readPng(compareTo + "/" + terrain::gl::frameFileName(f));
          if (!reference) {
            return terrain::fail(reference.error());
          }
          const terrain::ImageError e = terrain::imageError(frame.image, *reference);
          summary.maxDifferingShare = std::max(summary.maxDifferingShare, e.differingShare());
          summary.minPsnr = std::min(summary.minPsnr, e.psnr);
          extra = {{"differing_share", e.differingShare()}, {"psnr", e.psnr}};
        }
        terrain::gl::DrawnFrame drawnFrame{&frame.image, {}, {}};
        for (std::size_t k = 0; k < frame.ranks.size(); ++k) {
          drawnFrame.lines.push_back(
              statsLine(frame.ranks[k], k == 0 ? extra : std::vector<std::pair<std::string, double>>{}));
        }
        tally.add(frame, windowPixels);
        char progress[128];
        std::snprintf(progress, sizeof progress, "%.1f ms wall, %.1f ms virtual, %.0f triangles", tally.wall.back(),
                      tally.virt.back(), tally.triangles.back());
        drawnFrame.progress = progress;
        return drawnFrame;
      });
  if (!flown) {
    if (!drawFailed) {
      renderer.stop(); // the other ranks' followFrames return
    }
    return terrain::fail(flown.error());
  }
  renderer.stop();
  if (auto closed = out.close(); !closed) {
    return terrain::fail(closed.error());
  }
  summary.medianWallMs = median(tally.wall);
  summary.medianVirtualMs = median(tally.virt);
  summary.table = summaryTable(tally, summary, renderer, config, comm.size(), compareTo, out.statsPath());
  return summary;
}

} // namespace app
