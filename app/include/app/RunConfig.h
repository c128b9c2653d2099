#pragma once
// RunConfig: what one run of the renderer does, as one plain struct, filled
// in three layers, each overriding the one before:
//
//   defaults below  <  a TOML file (loadRunConfig, parseRunConfig)  <  flags (setRunConfigField)
//
// then checked as a whole against the launch (checkRunConfig). A tool parses
// its flags into (key, text) pairs, loads the file into a RunConfig, applies
// the pairs in order with setRunConfigField, and calls checkRunConfig once.
// Every key, its type, default and range: doc/configs.md.
//
// All functions are pure (loadRunConfig reads one file), may be called from
// any thread, and never throw: errors are values whose message names the
// file, the line and column, the key and what was expected.

#include <parallel/Mode.h>

#include <terrain/Result.h>

#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace app {

using parallel::Mode;
using parallel::modeName;
using parallel::parseMode;

// loadbalance::BalancerOptions::fillWeight (a test checks that they agree): -1 is "auto".
inline constexpr double kDefaultFillWeight = -1;

struct RunConfig {
  int ranks = 0;            // ranks the configuration is written for; 0: any
  Mode mode = Mode::Single; // "single", "sort-first" (screen strips), "sort-last" (data ranges), "hybrid"
  int groups = 0;           // hybrid: groups of ranks (one strip each); 0: effectiveGroups' choice
  std::string compositor =
      "auto"; // sort-last: "serial", "direct-send", "binary-swap", "radix-k", "auto" (by rank count)
  std::string benchmark = "none";  // "none", "no-render" (no drawing), "transmit-only" (only frame-sized sends)
  bool roi = false;                // region of interest: read back, send and composite only the drawn parts
  std::string codec = "none";      // image codec of the pixels sent (Codec.h), or "auto" (per frame, by measurement)
  bool lossy = false;              // codec = "auto" may pick the lossy codecs (yuv420, yuv420-rle)
  std::string balancer = "static"; // how splits follow the load: "static", "time-based", "lod-aware", "cache-aware"
  // lod-aware, cache-aware: triangles one pixel of a tile's footprint
  // costs to fill (loadbalance::BalancerOptions::fillWeight); -1: "auto",
  // fitted on the run from the ranks' reports.
  double fillWeight = kDefaultFillWeight;
  // lod-aware, cache-aware: what a tile's fill is measured by. "footprint":
  // the pixels its bounding box covers on screen (terrain::Frustum::footprint);
  // "fragments": those pixels times the share of them its last drawing
  // filled (an occlusion query per tile on the rank that drew it, reported
  // to rank 0).
  std::string fill = "footprint";
  // lod-aware, cache-aware: each tile's modelled cost corrected by the
  // ranks' measured draw times (loadbalance::BalancerOptions::measuredCosts).
  bool measuredCosts = true;
  // Sort-last: units per tile on the ranges' axis (loadbalance::frameOf's
  // `parts`): a range may end inside a tile, its rank then drawing that
  // part of the tile's triangles; 1: whole tiles.
  int tileParts = 16;
  // Emulated unequal ranks: factor per rank (missing ranks: 1); rank k's
  // upload .. read-back (the GL's stages) count factor times in the virtual
  // cluster's timing.
  // In the file and on the command line "RANK:FACTOR,...", e.g. "1:2".
  std::vector<double> slowdown;
  std::string gl = "auto"; // OpenGL context: "osmesa" (CPU), "egl" (headless GPU, else Mesa surfaceless), "auto"
  int gpu = -1; // egl: GPU index per rank, modulo the devices seen; -1 ("local-rank"): the rank's index on its node

