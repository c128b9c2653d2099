// Region of interest and image codecs under mpirun on a real DEM (N49, the
// Turn path): for every compositor and every lossless codec (and auto among
// them), with ROI on and off, rank 0's frames equal the plain run's (ROI off,
// no codec) bit for bit, in sort-first and sort-last. The lossy codecs stay
// within a stated PSNR and keep the sky exact; ROI really reads back less in
// sort-last.
// One mpirun runs every combination with one store, context and cache per
// rank. Exits 0 when every check passed on every rank.

#include <app/FrameLoop.h>
#include <datatools/Tiler.h>
#include <parallel/Codec.h>
#include <parallel/MpiCommunicator.h>
#include <parallel/render/ParallelRenderer.h>
#include <terrain/CameraPath.h>
#include <terrain/TileCache.h>
#include <terrain/gl/OffscreenContext.h>
#include <terrain/gl/TerrainRenderer.h>

#include <unistd.h>

#include <algorithm>
#include <array>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <string>
#include <vector>

namespace {

constexpr int kWidth = 320, kHeight = 256, kFrames = 3;
constexpr double kLossyPsnr = 30.0; // dB, yuv420 against the exact frame (measured here: see doc/compositing.md)

int failures = 0;

void check(bool ok, int rank, const std::string& what) {
  if (!ok) {
    ++failures;
    std::fprintf(stderr, "rank %d: FAILED: %s\n", rank, what.c_str());
  }
}

struct Run {
  std::array<std::uint8_t, 4> background{};
  std::vector<terrain::Image> frames;                  // rank 0
  std::vector<std::vector<parallel::RankStats>> stats; // per frame: front() is this rank's
};

Run fly(parallel::Communicator& comm, terrain::gl::TerrainRenderer& renderer, terrain::TileCache& cache,
        const terrain::CameraPath& path, app::RunConfig config) {
  Run run;
  config.complete = true;
  config.width = kWidth;
  config.height = kHeight;
  terrain::gl::RenderOptions options;
  options.selection.pixelThreshold = 1.0;
  auto flight = app::parallelRenderer(comm, renderer, cache, config, options);
  if (!flight) {
    check(false, comm.rank(), flight.error());
    comm.abort(1);
  }
  run.background = (*flight)->background();
  for (int f = 0; f < kFrames; ++f) {
    const terrain::Camera camera = path.at(double(f) / (kFrames - 1), kWidth, kHeight);
    bool stop = false;
    auto frame = (*flight)->renderFrame((*flight)->header(f, camera), stop);
    if (!frame) {
      check(false, comm.rank(), frame.error());
      comm.abort(1);
    }
    run.frames.push_back(std::move(frame->image));
    run.stats.push_back(frame->ranks);
  }
  if (comm.rank() == 0) {
    (*flight)->stop();
  } else {
    bool stop = false;
    const auto last = (*flight)->renderFrame({}, stop);
    check(last.ok() && stop, comm.rank(), "the run's end");
  }
  return run;
}

std::string describe(const app::RunConfig& c) {
  return std::string(parallel::modeName(c.mode)) + " " + c.compositor + " codec " + c.codec +
         (c.roi ? " roi on" : " roi off");
}

// The real test data: $PARTERRA_DATA, else shared/data beside the source tree.
std::filesystem::path dataDir() {
  const char* env = std::getenv("PARTERRA_DATA");
  return env != nullptr && *env != 0 ? env : std::filesystem::path(PARTERRA_SOURCE_DIR) / ".." / "shared" / "data";
}

// Rank 0 tiles the DEM into a fresh folder; every rank gets its path.
std::string shareStore(parallel::Communicator& comm, const std::filesystem::path& west,
                       const std::filesystem::path& east) {
  const int me = comm.rank();
  std::vector<std::byte> where;
  if (me == 0) {
    const std::string dir =
        (std::filesystem::temp_directory_path() / ("parterra-roi-codec-" + std::to_string(::getpid()))).string();
    std::filesystem::remove_all(dir);
    auto built = datatools::buildStore({west.string(), east.string()}, dir, {}, {});
    check(built.ok(), me, built ? "" : built.error());
    for (const char ch : dir) {
      where.push_back(std::byte(ch));
    }
  }
  comm.broadcast(where, 0);
  std::string storePath;
  for (const std::byte b : where) {
    storePath.push_back(char(b));
  }
  return storePath;
}

// What every run flies with: this rank's communicator, renderer, cache and camera path.
struct Rig {
  parallel::Communicator& comm;
  terrain::gl::TerrainRenderer& renderer;
  terrain::TileCache& cache;
  const terrain::CameraPath& path;
  int me; // comm.rank()
};

// The registry's codecs, lossless and lossy, by name.
struct CodecNames {
  std::vector<std::string> lossless, lossy;
};

CodecNames codecNamesByKind() {
  CodecNames names;
  for (const auto name : parallel::codecNames()) {
    const auto& codec = parallel::codecFor(parallel::codecByName(name).value());
    (codec.lossless() ? names.lossless : names.lossy).emplace_back(name);
  }
  return names;
}

// A lossless run (c, `codec` or auto among `lossless`): every frame names
// its codec, rank 0's frames equal the plain run's, and with ROI in
// sort-last on several ranks each read back less than the frame.
void checkLosslessRun(const Rig& rig, const app::RunConfig& c, const Run& run, const Run& reference,
                      const std::vector<std::string>& lossless) {
  const int me = rig.me;
  const std::string& codec = c.codec;
  for (int f = 0; f < kFrames; ++f) {
    const auto& mine = run.stats[std::size_t(f)].front().composite;
    const bool named = codec == "auto" ? std::find(lossless.begin(), lossless.end(), mine.codec) != lossless.end()
                                       : mine.codec == codec;
    check(named, me, describe(c) + ": the frame names codec " + mine.codec);
    if (me == 0) {
      const auto e = terrain::imageError(run.frames[std::size_t(f)], reference.frames[std::size_t(f)]);
      check(e.differing == 0, me,
            describe(c) + ": frame " + std::to_string(f) + " differs in " + std::to_string(e.differing) +
                " pixels from the plain run");
    }
    if (c.roi && c.mode == parallel::Mode::SortLast && rig.comm.size() > 1) {
      // Each rank drew part of the set: detection ran and read back less than the frame.
      check(mine.roiRegions >= 0 && mine.roiPixels < std::int64_t(kWidth) * kHeight, me,
            describe(c) + ": frame " + std::to_string(f) + " read back " + std::to_string(mine.roiPixels) +
                " pixels in " + std::to_string(mine.roiRegions) + " regions");
    }
  }
}

// Every compositor of plain's mode with every lossless codec (and auto
// among them), ROI off and on, against the plain run.
void checkLossless(const Rig& rig, const app::RunConfig& plain, const Run& reference,
                   const std::vector<std::string>& lossless) {
  const std::vector<std::string> compositors = plain.mode == parallel::Mode::SortLast
                                                   ? std::vector<std::string>{"serial", "direct-send", "binary-swap"}
                                                   : std::vector<std::string>{"auto"};
  for (const std::string& compositor : compositors) {
    std::vector<std::string> codecs = lossless;
    codecs.emplace_back("auto"); // rank 0 picks a lossless codec per frame
    for (const std::string& codec : codecs) {
      for (const bool roi : {false, true}) {
        app::RunConfig c = plain;
        c.compositor = compositor;
        c.codec = codec;
        c.roi = roi;
        const Run run = fly(rig.comm, rig.renderer, rig.cache, rig.path, c);
        checkLosslessRun(rig, c, run, reference, lossless);
      }
    }
  }
}

// A lossy frame (run c's frame f, got, against the plain run's, want):
// within kLossyPsnr, and the sky (the background colour, where the plain
// frame shows it) exact.
void checkLossyFrame(int me, const app::RunConfig& c, int f, const terrain::Image& got, const terrain::Image& want,
                     const std::array<std::uint8_t, 4>& background) {
  const auto e = terrain::imageError(got, want);
  check(e.psnr >= kLossyPsnr, me,
        describe(c) + ": frame " + std::to_string(f) + " PSNR " + std::to_string(e.psnr) + " dB");
  const std::uint8_t* sky = background.data();
  std::size_t skyPixels = 0, skyWrong = 0;
  for (std::size_t i = 0; i < want.pixels(); ++i) {
    const std::uint8_t* w = want.rgba.data() + 4 * i;
    if (std::equal(w, w + 4, sky)) {
      ++skyPixels;
      skyWrong += std::equal(w, w + 4, got.rgba.data() + 4 * i) ? 0 : 1;
    }
  }
  check(skyPixels > 0 && skyWrong == 0, me,
        describe(c) + ": frame " + std::to_string(f) + ": " + std::to_string(skyWrong) + " of " +
            std::to_string(skyPixels) + " sky pixels changed");
}

// Every lossy codec with ROI on, in plain's mode and compositor: rank 0's
// frames against the plain run's.
void checkLossy(const Rig& rig, const app::RunConfig& plain, const Run& reference,
                const std::vector<std::string>& lossy) {
  for (const std::string& codec : lossy) {
    app::RunConfig c = plain;
    c.codec = codec;
    c.roi = true;
    const Run run = fly(rig.comm, rig.renderer, rig.cache, rig.path, c);
    for (int f = 0; rig.me == 0 && f < kFrames; ++f) {
      checkLossyFrame(rig.me, c, f, run.frames[std::size_t(f)], reference.frames[std::size_t(f)], run.background);
    }
  }
}

} // namespace

