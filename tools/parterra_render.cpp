// parterra-render: fly a camera path over a tile store offscreen (OSMesa or
// EGL), write the frames as PNG and one JSON line of statistics per frame.

#include <terrain/CameraPath.h>
#include <terrain/Process.h>
#include <terrain/Result.h>
#include <terrain/TileCache.h>
#include <terrain/TileStore.h>
#include <terrain/gl/Flight.h>
#include <terrain/gl/ImageFile.h>
#include <terrain/gl/OffscreenContext.h>
#include <terrain/gl/TerrainRenderer.h>

#include <app/FrameLoop.h>
#include <app/RunConfig.h>
#include <parallel/MpiCommunicator.h>
#include <parallel/RankChecks.h>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <new>
#include <optional>
#include <sstream>

namespace {

int rank = 0;      // this process's MPI rank (0 without mpirun)
int ranks = 1;     // ranks launched
int localRank = 0; // this rank's index among the ranks on its node

// An error every rank meets alike (bad flags, a bad configuration): said once, by rank 0.
int failWith(const std::string& message) {
  if (rank == 0) {
    std::fprintf(stderr, "parterra-render: error: %s\n", message.c_str());
  }
  return 1;
}

// Collective: whether every rank succeeded at a step; rank 0 names each
// rank that did not and why (`error` empty: this rank succeeded).
bool everyRankOk(parallel::Communicator* comm, const std::string& error) {
  return parallel::everyRankOk(comm, error, "parterra-render");
}

// Collective: prints every rank's OpenGL context (and why it is the one it
// is) and writes them, with the effective configuration, to OUT/run.json.
bool recordContexts(parallel::Communicator* comm, const terrain::gl::OffscreenContext& context,
                    const app::RunConfig& config, const std::string& outDir) {
  auto described = nlohmann::ordered_json::parse(context.info().json());
  described["local_rank"] = localRank;
  const std::vector<std::string> all = parallel::gatherText(comm, described.dump());
  std::string error;
  if (rank == 0) {
    nlohmann::ordered_json run;
    run["ranks"] = ranks;
    run["contexts"] = nlohmann::ordered_json::array();
    for (std::size_t k = 0; k < all.size(); ++k) {
      auto info = nlohmann::ordered_json::parse(all[k], nullptr, false);
      const std::string who = comm == nullptr ? "OpenGL" : "rank " + std::to_string(k) + ": OpenGL";
      std::fprintf(stderr, "parterra-render: %s %s\n", who.c_str(), info.value("summary", "").c_str());
      if (const std::string note = info.value("note", ""); !note.empty()) {
        std::fprintf(stderr, "parterra-render: %s: %s\n", who.c_str(), note.c_str());
      }
      run["contexts"].push_back(info);
    }
    run["config"] = app::formatRunConfig(config);
    std::error_code ec;
    std::filesystem::create_directories(outDir, ec);
    auto written = ec ? terrain::Result<void>(terrain::fail(outDir + ": cannot create (" + ec.message() + ")"))
                      : terrain::writeFileAtomically(outDir + "/run.json", run.dump(2) + "\n");
    error = written ? "" : written.error();
    // The frames of an earlier run into this folder go, so its frames and
    // statistics always come from one run.
    if (const auto old = written ? terrain::gl::removeOldFrames(outDir) : terrain::Result<int>(0); !old) {
      error = old.error();
    } else if (*old > 0) {
      std::fprintf(stderr, "parterra-render: removed %d frame(s) of an earlier run from %s\n", *old, outDir.c_str());
    }
  }
  return everyRankOk(comm, error);
}

using terrain::median;
using terrain::percentile;

} // namespace

