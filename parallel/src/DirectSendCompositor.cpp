// direct-send (Eilemann and Pajarola 2007): one exchange in which every rank
// sends each band owner its pixels of that band, then the finished bands go
// to root. Bands are rows (rowBand), band i owned by rank i.

#include <parallel/Compositor.h>

#include "Compositing.h"

#include <algorithm>

namespace parallel {

using namespace detail;

namespace {

constexpr int tagExchange = tags::compositingBegin + 10; // 110
constexpr int tagBands = tags::compositingBegin + 11;    // 111

double area(const ScreenRect& r) { return double(r.area()); }

class DirectSendCompositor final : public ExchangeCompositor {
public:
  explicit DirectSendCompositor(const CompositorOptions& options) : rootDepth_(options.rootDepth) {}
  std::string_view name() const override { return "direct-send"; }

protected:
  terrain::Result<terrain::Image> exchange(TimedComm& net, const LocalInput& local, int root) override {
    const int me = net.rank();
    const int n = net.size();
    const int w = local.width();
    const int h = local.height();

    // Starting with the next rank spreads the first transfers over every link.
    for (int k = 1; k < n; ++k) {
      const int owner = (me + k) % n;
      auto bytes = net.cpu(stage::compress, [&] {
        PartialImage part{w, h, {}};
        for (const PixelRegion& r : local.image().regions) {
          PixelRegion inBand = clip(r, rowBand(w, h, n, owner));
          if (!inBand.rect.empty()) {
            part.regions.push_back(std::move(inBand));
          }
        }
        return net.encode(local.status(), local.anyDepth(), part);
      });
      net.post(owner, tagExchange, std::move(bytes));
    }

    const ScreenRect band = rowBand(w, h, n, me);
    Status status = local.status();
    bool anyDepth = local.anyDepth();
    auto acc = net.cpu(stage::composite, [&] { return Accumulator(band); });
    for (int from = 0; from < n; ++from) {
      if (from == me) {
        net.cpu(stage::composite, [&] {
          for (const PixelRegion& r : local.image().regions) {
            mergeLater(acc, r); // clips to the band
          }
        });
        continue;
      }
      const Contribution c = receiveContribution(net, from, tagExchange, w, h);
      status.keepFirst(checkInsideArea(c.image, band, from, "band"));
      status.keepFirst(c.status);
      anyDepth = anyDepth || c.anyDepth;
      net.cpu(stage::composite, [&] {
        for (const PixelRegion& r : c.image.regions) {
          mergeLater(acc, r);
        }
      });
    }

    std::vector<ExpectedPiece> pieces;
    pieces.reserve(std::size_t(n));
    for (int from = 0; from < n; ++from) {
      pieces.push_back({from, rowBand(w, h, n, from)});
    }
    return deliverPieces(net, Held{&acc, band, status, anyDepth}, local, root, rootDepth_, pieces, tagBands);
  }

public:
  std::vector<Trace> plan(int ranks, int root, const ScheduleModel& model) const override {
    Planner p(ranks, model);
    const int w = model.width;
    const int h = model.height;
    const double coverage = std::clamp(model.coverage, 0.0, 1.0);
    const bool depth = model.depth;
    const bool finalDepth = depth && rootDepth_;
    for (int r = 0; r < ranks; ++r) {
      for (int k = 1; k < ranks; ++k) {
        const int owner = (r + k) % ranks;
        p.send(r, owner, tagExchange, Planner::messageBytes(area(rowBand(w, h, ranks, owner)) * coverage, depth));
      }
      const double band = area(rowBand(w, h, ranks, r));
      p.clear(r, band);
      for (int from = 0; from < ranks; ++from) {
        if (from != r) {
          p.receive(r, from, tagExchange, Planner::messageBytes(band * coverage, depth));
        }
        p.composite(r, band * coverage);
      }
      if (r != root) {
        p.sendPiece(r, root, tagBands, band, finalDepth);
        continue;
      }
      std::vector<Planner::Piece> pieces;
      pieces.reserve(std::size_t(ranks));
      for (int from = 0; from < ranks; ++from) {
        pieces.push_back({from, area(rowBand(w, h, ranks, from))});
      }
      p.assemblePieces(r, double(w) * double(h), pieces, tagBands, finalDepth);
    }
    return p.take();
  }

private:
  bool rootDepth_;
};

} // namespace

std::unique_ptr<Compositor> makeDirectSendCompositor(const CompositorOptions& options) {
  return std::make_unique<DirectSendCompositor>(options);
}

} // namespace parallel