int main(int argc, char** argv) {
  try {
    parallel::MpiSession session(argc, argv);
    parallel::MpiCommunicator comm;
    const int me = comm.rank();
    const std::filesystem::path data = dataDir();
    const auto west = data / "srtm/N49W124.tif", east = data / "srtm/N49W123.tif";
    if (!std::filesystem::exists(west)) {
      const char* ci = std::getenv("CI");
      std::fprintf(stderr, "real test data missing: %s (set PARTERRA_DATA)\n", west.c_str());
      return ci != nullptr && std::string(ci) == "true" ? 1 : 77; // 77: skipped
    }
    const std::string storePath = shareStore(comm, west, east);
    auto store = terrain::TileStore::open(storePath);
    if (!comm.allOk(store.ok())) {
      std::fprintf(stderr, "rank %d: %s\n", me, store ? "another rank cannot open the store" : store.error().c_str());
      return 1;
    }
    terrain::TileCache cache(*store, {});
    auto context = terrain::gl::OffscreenContext::create(kWidth, kHeight);
    auto renderer =
        context ? terrain::gl::TerrainRenderer::create((*context)->gl(), *store, cache, kWidth, kHeight)
                : terrain::Result<std::unique_ptr<terrain::gl::TerrainRenderer>>(terrain::fail(context.error()));
    if (!comm.allOk(renderer.ok())) {
      std::fprintf(stderr, "rank %d: %s\n", me, renderer ? "another rank has no renderer" : renderer.error().c_str());
      return 1;
    }
    auto path = terrain::CameraPath::builtin("turn", store->manifest());
    if (!path) {
      std::fprintf(stderr, "%s\n", path.error().c_str());
      return 1;
    }

    const CodecNames codecs = codecNamesByKind();
    const Rig rig{comm, **renderer, cache, *path, me};
    for (const parallel::Mode mode : {parallel::Mode::SortFirst, parallel::Mode::SortLast}) {
      app::RunConfig plain;
      plain.mode = mode;
      plain.compositor = mode == parallel::Mode::SortLast ? "direct-send" : "auto";
      const Run reference = fly(comm, **renderer, cache, *path, plain);
      checkLossless(rig, plain, reference, codecs.lossless);
      checkLossy(rig, plain, reference, codecs.lossy);
    }
    if (me == 0) {
      std::filesystem::remove_all(storePath);
    }
    const bool all = comm.allOk(failures == 0);
    if (me == 0) {
      std::printf("%s: ROI and codecs on %d ranks\n", all ? "passed" : "FAILED", comm.size());
    }
    return all ? 0 : 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
}
