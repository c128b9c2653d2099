#include <parallel/render/ParallelRenderer.h>

#include <parallel/Decomposition.h>

#include "../Clock.h"

namespace parallel {

terrain::Result<std::unique_ptr<ParallelRenderer>>
ParallelRenderer::create(Communicator& comm, terrain::gl::TerrainRenderer& renderer, terrain::TileCache& cache,
                         const FrameOptions& frameOptions, const terrain::gl::RenderOptions& options) {
  auto gl = std::make_unique<GlRankRenderer>(renderer, cache, options);
  DrawToggles toggles;
  toggles.wireframe = options.wireframe;
  toggles.lodColours = options.lodColours;
  toggles.tileBounds = options.tileBounds;
  auto made = create(comm, *gl, frameOptions, toggles);
  if (made) {
    (*made)->gl_ = std::move(gl);
  }
  return made;
}

terrain::Result<std::unique_ptr<ParallelRenderer>> ParallelRenderer::create(Communicator& comm, RankRenderer& renderer,
                                                                            const FrameOptions& options,
                                                                            const DrawToggles& toggles) {
  if (options.mode == Mode::Hybrid) {
    if (auto layout = hybridLayout(comm.size(), options.groups); !layout) {
      return terrain::fail(layout.error());
    }
  }
  std::unique_ptr<ParallelRenderer> p(new ParallelRenderer(comm, options));
  p->toggles_ = toggles;
  p->toggles_.rankColours = options.rankColours;
  p->toggles_.roi = options.roi;
  renderer.meshCounts().setQueueing(comm.rank() != 0); // the other ranks report theirs to rank 0
  if (comm.rank() == 0) {
    p->coordinator_ = std::make_unique<FrameCoordinator>(renderer, options, comm.size());
  }
  // The sky as the renderer clears it, read back once: the background every
  // compositor fills in where no rank drew.
  const terrain::ScreenRect pixel{0, 0, 1, 1};
  renderer.clear(pixel);
  const terrain::Image sky = renderer.readBack(pixel, false);
  std::copy_n(sky.rgba.begin(), 4, p->background_.begin());
  p->frame_ = std::make_unique<RankFrame>(comm, renderer, options, p->background_);
  return p;
}

FrameHeader ParallelRenderer::header(int frame, const terrain::Camera& camera) {
  // The other ranks receive rank 0's header: theirs is not sent.
  return coordinator_ ? coordinator_->header(frame, camera, toggles_, pre_) : FrameHeader{};
}

std::string_view ParallelRenderer::compositorName() const {
  return coordinator_ ? coordinator_->compositorName() : std::string_view();
}

std::vector<std::pair<std::string, double>> ParallelRenderer::compositingEstimates() const {
  return coordinator_ ? coordinator_->compositingEstimates() : std::vector<std::pair<std::string, double>>{};
}

const CodecChooser* ParallelRenderer::codecChooser() const {
  return coordinator_ ? coordinator_->codecChooser() : nullptr;
}

void ParallelRenderer::stop() {
  FrameHeader h;
  h.stop = true;
  h.mode = options_.mode == Mode::Auto ? Mode::Single : options_.mode; // auto is no frame's mode
  std::vector<std::byte> bytes = h.serialise();
  comm_.broadcast(bytes, 0);
}

terrain::Result<ParallelFrame> ParallelRenderer::renderFrame(const FrameHeader& given, bool& stopped) {
  const double started = detail::wallMs();
  const int rank = comm_.rank();
  std::vector<std::byte> bytes;
  if (rank == 0) {
    bytes = given.serialise();
  }
  comm_.broadcast(bytes, 0);
  auto parsed = FrameHeader::parse(bytes, comm_.size());
  if (!parsed) {
    return terrain::fail(parsed.error());
  }
  const FrameHeader& h = *parsed;
  stopped = h.stop;
  if (h.stop) {
    return ParallelFrame{};
  }
  auto ran = frame_->run(h, rank == 0 ? &pre_ : nullptr, started);
  if (!ran) {
    return terrain::fail(ran.error());
  }
  // Every rank's report to rank 0 (after the frame: not part of what the model times).
  ParallelFrame out;
  std::vector<std::vector<std::byte>> all = comm_.gather(ran->report.serialise(), 0);
  if (rank != 0) {
    out.ranks.push_back(std::move(ran->report.stats));
    return out;
  }
  auto collected = coordinator_->collect(h, all);
  if (!collected) {
    return terrain::fail(collected.error());
  }
  out.image = std::move(ran->image);
  out.ranks = std::move(collected->ranks);
  out.virtualFrameMs = collected->virtualFrameMs;
  return out;
}

} // namespace parallel
