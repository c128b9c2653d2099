// serial: every rank sends its regions to root, which composites them in
// rank order (the thesis's "direct N-1 to 1" compositing).

#include <parallel/Compositor.h>

#include "Compositing.h"

#include <algorithm>

namespace parallel {

using namespace detail;

namespace {

constexpr int tagRegions = tags::compositingBegin; // 100

// No two non-empty rectangles share a pixel.
bool disjoint(const std::vector<const PixelRegion*>& regions) {
  for (std::size_t i = 0; i < regions.size(); ++i) {
    for (std::size_t j = i + 1; j < regions.size(); ++j) {
      if (!intersect(regions[i]->rect, regions[j]->rect).empty()) {
        return false;
      }
    }
  }
  return true;
}

class SerialCompositor final : public ExchangeCompositor {
public:
  explicit SerialCompositor(const CompositorOptions& options) : rootDepth_(options.rootDepth) {}
  std::string_view name() const override { return "serial"; }

protected:
  terrain::Result<terrain::Image> exchange(TimedComm& net, const LocalInput& local, int root) override {
    const std::array<std::uint8_t, 4> background = net.encoding().background;
    const int me = net.rank();
    if (me != root) {
      postContribution(net, root, tagRegions, local.status(), local.anyDepth(), local.image());
      net.flush();
      return nonRootResult(local.status());
    }
    const int w = local.width();
    const int h = local.height();
    const ScreenRect full{0, 0, w, h};
    Status status = local.status();
    bool anyDepth = local.anyDepth();
    std::vector<Contribution> got(std::size_t(net.size()));
    for (int from = 0; from < net.size(); ++from) {
      if (from != root) {
        got[std::size_t(from)] = receiveContribution(net, from, tagRegions, w, h);
        status.keepFirst(got[std::size_t(from)].status);
        anyDepth = anyDepth || got[std::size_t(from)].anyDepth;
      }
    }
    // Every rank's regions, in rank order (root's own where root is).
    std::vector<const PixelRegion*> regions;
    for (int from = 0; from < net.size(); ++from) {
      const PartialImage& image = from == root ? local.image() : got[std::size_t(from)].image;
      for (const PixelRegion& r : image.regions) {
        regions.push_back(&r);
      }
    }
    terrain::Image image;
    if (!anyDepth && disjoint(regions)) {
      // Colour-only regions that do not overlap (sort-first strips): each
      // pixel has one source, so they go straight into the frame.
      image = net.cpu(stage::assemble, [&] {
        long long covered = 0;
        for (const PixelRegion* r : regions) {
          covered += intersect(r->rect, full).area();
        }
        // The background only where some pixel has no region.
        terrain::Image out = covered < full.area() ? backgroundImage(w, h, false, background) : blankImage(w, h, false);
        for (const PixelRegion* r : regions) {
          assembleInto(out, *r, false);
        }
        return out;
      });
    } else {
      auto acc = net.cpu(stage::composite, [&] {
        Accumulator a(full);
        for (const PixelRegion* r : regions) {
          mergeLater(a, *r);
        }
        return a;
      });
      image = net.cpu(stage::assemble, [&] {
        terrain::Image out = blankImage(w, h, anyDepth && rootDepth_);
        finishInto(out, acc, full, background);
        return out;
      });
    }
    return rootResult(status, std::move(image));
  }

public:
  std::vector<Trace> plan(int ranks, int root, const ScheduleModel& model) const override {
    Planner p(ranks, model);
    const double pixels = double(model.width) * double(model.height);
    const double mine = pixels * std::clamp(model.coverage, 0.0, 1.0);
    const std::int64_t bytes = Planner::messageBytes(mine, model.depth);
    for (int r = 0; r < ranks; ++r) {
      if (r != root) {
        p.send(r, root, tagRegions, bytes);
        p.flush(r);
      }
    }
    if (root < 0 || root >= ranks) {
      return p.take();
    }
    for (int from = 0; from < ranks; ++from) {
      if (from != root) {
        p.receive(root, from, tagRegions, bytes);
      }
    }
    if (model.depth) {
      p.composite(root, mine * ranks, pixels);
      p.assemble(root, pixels, 0, rootDepth_);
    } else {
      p.assemble(root, pixels, mine * ranks, false); // the background, then each region's copy
    }
    return p.take();
  }

private:
  bool rootDepth_;
};

} // namespace

std::unique_ptr<Compositor> makeSerialCompositor(const CompositorOptions& options) {
  return std::make_unique<SerialCompositor>(options);
}

} // namespace parallel
