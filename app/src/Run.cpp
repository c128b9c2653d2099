#include <app/Run.h>

#include <app/FrameLoop.h>

#include <parallel/RankChecks.h>

#include <terrain/FrameStats.h>
#include <terrain/Process.h>
#include <terrain/gl/Flight.h>
#include <terrain/gl/ImageFile.h>

#include <nlohmann/json.hpp>

#include <filesystem>

namespace app {

namespace {

using terrain::median;
using terrain::percentile;

// Collective: prints every rank's OpenGL context (and why it is the one it
// is) and writes them, with the effective configuration, to OUT/run.json.
bool recordContexts(const Tool& tool, const terrain::gl::OffscreenContext& context, const RunConfig& config,
                    const std::string& outDir) {
  auto described = nlohmann::ordered_json::parse(context.info().json());
  described["local_rank"] = tool.localRank;
  const std::vector<std::string> all = parallel::gatherText(tool.comm, described.dump());
  std::string error;
  if (tool.rank == 0) {
    nlohmann::ordered_json record;
    record["ranks"] = tool.ranks;
    record["contexts"] = nlohmann::ordered_json::array();
    for (std::size_t k = 0; k < all.size(); ++k) {
      auto info = nlohmann::ordered_json::parse(all[k], nullptr, false);
      const std::string who = tool.comm == nullptr ? "OpenGL" : "rank " + std::to_string(k) + ": OpenGL";
      std::fprintf(stderr, "%s: %s %s\n", tool.name.c_str(), who.c_str(), info.value("summary", "").c_str());
      if (const std::string note = info.value("note", ""); !note.empty()) {
        std::fprintf(stderr, "%s: %s: %s\n", tool.name.c_str(), who.c_str(), note.c_str());
      }
      record["contexts"].push_back(info);
    }
    record["config"] = formatRunConfig(config);
    std::error_code ec;
    std::filesystem::create_directories(outDir, ec);
    auto written = ec ? terrain::Result<void>(terrain::fail(outDir + ": cannot create (" + ec.message() + ")"))
                      : terrain::writeFileAtomically(outDir + "/run.json", record.dump(2) + "\n");
    error = written ? "" : written.error();
    // The frames of an earlier run into this folder go, so its frames and
    // statistics always come from one run.
    if (const auto old = written ? terrain::gl::removeOldFrames(outDir) : terrain::Result<int>(0); !old) {
      error = old.error();
    } else if (*old > 0) {
      std::fprintf(stderr, "%s: removed %d frame(s) of an earlier run from %s\n", tool.name.c_str(), *old,
                   outDir.c_str());
    }
  }
  return tool.everyRankOk(error);
}

} // namespace

std::string storeIdentity(const terrain::TileStore& store) {
  auto fnv = [](std::uint64_t h, const void* data, std::size_t n) {
    const auto* b = static_cast<const unsigned char*>(data);
    for (std::size_t i = 0; i < n; ++i) {
      h = (h ^ b[i]) * 1099511628211ull;
    }
    return h;
  };
  terrain::Manifest m = store.manifest();
  m.generator.clear(); // copies and re-tilings of the same data differ only here
  m.created.clear();
  const std::string manifest = terrain::manifestToJson(m);
  std::uint64_t index = 1469598103934665603ull;
  for (const terrain::TileEntry& e : store.entries()) {
    const std::uint64_t code = e.key.code();
    index = fnv(index, &code, sizeof code);
    index = fnv(index, &e.offset, sizeof e.offset);
    index = fnv(index, &e.storedBytes, sizeof e.storedBytes);
    index = fnv(index, &e.checksum, sizeof e.checksum);
  }
  char text[512];
  std::snprintf(text, sizeof text,
                "grid = %dx%d samples, %d-cell tiles, %d levels\nheights = %.17g m a unit + %.17g m\n"
                "manifest = %016llx\nindex = %zu tiles, %016llx\n",
                m.width, m.height, m.tileSize, m.levels, m.heightScale, m.heightOffset,
                static_cast<unsigned long long>(fnv(1469598103934665603ull, manifest.data(), manifest.size())),
                store.entries().size(), static_cast<unsigned long long>(index));
  return text;
}

terrain::Result<void> checkComparable(const std::string& compareTo, const RunConfig& config) {
  if (compareTo.empty()) {
    return {};
  }
  const std::string first = compareTo + "/" + terrain::gl::frameFileName(0);
  auto reference = terrain::gl::readPng(first);
  if (!reference) {
    return terrain::fail("--compare-to " + compareTo + ": " + reference.error() +
                         " (expected the frames of an earlier run of this path)");
  }
  if (reference->width != config.width || reference->height != config.height) {
    return terrain::fail("--compare-to " + compareTo + ": its frames are " + std::to_string(reference->width) + "x" +
                         std::to_string(reference->height) + ", this run's " + std::to_string(config.width) + "x" +
                         std::to_string(config.height) + " (--size)");
  }
  return {};
}

bool openStore(const Tool& tool, const std::string& storePath, const RunConfig& config, Run& run) {
  run.storePath = storePath;
  auto store = terrain::TileStore::open(storePath);
  if (!tool.everyRankOk(store ? "" : store.error())) {
    return false;
  }
  run.store = std::make_unique<terrain::TileStore>(std::move(*store));
  const terrain::TileStore& s = *run.store;
  if (!tool.agree("store", storeIdentity(s))) {
    return false;
  }
  auto path = terrain::CameraPath::load(config.path, s.manifest(),
                                        [&](double col, double row) { return s.heightAt(col, row); });
  if (!tool.everyRankOk(path ? "" : path.error())) {
    return false;
  }
  if (tool.rank == 0) {
    for (const std::string& w : path->warnings()) {
      std::fprintf(stderr, "%s: warning: %s\n", tool.name.c_str(), w.c_str());
    }
  }
  run.path.emplace(std::move(*path));
  return true;
}

std::string readFailures(const terrain::TileCache& cache) {
  const std::size_t failed = cache.errors().size();
  return failed == 0 ? std::string()
                     : std::to_string(failed) + " tile read(s) failed (above); the frames draw those tiles from a "
                                                "coarser level or not at all (parterra-tile verify names each)";
}

bool openRenderer(const Tool& tool, const RunConfig& config, const terrain::CacheOptions& cache,
                  const terrain::gl::RenderOptions& options, const std::string& outDir, bool prime, Run& run) {
  // One run writes a folder at a time: its frames and statistics come from one run.
  std::string locked;
  if (tool.rank == 0 && terrain::isWithin(outDir, run.storePath)) {
    // Frames in the store would mix with what is read (and a verify would find them).
    locked = outDir + ": inside the store " + run.storePath + " being read (write the frames elsewhere, -o DIR)";
  } else if (tool.rank == 0) {
    std::error_code ec;
    std::filesystem::create_directories(outDir, ec);
    auto lock =
        ec ? terrain::Result<terrain::OutputLock>(terrain::fail(outDir + ": cannot create (" + ec.message() + ")"))
           : terrain::OutputLock::acquire(outDir + "/.parterra.lock", outDir);
    if (lock) {
      run.outputLock.emplace(std::move(*lock));
    } else {
      locked = lock.error();
    }
  }
  if (!tool.everyRankOk(locked)) {
    return false;
  }
  const terrain::gl::ContextOptions contextOptions{terrain::gl::parseContextApi(config.gl).value(),
                                                   config.gpu >= 0 ? config.gpu : tool.localRank};
  auto context = terrain::gl::OffscreenContext::create(config.width, config.height, contextOptions);
  if (!tool.everyRankOk(context ? "" : "--gl " + config.gl + ": " + context.error())) {
    return false;
  }
  run.context = std::move(*context);
  if (!recordContexts(tool, *run.context, config, outDir)) {
    return false;
  }
  run.cache = std::make_unique<terrain::TileCache>(*run.store, cache);
  auto renderer =
      terrain::gl::TerrainRenderer::create(run.context->gl(), *run.store, *run.cache, config.width, config.height);
  if (!tool.everyRankOk(renderer ? "" : renderer.error())) {
    return false;
  }
  run.renderer = std::move(*renderer);
  if (prime) {
    // Every rank holds the coarse levels, whatever share it draws.
    const auto primed = run.renderer->prime(config.primeBudget, options);
    if (tool.rank == 0 && primed.tiles > 0) {
      std::fprintf(stderr, "%s: before the first frame: levels 0-%d (%d tiles, %.1f MiB) on the GPU in %.0f ms\n",
                   tool.name.c_str(), primed.levels - 1, primed.tiles, double(primed.bytes) / 1048576.0, primed.ms);
    }
    if (primed.failed > 0 && !run.cache->errors().empty()) {
      std::fprintf(stderr, "%s: warning: rank %d: %zu of the %d coarse tiles could not be read\n", tool.name.c_str(),
                   tool.rank, primed.failed, primed.tiles);
    } else if (primed.failed > 0) { // read, then evicted before they reached the GPU
      std::fprintf(stderr,
                   "%s: warning: rank %d: %zu of the %d coarse tiles were read but not kept: the RAM pool "
                   "(render.ram_budget, %.1f MiB) holds fewer than the coarse levels (raise --ram-budget)\n",
                   tool.name.c_str(), tool.rank, primed.failed, primed.tiles, double(config.ramBudget) / 1048576.0);
    }
  }
  return true;
}

terrain::Result<void> flyOneRank(const Tool& tool, Run& run, const RunConfig& config,
                                 const terrain::CacheOptions& cacheOptions, const terrain::gl::RenderOptions& options,
                                 const std::string& outDir, const std::string& compareTo, std::FILE* out) {
  const int frames = config.frames, width = config.width, height = config.height, every = config.every;
  const bool complete = config.complete;
  terrain::gl::FlightOptions flight;
  flight.frames = frames;
  flight.width = width;
  flight.height = height;
  flight.every = every;
  flight.complete = complete;
  flight.outDir = outDir;
  auto flown = terrain::gl::flyPath(*run.renderer, *run.cache, *run.path, options, flight);
  if (!flown) {
    return terrain::fail(flown.error());
  }
  const std::vector<double>& frameMs = flown->frameMs;
  const std::string& statsPath = flown->statsPath;
  if (!complete) {
    if (flown->unreachable > 0) {
      std::fprintf(out, "after the path: %zu wanted tile(s) cannot arrive (failed reads or over the GPU budget)\n",
                   flown->unreachable);
    } else {
      std::fprintf(out, "after the path: every wanted tile on the GPU after %d more frame(s)\n", flown->settleFrames);
    }
  }
  const auto cs = run.cache->stats();
  std::fprintf(out,
               "memory: peak resident %.1f MiB; RAM pool %.1f MiB of %.1f; GPU cache %.1f MiB of %.1f; "
               "%lld loads in %lld reads, %.1f MiB read, %lld evictions, %lld cancelled, modelled device time %.1f s\n",
               double(terrain::peakResidentBytes()) / 1048576.0, double(run.cache->residentBytes()) / 1048576.0,
               double(cacheOptions.budgetBytes) / 1048576.0, double(run.renderer->gpuBytes()) / 1048576.0,
               double(options.gpuBudgetBytes) / 1048576.0, static_cast<long long>(cs.loads),
               static_cast<long long>(cs.reads), double(cs.bytesRead) / 1048576.0, static_cast<long long>(cs.evictions),
               static_cast<long long>(cs.cancelled), cs.modelledSeconds);
  for (const auto& e : run.cache->errors()) {
    std::fprintf(stderr, "%s: warning: %s\n", tool.name.c_str(), e.c_str());
  }
  const double med = median(frameMs);
  std::fprintf(out, "%s: %d frames, median %.1f ms (%.2f fps), 99th percentile %.1f ms, statistics in %s\n",
               config.path.c_str(), frames, med, med > 0 ? 1000.0 / med : 0.0, percentile(frameMs, 0.99),
               statsPath.c_str());
  if (!compareTo.empty()) {
    const auto compared = terrain::gl::compareFrames(outDir, compareTo, frames, every);
    if (!compared) {
      return terrain::fail("--compare-to: " + compared.error());
    }
    std::fprintf(out, "against %s: %d frame(s), at most %.4f %% of pixels differ in a frame, lowest PSNR %.1f dB\n",
                 compareTo.c_str(), compared->frames, 100.0 * compared->maxDifferingShare, compared->minPsnr);
  }
  if (const std::string failed = readFailures(*run.cache); !failed.empty()) {
    return terrain::fail(failed);
  }
  return {};
}

int flyRanks(const Tool& tool, Run& run, const RunConfig& config, const terrain::gl::RenderOptions& options,
             const std::string& outDir, const std::string& compareTo) {
  auto flight = parallelRenderer(*tool.comm, *run.renderer, *run.cache, config, options);
  if (!tool.everyRankOk(flight ? "" : flight.error())) {
    return 1;
  }
  if (tool.rank == 0) {
    std::fprintf(stderr, "%s: %s, %s path, %d frames at %dx%d, %.2f px, %s on %d ranks (%s), on %s\n",
                 tool.name.c_str(), run.storePath.c_str(), config.path.c_str(), config.frames, config.width,
                 config.height, config.threshold, std::string(parallel::modeName(config.mode)).c_str(), tool.ranks,
                 std::string((*flight)->compositorName()).c_str(), run.context->renderer().c_str());
  }
  auto summary = flyParallel(*tool.comm, **flight, *run.path, config, outDir, compareTo);
  if (!summary) {
    std::fprintf(stderr, "%s: error: rank %d: %s\n", tool.name.c_str(), tool.rank, summary.error().c_str());
    run.outputLock.reset(); // the abort unwinds nothing
    tool.comm->abort(1);
  }
  if (tool.rank == 0) {
    std::fputs(summary->table.c_str(), stdout);
  }
  return tool.everyRankOk(readFailures(*run.cache)) ? 0 : 1;
}

} // namespace app
