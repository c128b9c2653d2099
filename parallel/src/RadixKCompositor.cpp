// radix-k (Peterka, Goodell, Ross, Shen and Thakur 2009): N = k_0 k_1 ...
// k_{r-1}, and in round j each rank exchanges with the k_j - 1 others of its
// group, the ranks whose mixed-radix digits differ from its own only in digit
// j (digit 0 the least significant). The group splits its current rows into
// k_j bands, member i keeping band i; each member sends every other member
// that member's band (only the bounding box of its covered pixels) and
// composites the k_j - 1 bands it receives into its own. k = 2 everywhere is
// binary swap, one round of k = N is direct send.
//
// Digit 0 the least significant makes every group's members stand for
// contiguous blocks of ranks in rank order (after round j a rank holds the
// block of the k_0...k_j ranks sharing its higher digits), so merging the
// members below this one as earlier and those above as later keeps the
// lowest rank winning ties.
//
//   N = 6 = 3 x 2:  round 0 (k=3): {0,1,2} {3,4,5} split the rows in thirds
//                   round 1 (k=2): {0,3} {1,4} {2,5} split each third in halves
//                   pieces: rank r ends with half (r / 3) of third (r % 3)

#include <parallel/Compositor.h>

#include "Compositing.h"

#include <algorithm>
#include <map>
#include <numeric>
#include <optional>
#include <set>
#include <string>

namespace parallel {

using namespace detail;

namespace {

constexpr int tagRound = tags::compositingBegin + 65; // 165 + round (at most 30 rounds: 165-194)
constexpr int tagPiece = tags::compositingBegin + 99; // 199
constexpr int maxRounds = 30;

// Band i of k of `area`'s rows: rows [y0 + floor(i*h/k), y0 + floor((i+1)*h/k)).
ScreenRect band(ScreenRect area, int k, int i) {
  const int h = area.y1 - area.y0;
  return ScreenRect{area.x0, area.y0 + int(std::int64_t(i) * h / k), area.x1,
                    area.y0 + int(std::int64_t(i + 1) * h / k)};
}

// Where rank r stands in the rounds of a factorisation.
struct Digits {
  const std::vector<int>& radices;
  int stride(int j) const {
    int s = 1;
    for (int i = 0; i < j; ++i) {
      s *= radices[std::size_t(i)];
    }
    return s;
  }
  int digit(int r, int j) const { return (r / stride(j)) % radices[std::size_t(j)]; }
  // The member of r's group in round j whose digit is i.
  int member(int r, int j, int i) const { return r + (i - digit(r, j)) * stride(j); }
  // The rows rank r holds after every round.
  ScreenRect piece(int r, int w, int h) const {
    ScreenRect area{0, 0, w, h};
    for (std::size_t j = 0; j < radices.size(); ++j) {
      area = band(area, radices[j], digit(r, int(j)));
    }
    return area;
  }
};

std::string describe(const std::vector<int>& radices) {
  std::string out;
  for (const int k : radices) {
    out += (out.empty() ? "" : "x") + std::to_string(k);
  }
  return out.empty() ? "1" : out;
}

terrain::Result<void> checkRadices(const std::vector<int>& radices, int ranks) {
  std::int64_t product = 1;
  for (const int k : radices) {
    if (k < 2) {
      return terrain::fail("radix-k on " + std::to_string(ranks) + " ranks: factor " + std::to_string(k) + " in " +
                           describe(radices) + " (expected factors >= 2)");
    }
    product *= k;
    if (product > ranks) {
      break;
    }
  }
  if (product != ranks || int(radices.size()) > maxRounds) {
    return terrain::fail("radix-k: the factors " + describe(radices) + " do not multiply to the " +
                         std::to_string(ranks) + " ranks (expected at most " + std::to_string(maxRounds) +
                         " factors >= 2 whose product is the rank count)");
  }
  return {};
}

class RadixKCompositor final : public ExchangeCompositor {
public:
  RadixKCompositor(const CompositorOptions& options, std::vector<int> radices)
      : options_(options), given_(std::move(radices)) {}
  std::string_view name() const override { return "radix-k"; }

  // The factorisation used on `ranks` ranks: the one given, else the link model's choice.
  const std::vector<int>& radices(int ranks, int root) const {
    if (!given_.empty() || ranks <= 1) {
      return given_;
    }
    auto& slot = chosen_[{ranks, root}];
    if (slot.empty()) {
      slot = radixKFactors(ranks, root, options_);
    }
    return slot;
  }

  std::vector<Trace> plan(int ranks, int root, const ScheduleModel& model) const override {
    return planWith(radices(ranks, root), ranks, root, model);
  }