  // [render]
  std::string path = "turn";       // camera path: "turn", "zoom", "flyover" or a keyframe file (doc/camera-paths.md)
  int frames = 60;                 // frames along the path
  int width = 1280;                // viewport width, pixels ([render] size = "WIDTHxHEIGHT")
  int height = 1024;               // viewport height, pixels
  double threshold = 1.0;          // screen-space error threshold, pixels; 0: full resolution
  std::int64_t triangleBudget = 0; // most triangles per frame; 0: no limit
  std::uint64_t ramBudget = 512ull << 20;   // RAM pool of decoded tiles, bytes
  std::uint64_t gpuBudget = 1ull << 30;     // GPU mesh cache, bytes
  std::uint64_t uploadBudget = 16ull << 20; // most mesh bytes uploaded per frame (at least one tile), bytes
  std::uint64_t primeBudget = 8ull << 20;   // coarsest whole levels loaded before frame 1, kept on the GPU; 0: none
  std::string meshes = "adaptive";          // tile meshes: "adaptive" (simplified within the threshold) or "full"
  std::string storage = "none";             // storage model: "none", "hdd" (140 MB/s, 8 ms), "network" (110 MB/s, 2 ms)
  bool complete = false;                    // wait for every wanted tile before each frame (reference renders)
  bool waitForTiles = false; // each rank's frame waits for its share's tiles, and the wait counts in its time
  bool rankColours = false;  // tiles tinted by the rank that draws them
  bool recordSet = false;    // rank 0's statistics line holds the frame's rendering set (a scaling trace)
  int every = 1;             // write every Nth frame as PNG; 0: none

  // [link]: the virtual-cluster model of the network between ranks
  double linkBandwidth = 115e6; // bytes/s (1 Gbit as the thesis measured it: 115 MB/s)
  double linkLatency = 50e-6;   // seconds per message ([link] latency_us is in microseconds)

  bool operator==(const RunConfig&) const = default;
};

// Larger files and texts are refused unread: a run configuration is a few lines.
inline constexpr std::size_t kMaxRunConfigBytes = std::size_t{1} << 20;

// `tomlText` parsed over `base`: keys the text sets replace base's fields,
// the others keep base's values. `sourceName` names the text in messages.
// Every problem is reported (one line each, in file order): malformed TOML,
// unknown keys and tables (with the valid ones), wrong types, values out of
// range, unknown names (with the valid ones).
terrain::Result<RunConfig> parseRunConfig(std::string_view tomlText, const std::string& sourceName,
                                          RunConfig base = {});
// The file at `path` parsed over `base`; refuses a missing, unreadable or
// non-regular file, a directory, and a file over kMaxRunConfigBytes.
terrain::Result<RunConfig> loadRunConfig(const std::string& path, RunConfig base = {});

// Sets the field of `key` (a TOML key: "frames" is "render.frames") from a
// flag's text with the same checks as the file: "512M", "1280x1024",
// "115MB/s", "true". On error `config` is unchanged.
terrain::Result<void> setRunConfigField(RunConfig& config, std::string_view key, std::string_view text);

// Every field in range, and the whole fits a launch on `launchedRanks` ranks:
// `ranks` (when not 0) equals it; single runs on 1 rank (sort-first and
// sort-last on any count, 1 included); a compositor other than "auto" needs
// sort-last; a benchmark other than "none" needs sort-first or sort-last.
// Messages name keys, not the file: a tool adds the file it loaded.
terrain::Result<void> checkRunConfig(const RunConfig& config, int launchedRanks);
// The groups a hybrid run on `launchedRanks` ranks has: `groups`, or when 0
// the divisor of the rank count nearest its square root (4: 2, 6: 2, 9: 3,
// a prime: 1); 1 for the other modes.
int effectiveGroups(const RunConfig& config, int launchedRanks);

// `config` as a TOML file that parses back to an equal RunConfig (to record
// what a run used beside its statistics).
std::string formatRunConfig(const RunConfig& config);

// One key of the file, for tools that offer a flag per key and for help text.
struct RunConfigKey {
  std::string_view key;   // TOML key: "ranks", "render.ram_budget"
  std::string_view flag;  // suggested long flag without "--": "ram-budget"
  std::string_view value; // what a value looks like: "N", "SIZE", "WxH", "RATE", "true|false"
  std::string_view help;  // one line
  bool bare = false;      // its flag takes no value: given, it sets true (--roi, --complete)
};
// Every key, in file order.
std::span<const RunConfigKey> runConfigKeys();
// The value of `key` in `config` as a flag would give it ("512M",
// "1280x1024", "sort-last", "true"); empty for an unknown key.
std::string runConfigValue(const RunConfig& config, std::string_view key);

} // namespace app