int run(int argc, char** argv, parallel::Communicator* comm) {
  if (comm != nullptr) {
    rank = comm->rank();
    ranks = comm->size();
    localRank = comm->localRank();
  }
  CLI::App app{"parterra-render: render a camera path over a tile store offscreen, writing PNG frames and "
               "per-frame statistics (JSON lines)."};
  std::string storePath, pathName = "turn", outDir = "render-out";
  int frames = 60, every = 1;
  double threshold = 1.0;
  bool lodColours = false, bounds = false, wireframe = false, complete = false, dropCache = false;
  std::vector<double> thresholds;
  bool selectOnly = false;
  app.add_option("store", storePath, "Tile store directory")->required();
  app.add_option("--path", pathName, "Camera path: turn, zoom, flyover, or a keyframe file (doc/camera-paths.md)")
      ->capture_default_str();
  app.add_option_function<std::string>(
      "--print-path",
      [](const std::string& name) {
        auto keys = terrain::CameraPath::builtinKeyframes(name);
        if (!keys) {
          throw CLI::ValidationError("--print-path", keys.error());
        }
        std::fputs(terrain::CameraPath::toToml(*keys, name).c_str(), stdout);
        throw CLI::Success();
      },
      "Print a built-in path (turn, zoom, flyover) as a keyframe file, to edit and fly with --path, and exit");
  app.add_flag("--drop-page-cache", dropCache, "Evict read tiles from the OS page cache (cold reads)");
  app.add_option("-o,--out", outDir, "Output folder")->capture_default_str();
  app.add_flag("--lod-colours", lodColours, "Colour tiles by LOD level");
  app.add_flag("--bounds", bounds, "Draw tile bounds");
  app.add_flag("--wireframe", wireframe, "Draw triangles as lines");
  app.add_option("--thresholds", thresholds,
                 "Speed against error: render every frame at these pixel thresholds and at full resolution "
                 "(the reference), and report frame time, triangles and image error (RMSE, PSNR)")
      ->delimiter(',');
  app.add_flag("--select-only", selectOnly,
               "No drawing: run LOD selection along the path (all tiles resident) and report triangles per frame");
  std::string configPath, compareTo;
  app.add_option("--config", configPath,
                 "Run configuration, TOML (configs/, doc/configs.md); flags given on the command line override it");
  app.add_option("--compare-to", compareTo,
                 "A folder of frames (frame-NNNN.png) to compare the written frames with: prints the share of pixels "
                 "that differ and the PSNR");
  // Flags that set a run-configuration key (same checks as the file's).
  struct Flag {
    CLI::Option* option;
    const char* key;
    bool boolean;
  };
  std::vector<Flag> flags;
  auto keyed = [&](const char* name, const char* key, const std::string& help) {
    flags.push_back({app.add_option(name)->description(help)->type_name("TEXT"), key, false});
  };
  keyed("--frames", "render.frames", "Frames along the path (60)");
  keyed("--size", "render.size", "Viewport, WIDTHxHEIGHT (1280x1024)");
  keyed("--threshold", "render.threshold", "Screen-space error threshold, pixels (1)");
  keyed("--triangle-budget", "render.triangle_budget", "Most triangles per frame (0: no limit)");
  keyed("--ram-budget", "render.ram_budget", "RAM pool budget, e.g. 512M (512M)");
  keyed("--gpu-budget", "render.gpu_budget", "GPU cache budget, e.g. 1G (1G)");
  keyed("--upload-budget", "render.upload_budget", "Most mesh bytes uploaded per frame (at least one tile) (16M)");
  keyed("--prime-budget", "render.prime_budget",
        "Coarsest whole levels read and kept on the GPU before the first frame, so no frame is empty (0: none) (8M)");
  keyed("--meshes", "render.meshes",
        "Tile meshes: adaptive (each tile simplified within the threshold's slack) or full (every cell) (adaptive)");
  keyed("--storage", "render.storage", "Storage model: none, hdd (140 MB/s, 8 ms) or network (none)");
  keyed("--every", "render.every", "Write every Nth frame as PNG (0: none) (1)");
  keyed("--mode", "mode", "single, sort-first (vertical strips) or sort-last (data ranges); under mpirun");
  keyed("--compositor", "compositor", "Sort-last compositing: serial, direct-send, binary-swap or auto (auto)");
  keyed("--benchmark", "benchmark",
        "none, no-render (read back, send, composite; no drawing) or transmit-only (only the transfers) (none)");
  keyed("--codec", "codec",
        "Image codec of the pixels sent: none, rle64, rle-component, rle-swizzle, yuv420, yuv420-rle, lz4, zstd or "
        "auto (measured per frame) (none)");
  keyed("--balancer", "balancer",
        "Load balancing of the strips or ranges: static, time-based, lod-aware or cache-aware (static)");
  keyed("--fill-weight", "fill_weight",
        "lod-aware, cache-aware: triangles one pixel of a tile's footprint costs to fill, or auto (fitted on "
        "the run) (auto)");
  keyed("--fill", "fill",
        "lod-aware, cache-aware: a tile's fill is the pixels its bounding box covers on screen (footprint) or "
        "those times the share it filled when last drawn (fragments) (footprint)");
  keyed("--measured-costs", "measured_costs",
        "lod-aware, cache-aware: correct each tile's modelled cost by the ranks' measured draw times, true|false "
        "(true)");
  keyed("--tile-parts", "tile_parts",
        "Sort-last: units per tile on the ranges' axis, so a range may end inside a tile and its rank draw that "
        "part of its triangles (1: whole tiles) (16)");
  keyed("--slowdown", "slowdown",
        "Emulated slower ranks, RANK:FACTOR,...: e.g. 1:2 makes rank 1 upload, draw and read back twice as long");
  keyed("--gl", "gl",
        "OpenGL context: osmesa (CPU), egl (headless: a GPU's EGL device, else Mesa surfaceless) or auto (an EGL "
        "GPU if there is one, else osmesa) (auto)");
  keyed("--gpu", "gpu", "EGL device of each rank: local-rank (its index on its node) or an index (local-rank)");
  keyed("--link-bandwidth", "link.bandwidth", "Virtual-cluster link bandwidth, e.g. 1gbit or 115MB/s (115MB/s)");
  keyed("--link-latency-us", "link.latency_us", "Virtual-cluster latency per message, microseconds (50)");
  flags.push_back(
      {app.add_flag("--complete")
           ->description("Wait for every wanted tile before each frame (reference renders); frame time is then "
                         "that of the final, fully resident frame"),
       "render.complete", true});
  flags.push_back({app.add_flag("--roi")->description("Region of interest: read back, send and composite only the "
                                                      "16x16 blocks that hold drawn pixels"),
                   "roi", true});
  flags.push_back({app.add_flag("--wait-for-tiles")
                       ->description("Each rank's frame waits for its share's tiles, and the wait counts in its "
                                     "time (out-of-core comparisons)"),
                   "render.wait_for_tiles", true});
  flags.push_back(
      {app.add_flag("--rank-colours")->description("Tint tiles by the rank that draws them (sort-first, sort-last)"),
       "render.rank_colours", true});
  flags.push_back({app.add_flag("--lossy")->description("--codec auto may pick the lossy codecs (yuv420, yuv420-rle)"),
                   "lossy", true});
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return rank == 0 ? app.exit(e) : e.get_exit_code();
  }
  app::RunConfig config;
  if (!configPath.empty()) {
    auto loaded = app::loadRunConfig(configPath);
    if (!loaded) {
      return failWith(loaded.error());
    }
    config = *loaded;
  }
  if (app.count("--path") > 0) {
    if (auto set = app::setRunConfigField(config, "render.path", pathName); !set) {
      return failWith("--path: " + set.error());
    }
  }
  for (const Flag& f : flags) {
    if (f.option->count() == 0) {
      continue;
    }
    const std::string text = f.boolean ? "true" : f.option->results().back();
    if (auto set = app::setRunConfigField(config, f.key, text); !set) {
      return failWith(f.option->get_name() + ": " + set.error());
    }
  }
  if (!compareTo.empty()) {
    std::error_code same;
    if (std::filesystem::equivalent(compareTo, outDir, same)) {
      return failWith("--compare-to " + compareTo + " is the output folder: its frames would be replaced");
    }
  }
  if (auto checked = app::checkRunConfig(config, ranks); !checked) {
    return failWith((configPath.empty() ? "" : configPath + " with the flags given: ") + checked.error());
  }
  pathName = config.path;
  frames = config.frames;
  const int width = config.width, height = config.height;
  threshold = config.threshold;
  every = config.every;
  complete = config.complete;
  app::RunOptions setup = app::runOptions(config);
  terrain::CacheOptions& cacheOptions = setup.cache;
  terrain::gl::RenderOptions& options = setup.render;
  cacheOptions.dropPageCache = dropCache;
  options.lodColours = lodColours;
  options.tileBounds = bounds;
  options.wireframe = wireframe;

  auto store = terrain::TileStore::open(storePath);
  if (!everyRankOk(comm, store ? "" : store.error())) {
    return 1;
  }
  auto path = terrain::CameraPath::load(pathName, store->manifest(),
                                        [&](double col, double row) { return store->heightAt(col, row); });
  if (!everyRankOk(comm, path ? "" : path.error())) {
    return 1;
  }
  if (selectOnly) {
    const terrain::LodSelector selector(terrain::TileTable::fromStore(*store));
    std::vector<double> triangles, tiles, errors;
    const int levels = store->manifest().levels;
    std::vector<std::vector<double>> levelTriangles(static_cast<std::size_t>(levels));
    std::vector<double> dataLimited; // share of the triangles in leaf tiles whose cells span over a pixel
    const double leafSpacing = store->manifest().levelStats.back().spacing;
    for (int f = 0; f < frames; ++f) {
      const terrain::Camera camera = path->at(frames > 1 ? double(f) / (frames - 1) : 0.0, width, height);
      const auto set = selector.select(camera, options.selection);
      double limited = 0;
      for (const auto& t : set.tiles) {
        if (t.key.level == levels - 1 && leafSpacing * camera.pixelsPerMetre(t.distance) > 1.0) {
          limited += double(t.triangles);
        }
      }
      dataLimited.push_back(set.triangles > 0 ? limited / double(set.triangles) : 0.0);
      triangles.push_back(double(set.triangles));
      tiles.push_back(double(set.tiles.size()));
      errors.push_back(set.maxScreenError);
      std::vector<double> perLevel(static_cast<std::size_t>(levels), 0.0);
      for (const auto& t : set.tiles) {
        perLevel[static_cast<std::size_t>(t.key.level)] += double(t.triangles);
      }
      for (int l = 0; l < levels; ++l) {
        levelTriangles[static_cast<std::size_t>(l)].push_back(perLevel[static_cast<std::size_t>(l)]);
      }
    }
    std::printf("%s: %dx%d samples, %s path, %d frames at %dx%d, %.2f px: median %.0f triangles, %.0f tiles, "
                "max screen error %.2f px\n",
                storePath.c_str(), store->manifest().width, store->manifest().height, pathName.c_str(), frames, width,
                height, threshold, median(triangles), median(tiles), *std::max_element(errors.begin(), errors.end()));
    std::printf("median share of triangles where the data is coarser than the screen (leaf cells over 1 px): "
                "%.0f %%\n",
                100.0 * median(dataLimited));
    std::printf("median triangles per level (spacing):");
    for (int l = 0; l < levels; ++l) {
      std::printf(" L%d (%.1f m) %.0f", l, store->manifest().levelStats[static_cast<std::size_t>(l)].spacing,
                  median(levelTriangles[static_cast<std::size_t>(l)]));
    }
    std::printf("\n");
    return 0;
  }
  const terrain::gl::ContextOptions contextOptions{terrain::gl::parseContextApi(config.gl).value(),
                                                   config.gpu >= 0 ? config.gpu : localRank};
  auto context = terrain::gl::OffscreenContext::create(width, height, contextOptions);
  if (!everyRankOk(comm, context ? "" : "--gl " + config.gl + ": " + context.error())) {
    return 1;
  }
  if (!recordContexts(comm, **context, config, outDir)) {
    return 1;
  }
  terrain::TileCache cache(*store, cacheOptions);
  auto renderer = terrain::gl::TerrainRenderer::create((*context)->gl(), *store, cache, width, height);
  if (!everyRankOk(comm, renderer ? "" : renderer.error())) {
    return 1;
  }
  if (thresholds.empty()) {
    // Every rank holds the coarse levels, whatever share it draws.
    const auto primed = (*renderer)->prime(config.primeBudget, options);
    if (rank == 0 && primed.tiles > 0) {
      std::fprintf(stderr,
                   "parterra-render: before the first frame: levels 0-%d (%d tiles, %.1f MiB) on the GPU in %.0f ms\n",
                   primed.levels - 1, primed.tiles, double(primed.bytes) / 1048576.0, primed.ms);
    }
    if (primed.failed > 0) {
      std::fprintf(stderr, "parterra-render: warning: rank %d: %zu of the %d coarse tiles could not be read\n", rank,
                   primed.failed, primed.tiles);
    }
  }
  if (comm != nullptr && config.mode != parallel::Mode::Single) {
    auto flight = app::parallelRenderer(*comm, **renderer, cache, config, options);
    if (!everyRankOk(comm, flight ? "" : flight.error())) {
      return 1;
    }
    if (rank == 0) {
      std::fprintf(stderr, "parterra-render: %s, %s path, %d frames at %dx%d, %.2f px, %s on %d ranks (%s), on %s\n",
                   storePath.c_str(), pathName.c_str(), frames, width, height, threshold,
                   std::string(parallel::modeName(config.mode)).c_str(), ranks,
                   std::string((*flight)->compositorName()).c_str(), (*context)->renderer().c_str());
    }
    auto summary = app::flyParallel(*comm, **flight, *path, config, outDir, compareTo);
    if (!summary) {
      std::fprintf(stderr, "parterra-render: error: rank %d: %s\n", rank, summary.error().c_str());
      comm->abort(1);
    }
    if (rank == 0) {
      std::fputs(summary->table.c_str(), stdout);
    }
    return everyRankOk(comm, cache.errors().empty() ? "" : cache.errors().front()) ? 0 : 1;
  }
  std::fprintf(stderr, "parterra-render: %s, %s path, %d frames at %dx%d, %.2f px, on %s\n", storePath.c_str(),
               pathName.c_str(), frames, width, height, threshold, (*context)->renderer().c_str());
  if (!thresholds.empty()) {
    // Both files are written whole, checked and renamed into place at the end.
    const std::string statsPath = outDir + "/stats.jsonl";
    std::ostringstream statsFile;
    // Everything resident: the comparison measures drawing, not loading.
    options.gpuBudgetBytes = std::max<std::uint64_t>(options.gpuBudgetBytes, 8ull << 30);
    struct Row {
      double threshold;
      std::vector<double> ms, triangles, rmse, psnr;
    };
    std::vector<Row> rows;
    rows.push_back({0.0, {}, {}, {}, {}}); // the full-resolution reference
    for (const double t : thresholds) {
      rows.push_back({t, {}, {}, {}, {}});
    }
    for (int f = 0; f < frames; ++f) {
      const double t = frames > 1 ? double(f) / (frames - 1) : 0.0;
      const terrain::Camera camera = path->at(t, width, height);
      terrain::gl::Image reference;
      for (std::size_t r = 0; r < rows.size(); ++r) {
        terrain::gl::RenderOptions o = options;
        o.selection.pixelThreshold = rows[r].threshold;
        o.adaptiveMeshes = o.adaptiveMeshes && rows[r].threshold > 0; // the reference: every cell of every leaf
        terrain::gl::Image image;
        (*renderer)->renderComplete(camera, o, nullptr);
        const auto s = (*renderer)->render(camera, o, &image); // all resident: a pure drawing frame
        rows[r].ms.push_back(s.selectMs + s.drawMs + s.readbackMs);
        rows[r].triangles.push_back(double(s.triangles));
        if (r == 0) {
          reference = image;
        }
        const terrain::ImageError e = terrain::imageError(image, reference);
        const double rmse = e.rmse, psnr = e.psnr;
        rows[r].rmse.push_back(rmse);
        rows[r].psnr.push_back(psnr);
        statsFile << "{\"threshold\":" << rows[r].threshold << ",\"path_frame\":" << f << ",\"stats\":" << s.json()
                  << ",\"rmse\":" << rmse << ",\"psnr\":" << psnr << "}\n";
      }
      std::fprintf(stderr, "  frame %d/%d compared\n", f + 1, frames);
    }
    const std::string csvPath = outDir + "/speed-vs-error.csv";
    std::ostringstream csv;
    csv << "threshold_px,median_frame_ms,median_triangles,mean_rmse,psnr_db\n";
    std::printf("| threshold (px) | median frame (ms) | median triangles | RMSE (8-bit) | PSNR (dB) |\n");
    std::printf("|---|---|---|---|---|\n");
    auto mean = [](const std::vector<double>& v) {
      double sum = 0;
      for (double x : v) {
        sum += x;
      }
      return v.empty() ? 0.0 : sum / double(v.size());
    };
    for (const Row& r : rows) {
      // PSNR of the mean squared error over all frames.
      double mse = 0;
      for (const double e : r.rmse) {
        mse += e * e / double(r.rmse.size());
      }
      const double psnr = mse > 0 ? 10.0 * std::log10(255.0 * 255.0 / mse) : 99.0;
      csv << r.threshold << "," << median(r.ms) << "," << median(r.triangles) << "," << mean(r.rmse) << "," << psnr
          << "\n";
      std::printf("| %s | %.1f | %.0f | %.2f | %s |\n",
                  r.threshold == 0 ? "full resolution (reference)" : std::to_string(r.threshold).substr(0, 4).c_str(),
                  median(r.ms), median(r.triangles), mean(r.rmse),
                  r.threshold == 0 ? "-" : std::to_string(psnr).substr(0, 5).c_str());
    }
    for (const auto& [file, text] : {std::pair{statsPath, statsFile.str()}, std::pair{csvPath, csv.str()}}) {
      if (auto written = terrain::writeFileAtomically(file, text); !written) {
        return failWith(written.error());
      }
    }
    std::printf("(%s path, %d frames at %dx%d; frame = select + draw + read-back with every tile resident; "
                "table in %s)\n",
                pathName.c_str(), frames, width, height, csvPath.c_str());
    return 0;
  }

  terrain::gl::FlightOptions flight;
  flight.frames = frames;
  flight.width = width;
  flight.height = height;
  flight.every = every;
  flight.complete = complete;
  flight.outDir = outDir;
  auto flown = terrain::gl::flyPath(**renderer, cache, *path, options, flight);
  if (!flown) {
    return failWith(flown.error());
  }
  const std::vector<double>& frameMs = flown->frameMs;
  const std::string& statsPath = flown->statsPath;
  if (!complete) {
    if (flown->unreachable > 0) {
      std::printf("after the path: %zu wanted tile(s) cannot arrive (failed reads or over the GPU budget)\n",
                  flown->unreachable);
    } else {
      std::printf("after the path: every wanted tile on the GPU after %d more frame(s)\n", flown->settleFrames);
    }
  }
  const auto cs = cache.stats();
  std::printf("memory: peak resident %.1f MiB; RAM pool %.1f MiB of %.1f; GPU cache %.1f MiB of %.1f; "
              "%lld loads in %lld reads, %.1f MiB read, %lld evictions, %lld cancelled, modelled device time %.1f s\n",
              double(terrain::peakResidentBytes()) / 1048576.0, double(cache.residentBytes()) / 1048576.0,
              double(cacheOptions.budgetBytes) / 1048576.0, double((*renderer)->gpuBytes()) / 1048576.0,
              double(options.gpuBudgetBytes) / 1048576.0, static_cast<long long>(cs.loads),
              static_cast<long long>(cs.reads), double(cs.bytesRead) / 1048576.0, static_cast<long long>(cs.evictions),
              static_cast<long long>(cs.cancelled), cs.modelledSeconds);
  for (const auto& e : cache.errors()) {
    std::fprintf(stderr, "parterra-render: warning: %s\n", e.c_str());
  }
  const double med = median(frameMs);
  std::printf("%s: %d frames, median %.1f ms (%.2f fps), 99th percentile %.1f ms, statistics in %s\n", pathName.c_str(),
              frames, med, med > 0 ? 1000.0 / med : 0.0, percentile(frameMs, 0.99), statsPath.c_str());
  if (!compareTo.empty()) {
    const auto compared = terrain::gl::compareFrames(outDir, compareTo, frames, every);
    if (!compared) {
      return failWith("--compare-to: " + compared.error());
    }
    std::printf("against %s: %d frame(s), at most %.4f %% of pixels differ in a frame, lowest PSNR %.1f dB\n",
                compareTo.c_str(), compared->frames, 100.0 * compared->maxDifferingShare, compared->minPsnr);
  }
  if (const std::size_t failed = cache.errors().size(); failed > 0) {
    // The frames are written, but they are not what the store holds: a failed run, said as one.
    std::fprintf(stderr,
                 "parterra-render: error: %zu tile read(s) failed (above); the frames draw those tiles from a "
                 "coarser level or not at all\n",
                 failed);
    return 1;
  }
  return 0;
}

int main(int argc, char** argv) {
  // First, before MPI or a loader starts a thread: SIGINT, SIGTERM and SIGHUP
  // (mpirun forwards them to every rank) remove the frame or statistics file
  // being written.
  terrain::removePartialsOnSignal("parterra-render");
  // Under mpirun the ranks split each frame; without it the renderer runs
  // alone, as it always has.
  return parallel::mainUnderMpi(argc, argv, "parterra-render", run);
}
