// binary-swap (Ma et al. 1994) for any rank count, keeping the lowest-rank
// tie rule: fold to a power of two P first (rank 2i+1 into 2i for the first
// 2(N-P) ranks), so that the P groups are contiguous rank ranges in order;
// then in round k group g and g xor 2^k split their rows, the group with bit
// k clear keeping the top half. A pair always joins two adjacent blocks of
// ranks, so the lower block winning ties is the lowest rank winning ties.
//
//   N = 6, P = 4:  ranks 0 1 | 2 3 | 4 | 5     groups 0 | 1 | 2 | 3
//   fold:          1 -> 0, 3 -> 2              reps   0   2   4   5
//   round 0:       0 <-> 2, 4 <-> 5            (groups 0-1, 2-3)
//   round 1:       0 <-> 4, 2 <-> 5            (groups 0-2, 1-3)
//   pieces:        group g ends with rows of the halves its bits chose

#include <parallel/Compositor.h>

#include "Compositing.h"

#include <algorithm>
#include <bit>
#include <optional>

namespace parallel {

using namespace detail;

namespace {

constexpr int tagFold = tags::compositingBegin + 20;  // 120
constexpr int tagSwap = tags::compositingBegin + 21;  // 121 + round (at most 31 rounds: 121-151)
constexpr int tagPiece = tags::compositingBegin + 60; // 160

struct Layout {
  int ranks;
  int groups; // P: the largest power of two <= ranks
  int folded; // N - P: the pairs (2i, 2i+1), i < folded, fold first
  explicit Layout(int n) : ranks(n), groups(n > 0 ? int(std::bit_floor(unsigned(n))) : 0), folded(n - groups) {}
  int rounds() const { return groups > 0 ? std::countr_zero(unsigned(groups)) : 0; }
  int rep(int group) const { return group < folded ? 2 * group : group + folded; }
  // The group of rank r, or -1 for a rank that folds into r - 1.
  int group(int r) const {
    if (r < 2 * folded) {
      return r % 2 == 0 ? r / 2 : -1;
    }
    return r - folded;
  }
  // How many ranks the block of 2^k groups containing `group` holds.
  int ranksInBlock(int group, int k) const {
    const int first = group & ~((1 << k) - 1);
    int count = 0;
    for (int g = first; g < first + (1 << k); ++g) {
      count += g < folded ? 2 : 1;
    }
    return count;
  }
};

struct Halves {
  ScreenRect keep;
  ScreenRect give;
};

// Round k's split of `area` for `group`: the group with bit k clear keeps the top rows.
Halves split(ScreenRect area, int group, int k) {
  const int mid = area.y0 + (area.y1 - area.y0) / 2;
  const ScreenRect top{area.x0, area.y0, area.x1, mid};
  const ScreenRect bottom{area.x0, mid, area.x1, area.y1};
  return (group & (1 << k)) == 0 ? Halves{top, bottom} : Halves{bottom, top};
}

// The rows `group` holds after `rounds` rounds.
ScreenRect piece(int group, int rounds, int w, int h) {
  ScreenRect area{0, 0, w, h};
  for (int k = 0; k < rounds; ++k) {
    area = split(area, group, k).keep;
  }
  return area;
}

class BinarySwapCompositor final : public ExchangeCompositor {
public:
  explicit BinarySwapCompositor(const CompositorOptions& options) : rootDepth_(options.rootDepth) {}
  std::string_view name() const override { return "binary-swap"; }

protected:
  terrain::Result<terrain::Image> exchange(TimedComm& net, const LocalInput& local, int root) override {
    const int me = net.rank();
    const Layout layout(net.size());
    const int group = layout.group(me);
    const int w = local.width();
    const int h = local.height();
    const ScreenRect full{0, 0, w, h};
    Status status = local.status();
    bool anyDepth = local.anyDepth();

    if (group < 0) {
      postContribution(net, me - 1, tagFold, status, anyDepth, local.image());
      if (me != root) {
        net.flush();
        return nonRootResult(local.status());
      }
    }

    std::optional<Accumulator> acc;
    ScreenRect area = full;
    if (group >= 0) {
      acc = net.cpu(stage::composite, [&] { return Accumulator(full); });
      net.cpu(stage::composite, [&] {
        for (const PixelRegion& r : local.image().regions) {
          mergeLater(*acc, r);
        }
      });
      if (me < 2 * layout.folded) {
        const Contribution c = receiveContribution(net, me + 1, tagFold, w, h);
        status.keepFirst(c.status);
        anyDepth = anyDepth || c.anyDepth;
        net.cpu(stage::composite, [&] {
          for (const PixelRegion& r : c.image.regions) {
            mergeLater(*acc, r);
          }
        });
      }
      for (int k = 0; k < layout.rounds(); ++k) {
        const int partner = layout.rep(group ^ (1 << k));
        const bool lower = (group & (1 << k)) == 0;
        const Halves halves = split(area, group, k);
        auto bytes = net.cpu(stage::compress, [&] {
          PartialImage part{w, h, {}};
          const ScreenRect covered = coveredBounds(*acc, halves.give);
          if (!covered.empty()) {
            part.regions.push_back(extract(*acc, covered));
          }
          return net.encode(status, anyDepth, part);
        });
        net.post(partner, tagSwap + k, std::move(bytes));
        const Contribution c = receiveContribution(net, partner, tagSwap + k, w, h);
        status.keepFirst(checkInsideArea(c.image, halves.keep, partner, "swapped"));
        status.keepFirst(c.status);
        anyDepth = anyDepth || c.anyDepth;
        net.cpu(stage::composite, [&] {
          for (const PixelRegion& r : c.image.regions) {
            lower ? mergeLater(*acc, r) : mergeEarlier(*acc, r);
          }
        });
        area = halves.keep;
      }
    }
    std::vector<ExpectedPiece> pieces;
    pieces.reserve(std::size_t(layout.groups));
    for (int g = 0; g < layout.groups; ++g) {
      pieces.push_back({layout.rep(g), piece(g, layout.rounds(), w, h)});
    }
    return deliverPieces(net, Held{acc ? &*acc : nullptr, area, status, anyDepth}, local, root, rootDepth_, pieces,
                         tagPiece);
  }

public:
  std::vector<Trace> plan(int ranks, int root, const ScheduleModel& model) const override {
    Planner p(ranks, model);
    const Layout layout(ranks);
    const int w = model.width;
    const int h = model.height;
    const double pixels = double(w) * double(h);
    const double coverage = std::clamp(model.coverage, 0.0, 1.0);
    const bool depth = model.depth;
    const bool finalDepth = depth && rootDepth_;
    // The share of an area a block of `n` ranks covers (sort-last ranges hardly overlap on screen).
    const auto covered = [&](int n) { return std::min(1.0, coverage * double(n)); };
    for (int r = 0; r < ranks; ++r) {
      const int group = layout.group(r);
      if (group < 0) {
        p.send(r, r - 1, tagFold, Planner::messageBytes(pixels * coverage, depth));
        if (r != root) {
          p.flush(r);
          continue;
        }
      } else {
        p.clear(r, pixels);
        p.composite(r, pixels * coverage);
        if (r < 2 * layout.folded) {
          p.receive(r, r + 1, tagFold, Planner::messageBytes(pixels * coverage, depth));
          p.composite(r, pixels * coverage);
        }
        ScreenRect area{0, 0, w, h};
        for (int k = 0; k < layout.rounds(); ++k) {
          const int partnerGroup = group ^ (1 << k);
          const Halves halves = split(area, group, k);
          const double sent = double(halves.give.area()) * covered(layout.ranksInBlock(group, k));
          const double received = double(halves.keep.area()) * covered(layout.ranksInBlock(partnerGroup, k));
          p.send(r, layout.rep(partnerGroup), tagSwap + k, Planner::messageBytes(sent, true));
          p.receive(r, layout.rep(partnerGroup), tagSwap + k, Planner::messageBytes(received, true));
          p.composite(r, received);
          area = halves.keep;
        }
        if (r != root) {
          p.sendPiece(r, root, tagPiece, double(area.area()), finalDepth);
          continue;
        }
      }
      std::vector<Planner::Piece> pieces;
      pieces.reserve(std::size_t(layout.groups));
      for (int g = 0; g < layout.groups; ++g) {
        pieces.push_back({layout.rep(g), double(piece(g, layout.rounds(), w, h).area())});
      }
      p.assemblePieces(r, pixels, pieces, tagPiece, finalDepth);
    }
    return p.take();
  }

private:
  bool rootDepth_;
};

} // namespace

std::unique_ptr<Compositor> makeBinarySwapCompositor(const CompositorOptions& options) {
  return std::make_unique<BinarySwapCompositor>(options);
}

} // namespace parallel
