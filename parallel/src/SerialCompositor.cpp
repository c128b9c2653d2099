// serial: every rank sends its regions to root, which composites them in
// rank order (the thesis's "direct N-1 to 1" compositing).

#include <parallel/Compositor.h>

#include "Compositing.h"

#include <algorithm>

namespace parallel {

using namespace detail;

namespace {

constexpr int tagRegions = tags::compositingBegin; // 100

class SerialCompositor final : public Compositor {
public:
  explicit SerialCompositor(const CompositorOptions& options) : rootDepth_(options.rootDepth) {}
  std::string_view name() const override { return "serial"; }

  using Compositor::composite;
  terrain::Result<terrain::Image> composite(Communicator& comm, const PartialImage& mine,
                                            const RegionEncoding& encoding, int root, Trace& trace) override {
    const std::array<std::uint8_t, 4> background = encoding.background;
    if (auto ok = checkRoot(root, comm.size()); !ok) {
      return terrain::fail(ok.error());
    }
    TimedComm net(comm, trace, encoding);
    const int me = comm.rank();
    const LocalInput local(mine, me);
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
    auto acc = net.cpu(stage::composite, [&] { return Accumulator(full); });
    for (int from = 0; from < comm.size(); ++from) {
      if (from == root) {
        net.cpu(stage::composite, [&] {
          for (const PixelRegion& r : local.image().regions) {
            mergeLater(acc, r);
          }
        });
        continue;
      }
      const Contribution c = receiveContribution(net, from, tagRegions, w, h);
      status.keepFirst(c.status);
      anyDepth = anyDepth || c.anyDepth;
      net.cpu(stage::composite, [&] {
        for (const PixelRegion& r : c.image.regions) {
          mergeLater(acc, r);
        }
      });
    }
    auto image = net.cpu(stage::assemble, [&] {
      terrain::Image out = blankImage(w, h, anyDepth && rootDepth_);
      finishInto(out, acc, full, background);
      return out;
    });
    return rootResult(status, std::move(image));
  }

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
    p.clear(root, pixels);
    for (int from = 0; from < ranks; ++from) {
      if (from != root) {
        p.receive(root, from, tagRegions, bytes);
      }
      p.composite(root, mine);
    }
    p.assemble(root, pixels, model.depth && rootDepth_);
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
