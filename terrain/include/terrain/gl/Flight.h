#pragma once
// flyPath: the single-rank frame loop shared by the tools. It flies a camera
// path over a store, writes every `every`th frame as PNG and one JSON line of
// statistics per frame (stats.jsonl, written under a temporary name and
// renamed when the flight is complete: FlightOutput), then holds the last
// view until every fetched tile has arrived or cannot arrive. The
// distributed loop is app::flyParallel, over the same renderer stages and
// the same FlightOutput.

#include <terrain/CameraPath.h>
#include <terrain/Process.h>
#include <terrain/Result.h>
#include <terrain/TileCache.h>
#include <terrain/gl/TerrainRenderer.h>

#include <fstream>
#include <functional>
#include <string>
#include <vector>

namespace terrain::gl {

// How flyPath flies: frames along the path, viewport, what it writes and waits for.
struct FlightOptions {
  int frames = 60;  // along the path, >= 1
  int width = 1280; // viewport, pixels
  int height = 1024;
  int every = 1;         // write every Nth frame as PNG; 0: none
  bool complete = false; // wait for every wanted tile before each frame (frame time: the final, resident frame)
  std::string outDir;    // frames and stats.jsonl
  bool progress = true;  // a line on stderr every tenth of the path
};

// What a flight did: each frame's time, the settling at its end, its statistics file.
struct FlightResult {
  std::vector<double> frameMs;
  int settleFrames = 0;        // frames the last view was held until every fetched tile arrived
  std::size_t unreachable = 0; // wanted tiles that cannot arrive (failed reads, or over the GPU budget)
  std::string statsPath;
};

Result<FlightResult> flyPath(TerrainRenderer& renderer, TileCache& cache, const CameraPath& path,
                             const RenderOptions& options, const FlightOptions& flight);

// A written frame's file name: "frame-0042.png" (four digits or more).
std::string frameFileName(int frame);

// What a flight writes into its folder, one rank's loop and N ranks' alike:
// frames as PNG, and stats.jsonl, a line at a time under a temporary name
// (removed on an error, an exception or a signal) renamed into place by
// close(), so an abandoned flight never leaves statistics that look whole.
// One per flight, on the thread that flies it.
class FlightOutput {
public:
  explicit FlightOutput(std::string outDir);
  FlightOutput(const FlightOutput&) = delete;
  FlightOutput& operator=(const FlightOutput&) = delete;
  // Empty when the statistics file was created; else why not.
  const std::string& error() const { return error_; }
  const std::string& statsPath() const { return statsPath_; }
  void line(const std::string& json) { stats_ << json << "\n"; }
  // Frame `frame` as outDir/frameFileName(frame).
  Result<void> frame(const Image& image, int frame) const;
  // The statistics checked, flushed and renamed into place.
  Result<void> close();

private:
  std::string outDir_, statsPath_, error_;
  PartialFile partial_;
  std::ofstream stats_;
};

// One flight's frame loop, for one rank's flight and N ranks' alike: the
// camera along `path` frame by frame (flight.frames, its size), `draw`
// making each frame; the frame written as PNG every flight.every-th frame
// (before its statistics lines), its lines appended to `out`, and with
// flight.progress a line "  frame F/N: DETAIL" on stderr every tenth of the
// path. The first error, of `draw` or of a write, ends the loop.
struct DrawnFrame {
  const Image* image = nullptr;   // the frame (needed when written), owned by the caller
  std::vector<std::string> lines; // statistics, one JSON object each
  std::string progress;           // DETAIL of the progress line
};
using DrawFrame = std::function<Result<DrawnFrame>(int frame, const Camera& camera, bool write)>;
Result<void> flyFrames(const CameraPath& path, const FlightOptions& flight, FlightOutput& out, const DrawFrame& draw);

// Removes the frames an earlier flight left in `dir` (frame-NNNN.png, four or
// more digits, and nothing else), so a folder rendered into twice never
// mixes two runs' frames beside one run's statistics. Returns how many, or
// an error naming one it could not remove.
Result<int> removeOldFrames(const std::string& dir);

// The frames a flight wrote (frame-NNNN.png in `dir`, every `every`th of
// `frames`) against those of `referenceDir`: the largest share of differing
// pixels in a frame and the lowest PSNR. A reference frame missing or of
// another size is an error naming it.
struct FrameComparison {
  int frames = 0; // compared
  double maxDifferingShare = 0;
  double minPsnr = 99;
};
Result<FrameComparison> compareFrames(const std::string& dir, const std::string& referenceDir, int frames, int every);

} // namespace terrain::gl
