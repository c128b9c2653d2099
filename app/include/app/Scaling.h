#pragma once
// The scaling model's files and its tool (parterra-predict): a run folder
// (run.json and stats.jsonl, as parterra-render writes them) read as a
// one-rank trace, or as the measurement a prediction is checked against;
// predictions over rank counts and configurations as a table.

#include <app/RunConfig.h>

#include <parallel/ScalingModel.h>

#include <terrain/Result.h>

#include <functional>
#include <optional>
#include <string>
#include <vector>

namespace app {

// A parterra-render output folder.
struct RunRecord {
  std::string dir;
  RunConfig config;                        // run.json's configuration
  int ranks = 0;                           // run.json's rank count
  std::vector<double> virtualMs;           // rank 0's virtual frame time, per frame (index: frame)
  std::vector<double> wallMs;              // rank 0's wall-clock frame time, per frame
  std::vector<parallel::TraceFrame> trace; // with --record-set: rank 0's sets and stage times, per frame
};
// Reads DIR/run.json and DIR/stats.jsonl; an error names the file and line.
terrain::Result<RunRecord> loadRun(const std::string& dir);

// The scenario of a recorded run (its mode, groups, compositor, balancer,
// tile parts and link), for checking the model against it.
terrain::Result<parallel::Scenario> scenarioOf(const RunRecord& run);

// The median over `frames` (frame 0 left out when there are more than two:
// it carries the shaders' compilation) of `f(frame)`.
double medianOver(const std::vector<parallel::TraceFrame>& frames,
                  const std::function<double(const parallel::TraceFrame&)>& f);

// What parterra-predict predicts: every mode x compositor (hybrid: x group
// size) at every rank count.
struct PredictOptions {
  std::vector<int> ranks{1, 2, 3, 4, 5, 6, 8, 10, 16, 32, 64, 128, 256};
  std::vector<parallel::Mode> modes{parallel::Mode::SortFirst, parallel::Mode::SortLast, parallel::Mode::Hybrid};
  std::vector<std::optional<parallel::CompositorId>> compositors; // empty: every one and auto
  std::vector<int> groupSizes{2, 4, 8, 16};                       // hybrid: ranks per group (where they divide N)
  parallel::LinkModel link;
  loadbalance::BalancerId balancer = loadbalance::BalancerId::staticSplit;
  int tileParts = 16;
};

// One configuration at one rank count, over the trace's frames (medians).
struct PredictedCell {
  parallel::Scenario scenario;
  std::string row;        // the configuration without its rank count: "sort-last direct-send", "hybrid 2/group auto"
  double frameMs = 0;     // the frame with compositing
  double drawMs = 0;      // drawing only: the slowest rank
  double bytesSent = 0;   // every rank's, per frame
  std::string compositor; // what composited (auto: its choice at this rank count)
};
terrain::Result<std::vector<PredictedCell>> predictAll(const std::vector<parallel::TraceFrame>& trace,
                                                       const PredictOptions& options);
// Markdown: a row per configuration, a column per rank count, fps with
// compositing (drawing-only rows per mode; the best configuration per count last).
std::string predictionTable(const std::vector<PredictedCell>& cells, const std::vector<int>& ranks);
// One line per cell: row,mode,ranks,groups,compositor,frame_ms,draw_ms,fps,bytes_sent (with a header line).
std::string predictionCsv(const std::vector<PredictedCell>& cells);

// What a run's frame time is measured as: the virtual frame time (its
// ranks' CPU times replayed on the link model: a run on one machine), or
// the wall clock's (a run on a real or emulated network,
// scenarios/cluster-1gbit.sh).
enum class Measured { virtualTime, wall };
// The model against real runs: each run's median measured frame time
// beside the prediction from `trace` for the same frames and configuration,
// with the error; refused when a run flew other frames (path, frames, size,
// threshold) than the trace.
terrain::Result<std::string> validationTable(const RunRecord& trace, const std::vector<RunRecord>& runs,
                                             double* worstError = nullptr, Measured measured = Measured::virtualTime);

} // namespace app
