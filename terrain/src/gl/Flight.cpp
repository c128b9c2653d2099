#include <terrain/Process.h>
#include <terrain/gl/Flight.h>
#include <terrain/gl/ImageFile.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <unistd.h>

namespace terrain::gl {

std::string frameFileName(int frame) {
  char name[32];
  std::snprintf(name, sizeof name, "frame-%04d.png", frame);
  return name;
}

FlightOutput::FlightOutput(std::string outDir)
    : outDir_(std::move(outDir)), statsPath_(outDir_ + "/stats.jsonl"),
      partial_(statsPath_ + ".partial-" + std::to_string(::getpid())), stats_(partial_.path()) {
  if (!stats_) {
    error_ = statsPath_ + ": cannot create";
  }
}

Result<void> FlightOutput::frame(const Image& image, int frame) const {
  return writePng(image, outDir_ + "/" + frameFileName(frame));
}

Result<void> FlightOutput::close() {
  stats_.close();
  if (!stats_) {
    return fail(statsPath_ + ": write failed");
  }
  std::error_code ec;
  std::filesystem::rename(partial_.path(), statsPath_, ec);
  if (ec) {
    return fail(statsPath_ + ": cannot rename into place (" + ec.message() + ")");
  }
  partial_.keep();
  return {};
}

Result<void> flyFrames(const CameraPath& path, const FlightOptions& flight, FlightOutput& out, const DrawFrame& draw) {
  for (int f = 0; f < flight.frames; ++f) {
    const double t = flight.frames > 1 ? double(f) / (flight.frames - 1) : 0.0;
    const bool write = flight.every > 0 && f % flight.every == 0;
    auto drawn = draw(f, path.at(t, flight.width, flight.height), write);
    if (!drawn) {
      return fail(drawn.error());
    }
    if (write) {
      if (auto r = out.frame(*drawn->image, f); !r) {
        return fail(r.error());
      }
    }
    for (const std::string& line : drawn->lines) {
      out.line(line);
    }
    if (flight.progress && f % std::max(1, flight.frames / 10) == 0) {
      std::fprintf(stderr, "  frame %d/%d: %s\n", f + 1, flight.frames, drawn->progress.c_str());
    }
  }
  return {};
}

Result<FlightResult> flyPath(TerrainRenderer& renderer, TileCache& cache, const CameraPath& path,
                             const RenderOptions& options, const FlightOptions& flight) {
  if (flight.frames < 1) {
    return fail("a flight needs at least 1 frame");
  }
  FlightResult result;
  FlightOutput out(flight.outDir);
  result.statsPath = out.statsPath();
  if (!out.error().empty()) {
    return fail(out.error());
  }
  Image image;
  auto flown = flyFrames(path, flight, out, [&](int f, const Camera& camera, bool write) -> Result<DrawnFrame> {
    const auto start = std::chrono::steady_clock::now();
    FrameStats s = flight.complete ? renderer.renderComplete(camera, options, write ? &image : nullptr)
                                   : renderer.render(camera, options, write ? &image : nullptr);
    // Complete: the frame is the last render, every tile resident (the wait
    // for the tiles is fetch_wait_ms in the statistics, not frame time).
    result.frameMs.push_back(
        flight.complete ? s.selectMs + s.uploadMs + s.clearMs + s.drawMs + s.readbackMs
                        : std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count());
    if (const std::string fatal = cache.fatalError(); !fatal.empty()) {
      return fail(fatal); // `out` removes the partial statistics
    }
    // --complete promises every wanted tile: a frame without them is no reference.
    if (flight.complete && !renderer.incomplete().empty()) {
      return fail("frame " + std::to_string(f) + " (--complete): " + renderer.incomplete());
    }
    s.frame = f;
    s.frameMs = result.frameMs.back();
    char progress[128];
    std::snprintf(progress, sizeof progress, "%.1f ms, %lld triangles, %zu pending", result.frameMs.back(),
                  static_cast<long long>(s.triangles), s.fetchPending);
    return DrawnFrame{&image, {s.json()}, progress};
  });
  if (!flown) {
    return fail(flown.error());
  }
  // Every fetched tile arrives: hold the last view until nothing is pending,
  // or until what is pending cannot arrive (no progress over a frame).
  if (!flight.complete) {
    const Camera last = path.at(1.0, flight.width, flight.height);
    std::size_t pending = 0;
    const Settled settled = settle(cache, std::numeric_limits<int>::max(), [&] {
      const FrameStats s = renderer.render(last, options, nullptr);
      pending = s.fetchPending;
      return SettleStep{s.fetchPending == 0, s.uploads > 0}; // as before: a rebuild alone is no progress here
    });
    result.settleFrames = settled.rounds;
    result.unreachable = settled.stalled ? pending : 0;
  }
  if (auto closed = out.close(); !closed) {
    return fail(closed.error());
  }
  return result;
}

Result<int> removeOldFrames(const std::string& dir) {
  int removed = 0;
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator(dir, ec)) {
    const std::string name = entry.path().filename().string();
    // frameFileName's pattern: frame-, four digits or more, .png.
    const bool frame = name.size() >= 14 && name.rfind("frame-", 0) == 0 &&
                       name.compare(name.size() - 4, 4, ".png") == 0 &&
                       std::all_of(name.begin() + 6, name.end() - 4, [](char c) { return c >= '0' && c <= '9'; });
    if (!frame || !entry.is_regular_file(ec)) {
      continue;
    }
    if (!std::filesystem::remove(entry.path(), ec) || ec) {
      return fail(entry.path().string() + ": cannot remove the earlier run's frame (" + ec.message() + ")");
    }
    ++removed;
  }
  return removed;
}

Result<FrameComparison> compareFrames(const std::string& dir, const std::string& referenceDir, int frames, int every) {
  FrameComparison c;
  for (int f = 0; every > 0 && f < frames; f += every) {
    const std::string name = "/" + frameFileName(f);
    auto written = readPng(dir + name);
    if (!written) {
      return fail(written.error());
    }
    auto reference = readPng(referenceDir + name);
    if (!reference) {
      return fail(reference.error());
    }
    if (reference->width != written->width || reference->height != written->height) {
      return fail(referenceDir + name + ": " + std::to_string(reference->width) + "x" +
                  std::to_string(reference->height) + ", expected " + std::to_string(written->width) + "x" +
                  std::to_string(written->height) + " as rendered");
    }
    const ImageError e = imageError(*written, *reference);
    c.maxDifferingShare = std::max(c.maxDifferingShare, e.differingShare());
    c.minPsnr = std::min(c.minPsnr, e.psnr);
    ++c.frames;
  }
  return c;
}

} // namespace terrain::gl