  std::vector<Trace> planWith(const std::vector<int>& radices, int ranks, int root, const ScheduleModel& model) const;

protected:
  terrain::Result<terrain::Image> exchange(TimedComm& net, const LocalInput& local, int root) override;

private:
  CompositorOptions options_;
  std::vector<int> given_;
  mutable std::map<std::pair<int, int>, std::vector<int>> chosen_;
};

terrain::Result<terrain::Image> RadixKCompositor::exchange(TimedComm& net, const LocalInput& local, int root) {
  const std::vector<int>& ks = radices(net.size(), root);
  if (auto ok = checkRadices(ks, net.size()); !ok) {
    return terrain::fail(ok.error()); // the same on every rank, before any message
  }
  const Digits digits{ks};
  const int me = net.rank();
  const int w = local.width();
  const int h = local.height();
  Status status = local.status();
  bool anyDepth = local.anyDepth();

  // Round 0 is direct send within the group: this rank's own regions, clipped to each member's band, and an
  // accumulator over only the band it keeps; merged in rank order, its own data in its place.
  const ScreenRect full{0, 0, w, h};
  const int k0 = ks.empty() ? 1 : ks.front();
  const int mine0 = ks.empty() ? 0 : digits.digit(me, 0);
  for (int step = 1; step < k0; ++step) {
    const int i = (mine0 + step) % k0;
    auto bytes = net.cpu(stage::compress, [&] {
      PartialImage part{w, h, {}};
      for (const PixelRegion& r : local.image().regions) {
        if (PixelRegion inBand = clip(r, band(full, k0, i)); !inBand.rect.empty()) {
          part.regions.push_back(std::move(inBand));
        }
      }
      return net.encode(local.status(), local.anyDepth(), part);
    });
    net.post(digits.member(me, 0, i), tagRound, std::move(bytes));
  }
  ScreenRect area = band(full, k0, mine0);
  Accumulator acc = net.cpu(stage::composite, [&] { return Accumulator(area); });
  // Receives member i's block of round j (its data in `area`) and merges it into acc.
  const auto mergeFrom = [&](int j, int i, bool earlier) {
    const int from = digits.member(me, j, i);
    const Contribution c = receiveContribution(net, from, tagRound + j, w, h);
    status.keepFirst(checkInsideArea(c.image, area, from, "radix-k band"));
    status.keepFirst(c.status);
    anyDepth = anyDepth || c.anyDepth;
    net.cpu(stage::composite, [&] {
      for (const PixelRegion& r : c.image.regions) {
        earlier ? mergeEarlier(acc, r) : mergeLater(acc, r);
      }
    });
  };
  for (int i = 0; i < k0; ++i) {
    if (i == mine0) {
      net.cpu(stage::composite, [&] {
        for (const PixelRegion& r : local.image().regions) {
          mergeLater(acc, r); // clips to the band
        }
      });
    } else {
      mergeFrom(0, i, false);
    }
  }
  for (int j = 1; j < int(ks.size()); ++j) {
    const int k = ks[std::size_t(j)];
    const int mine = digits.digit(me, j);
    // To the next members first, so that not every member starts with the same one.
    for (int step = 1; step < k; ++step) {
      const int i = (mine + step) % k;
      auto bytes = net.cpu(stage::compress, [&] {
        PartialImage part{w, h, {}};
        if (const ScreenRect covered = coveredBounds(acc, band(area, k, i)); !covered.empty()) {
          part.regions.push_back(extract(acc, covered));
        }
        return net.encode(status, anyDepth, part);
      });
      net.post(digits.member(me, j, i), tagRound + j, std::move(bytes));
    }
    area = band(area, k, mine);
    // acc holds this rank's block: each merge is next to what it holds, the lower blocks nearest first.
    for (int i = mine - 1; i >= 0; --i) {
      mergeFrom(j, i, true);
    }
    for (int i = mine + 1; i < k; ++i) {
      mergeFrom(j, i, false);
    }
  }

  std::vector<ExpectedPiece> pieces;
  pieces.reserve(std::size_t(net.size()));
  for (int from = 0; from < net.size(); ++from) {
    pieces.push_back({from, digits.piece(from, w, h)});
  }
  return deliverPieces(net, Held{&acc, area, status, anyDepth}, local, root, options_.rootDepth, pieces, tagPiece);
}

std::vector<Trace> RadixKCompositor::planWith(const std::vector<int>& ks, int ranks, int root,
                                              const ScheduleModel& model) const {
  Planner p(ranks, model);
  if (!checkRadices(ks, ranks)) {
    return p.take(); // composite() fails before any event
  }
  const Digits digits{ks};
  const int w = model.width;
  const int h = model.height;
  const double coverage = std::clamp(model.coverage, 0.0, 1.0);
  const bool finalDepth = model.depth && options_.rootDepth;
  // The share of an area a block of `n` ranks covers (sort-last ranges hardly overlap on screen).
  const auto covered = [&](int n) { return std::min(1.0, coverage * double(n)); };
  for (int r = 0; r < ranks; ++r) {
    const ScreenRect full{0, 0, w, h};
    const int k0 = ks.empty() ? 1 : ks.front();
    const int mine0 = ks.empty() ? 0 : digits.digit(r, 0);
    for (int step = 1; step < k0; ++step) {
      const int i = (mine0 + step) % k0;
      p.send(r, digits.member(r, 0, i), tagRound,
             Planner::messageBytes(double(band(full, k0, i).area()) * coverage, model.depth));
    }
    ScreenRect area = band(full, k0, mine0);
    p.clear(r, double(area.area()));
    for (int i = 0; i < k0; ++i) {
      if (i != mine0) {
        p.receive(r, digits.member(r, 0, i), tagRound,
                  Planner::messageBytes(double(area.area()) * coverage, model.depth));
      }
      p.composite(r, double(area.area()) * coverage);
    }
    for (int j = 1; j < int(ks.size()); ++j) {
      const int k = ks[std::size_t(j)];
      const int mine = digits.digit(r, j);
      const double block = covered(digits.stride(j)); // every member stands for as many ranks
      for (int step = 1; step < k; ++step) {
        const int i = (mine + step) % k;
        p.send(r, digits.member(r, j, i), tagRound + j,
               Planner::messageBytes(double(band(area, k, i).area()) * block, true));
      }
      area = band(area, k, mine);
      const auto receiveFrom = [&](int i) {
        p.receive(r, digits.member(r, j, i), tagRound + j, Planner::messageBytes(double(area.area()) * block, true));
        p.composite(r, double(area.area()) * block);
      };
      for (int i = mine - 1; i >= 0; --i) {
        receiveFrom(i);
      }
      for (int i = mine + 1; i < k; ++i) {
        receiveFrom(i);
      }
    }
    if (r != root) {
      p.sendPiece(r, root, tagPiece, double(area.area()), finalDepth);
      continue;
    }
    std::vector<Planner::Piece> pieces;
    pieces.reserve(std::size_t(ranks));
    for (int from = 0; from < ranks; ++from) {
      pieces.push_back({from, double(digits.piece(from, w, h).area())});
    }
    p.assemblePieces(r, double(w) * double(h), pieces, tagPiece, finalDepth);
  }
  return p.take();
}

// Factorisations of n into factors >= 2 (non-increasing, each <= largest).
void multisets(int n, int largest, std::vector<int>& prefix, std::vector<std::vector<int>>& out) {
  if (n == 1) {
    out.push_back(prefix);
    return;
  }
  for (int k = std::min(n, largest); k >= 2; --k) {
    if (n % k == 0) {
      prefix.push_back(k);
      multisets(n / k, k, prefix, out);
      prefix.pop_back();
    }
  }
}

} // namespace

std::vector<std::vector<int>> radixKFactorisations(int ranks) {
  std::vector<std::vector<int>> sorted;
  std::vector<int> prefix;
  if (ranks >= 1) {
    multisets(ranks, ranks, prefix, sorted);
  }
  std::set<std::vector<int>> out;
  for (std::vector<int>& f : sorted) {
    if (f.size() > std::size_t(maxRounds)) {
      continue;
    }
    out.insert(f);                                      // the large factors first
    out.insert(std::vector<int>(f.rbegin(), f.rend())); // the small ones first
  }
  return {out.begin(), out.end()};
}

std::vector<int> radixKFactors(int ranks, int root, const CompositorOptions& options) {
  const RadixKCompositor planner(options, {});
  std::vector<int> best;
  double bestMs = 0;
  for (const std::vector<int>& f : radixKFactorisations(ranks)) {
    const auto replayed = replay(planner.planWith(f, ranks, root, options.model), options.link);
    // Ties to the fewer rounds, then the first in lexicographic order (the set's).
    if (replayed &&
        (best.empty() || replayed->frameMs < bestMs || (replayed->frameMs == bestMs && f.size() < best.size()))) {
      best = f;
      bestMs = replayed->frameMs;
    }
  }
  return best.empty() ? std::vector<int>{ranks} : best; // nothing replayed: one round, direct send
}

std::unique_ptr<Compositor> makeRadixKCompositor(const CompositorOptions& options, std::vector<int> radices) {
  return std::make_unique<RadixKCompositor>(options, std::move(radices));
}

std::string describeRadices(const std::vector<int>& radices) { return describe(radices); }

} // namespace parallel
