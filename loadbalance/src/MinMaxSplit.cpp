#include "MinMaxSplit.h"

#include <algorithm>
#include <cmath>
#include <deque>
#include <limits>

namespace loadbalance {

void Overlap::assign(const Frame& frame, const std::function<double(const Tile&)>& value) {
  const int length = std::max(frame.length, 0);
  // Each tile's value where it begins, less where it ends, then summed:
  // covering_ as a running sum of those steps, beginsHere_ of the begins.
  covering_.assign(std::size_t(length) + 1, 0.0);
  beginsHere_.assign(std::size_t(length) + 2, 0.0);
  for (const Tile& t : frame.tiles) {
    const int b = std::clamp(t.begin, 0, length), e = std::clamp(t.end, 0, length);
    const double v = e > b ? value(t) : 0.0;
    if (v > 0) {
      covering_[std::size_t(b)] += v;
      covering_[std::size_t(e)] -= v;
      beginsHere_[std::size_t(b) + 1] += v;
    }
  }
  double cover = 0;
  for (int u = 0; u <= length; ++u) {
    cover += covering_[std::size_t(u)];
    covering_[std::size_t(u)] = std::max(0.0, cover);
    beginsHere_[std::size_t(u) + 1] += beginsHere_[std::size_t(u)];
  }
}

double Overlap::of(int a, int b) const {
  return b <= a ? 0.0 : covering_[std::size_t(a)] + beginsHere_[std::size_t(b)] - beginsHere_[std::size_t(a) + 1];
}

double wholeShareOf(const Frame& frame, double wholeShare) {
  return !frame.columns ? 0.0 : std::isfinite(wholeShare) ? std::clamp(wholeShare, 0.0, 1.0) : 1.0;
}

DrawCost::DrawCost(const Frame& frame, double wholeShare, double fillWeight)
    : wholeShare_(wholeShareOf(frame, wholeShare)),
      spread_(cumulativeCost(frame,
                             [&](const Tile& t) {
                               const double fill = std::isfinite(fillWeight) ? std::max(fillWeight, 0.0) : 0.0;
                               return (1 - wholeShare_) * std::max(t.triangles, 0.0) + fill * std::max(t.pixels, 0.0);
                             })),
      whole_(frame, [](const Tile& t) { return std::max(t.triangles, 0.0); }) {}

double DrawCost::of(int a, int b) const {
  if (b <= a) {
    return 0;
  }
  return wholeShare_ * whole_.of(a, b) + (spread_[std::size_t(b)] - spread_[std::size_t(a)]);
}

namespace {

// Each bound in turn moves to where its two parts cost most evenly, pass
// after pass, which never raises the larger of the two; accept(k, from,
// to) may refuse bound k's move.
void evenOut(std::vector<int>& bounds, int least, const std::function<double(int, int, int)>& cost,
             const std::function<bool(int, int, int)>& accept) {
  const int ranks = int(bounds.size()) - 1;
  for (int pass = 0; pass < 4 * ranks; ++pass) {
    bool moved = false;
    for (int k = 1; k < ranks; ++k) {
      const int a = bounds[std::size_t(k) - 1], c = bounds[std::size_t(k) + 1];
      // The first b (each part at least `least` wide) where the left part costs at least the right.
      const int lowest = a + least, highest = c - least;
      if (lowest > highest) {
        continue;
      }
      int b = lowest, top = highest;
      while (b < top) {
        const int mid = b + (top - b) / 2;
        if (cost(k - 1, a, mid) >= cost(k, mid, c)) {
          top = mid;
        } else {
          b = mid + 1;
        }
      }
      // It or the bound before it: whichever leaves the larger part less, then the parts nearer even.
      auto larger = [&](int x) { return std::max(cost(k - 1, a, x), cost(k, x, c)); };
      auto gap = [&](int x) { return std::abs(cost(k - 1, a, x) - cost(k, x, c)); };
      if (b > lowest && (larger(b - 1) < larger(b) || (larger(b - 1) == larger(b) && gap(b - 1) < gap(b)))) {
        --b;
      }
      const int now = bounds[std::size_t(k)];
      if (b != now && (larger(b) < larger(now) || (larger(b) == larger(now) && gap(b) < gap(now))) &&
          accept(k, now, b)) {
        bounds[std::size_t(k)] = b;
        moved = true;
      }
    }
    if (!moved) {
      break;
    }
  }
}

// The exact test behind minMaxBounds, whether a largest cost `limit` can
// be met, and the greedy splits that bound it; finishes(k, a) holds the
// last exact test's answer for rank k starting at unit a.
class MinMaxSearch {
public:
  MinMaxSearch(int length, int ranks, int least, const std::function<double(int, int, int)>& cost)
      : length_(length), ranks_(ranks), least_(least), cost_(cost), row_(std::size_t(length) + 1),
        finish_((std::size_t(ranks) + 1) * row_), count_(row_ + 1), first_(std::size_t(ranks) + 1),
        last_(std::size_t(ranks) + 1), ends_(std::size_t(ranks) + 1) {}

  // finish[k * (length + 1) + a]: ranks k .. ranks - 1 can take units
  // [a, length) in parts at least `least` wide, each costing at most
  // `limit`. From the last rank back: rank k from a can end anywhere in
  // [a + least, f(a)], f(a) the furthest within the limit, which never
  // falls as a grows (a part's cost does not rise as it starts later), so
  // one sweep of a with a pointer finds every f(a). Exact also where a
  // rank must take `least` units, which "each rank in turn as much as
  // fits" is not. Only the starts a split within the limit can have are
  // swept: rank k's start lies in [first[k], last[k]], last from "each
  // rank in turn as much as fits, at least `least`" (no split's bound k
  // lies beyond it) and first from the same from the last rank back (none
  // lies before it); near the least limit these windows are narrow.
  bool feasible(double limit) {
    std::fill(finish_.begin(), finish_.end(), 0);
    greedy(limit, least_, last_);
    first_[std::size_t(ranks_)] = length_;
    for (int k = ranks_ - 1; k >= 0; --k) {
      const int to = first_[std::size_t(k) + 1], fewest = least_ * k;
      first_[std::size_t(k)] = std::max(fewest, earliest(k, to, fewest, std::max(to - least_, fewest), limit));
    }
    for (int k = 0; k <= ranks_; ++k) {
      if (first_[std::size_t(k)] > last_[std::size_t(k)]) {
        return false;
      }
    }
    finish_[std::size_t(ranks_) * row_ + std::size_t(length_)] = 1;
    for (int k = ranks_ - 1; k >= 0; --k) {
      markFinishes(k, limit);
    }
    return finishes(0, 0);
  }

  // "Each rank in turn all that fits" (a rank taking at least `least`
  // units and leaving the others theirs when `narrow`): a T it meets can
  // be met. Without the widths (narrow false) it is exact for the parts
  // without them, so its least T is a lower bound; with them, unless a
  // rank is forced to take `least` units, exact. Both are cheap, so the
  // exact test only checks the narrow greedy's T, bisecting down to the
  // lower bound when a better split exists.
  bool greedyMeets(double limit, bool narrow) {
    greedy(limit, narrow ? least_ : 0, ends_);
    for (int k = 0; k < ranks_; ++k) {
      const int from = ends_[std::size_t(k)], to = k + 1 == ranks_ ? length_ : ends_[std::size_t(k) + 1];
      if (cost_(k, from, to) > limit) {
        return false;
      }
    }
    return true;
  }

  // Whether ranks k .. ranks - 1 can finish from unit a (the last feasible test).
  bool finishes(int k, int a) const { return finish_[std::size_t(k) * row_ + std::size_t(a)] != 0; }

private:
  // The furthest end in [lowest, highest] of rank k's part from `from`
  // within `limit` (cost does not fall as the end grows), or lowest.
  int furthest(int k, int from, int lowest, int highest, double limit) const {
    while (lowest < highest) {
      const int mid = lowest + (highest - lowest + 1) / 2;
      if (cost_(k, from, mid) <= limit) {
        lowest = mid;
      } else {
        highest = mid - 1;
      }
    }
    return lowest;
  }

  // The earliest start in [lowest, highest] of rank k's part to `to`
  // within `limit` (cost does not rise as the start grows), or highest.
  int earliest(int k, int to, int lowest, int highest, double limit) const {
    while (lowest < highest) {
      const int mid = lowest + (highest - lowest) / 2;
      if (cost_(k, mid, to) <= limit) {
        highest = mid;
      } else {
        lowest = mid + 1;
      }
    }
    return highest;
  }

  // "Each rank in turn as much as fits", each taking at least `width`
  // units and leaving the others theirs: rank k's end in ends[k + 1]
  // (ends[0] = 0). No split within `limit` and `width` ends a rank's part
  // beyond it.
  void greedy(double limit, int width, std::vector<int>& ends) const {
    ends[0] = 0;
    for (int k = 0; k < ranks_; ++k) {
      const int most = length_ - width * (ranks_ - 1 - k), from = ends[std::size_t(k)];
      ends[std::size_t(k) + 1] = furthest(k, from, std::min(from + width, most), most, limit);
    }
  }

  // finish for rank k's starts in [first[k], last[k]], from rank k + 1's.
  void markFinishes(int k, double limit) {
    // count[u + 1 - lo]: the starts of rank k + 1 in [lo, u] it can finish from.
    const int lo = first_[std::size_t(k) + 1], hi = last_[std::size_t(k) + 1];
    for (int u = lo; u <= hi; ++u) {
      count_[std::size_t(u - lo) + 1] = count_[std::size_t(u - lo)] + (finishes(k + 1, u) ? 1 : 0);
    }
    for (int from = first_[std::size_t(k)], e = 0; from <= last_[std::size_t(k)] && from + least_ <= length_; ++from) {
      const int nearest = from + least_;
      e = std::max(e, nearest);
      if (cost_(k, from, nearest) > limit) {
        continue;
      }
      while (e < hi && cost_(k, from, e + 1) <= limit) {
        ++e;
      }
      const int a = std::max(nearest, lo), b = std::min(e, hi);
      finish_[std::size_t(k) * row_ + std::size_t(from)] =
          b >= a && count_[std::size_t(b - lo) + 1] - count_[std::size_t(a - lo)] > 0;
    }
  }

  int length_, ranks_, least_;
  const std::function<double(int, int, int)>& cost_;
  std::size_t row_;
  std::vector<char> finish_;
  std::vector<int> count_, first_, last_, ends_;
};

// The least `top` in [lo, top] that `meets`, to within 1e-6 of it (48 halvings at most).
double bisect(double lo, double top, const std::function<bool(double)>& meets) {
  for (int i = 0; i < 48 && top - lo > 1e-6 * top; ++i) {
    const double mid = 0.5 * (lo + top);
    (meets(mid) ? top : lo) = mid;
  }
  return top;
}

// The least largest cost of a split: the greedy's lower bound, the narrow
// greedy's T, and the exact test between them.
double leastLargestCost(MinMaxSearch& search, int length, int ranks, const std::function<double(int, int, int)>& cost) {
  double hi = 0;
  for (int k = 0; k < ranks; ++k) {
    hi = std::max(hi, cost(k, 0, length));
  }
  const double bound = bisect(0, hi, [&](double t) { return search.greedyMeets(t, false); });
  if (!search.greedyMeets(bound, true)) {
    hi = bisect(bound, hi, [&](double t) { return search.greedyMeets(t, true); });
    if (search.feasible(hi * (1 - 1e-6))) {
      hi = bisect(bound, hi, [&](double t) { return search.feasible(t); });
    }
  } else {
    hi = bound;
  }
  return hi;
}

// Any split within the least largest cost would do; one that gave each
// rank in turn all that fits would leave the last ranks little when one
// part must cost it anyway (a tile that cannot be split). So each rank in
// turn takes, among the bounds from which the others can still finish
// within `limit` (search's last feasible test), the one nearest an even
// share of what is left.
std::vector<int> evenShares(const MinMaxSearch& search, int length, int ranks, int least, double limit,
                            const std::function<double(int, int, int)>& cost) {
  std::vector<int> bounds{0};
  for (int k = 0, from = 0; k + 1 < ranks; ++k) {
    const double even = cost(k, from, length) / double(ranks - k);
    int best = -1;
    for (int e = from + least; e <= length && cost(k, from, e) <= limit; ++e) {
      if (search.finishes(k + 1, e) &&
          (best < 0 || std::abs(cost(k, from, e) - even) < std::abs(cost(k, from, best) - even))) {
        best = e;
      }
    }
    from = best >= 0 ? best : std::min(from + least, length); // best exists: the others can finish from `from`
    bounds.push_back(from);
  }
  bounds.push_back(length);
  return bounds;
}

} // namespace

std::vector<int> minMaxBounds(int length, int ranks, int least, const std::function<double(int, int, int)>& cost) {
  least = std::max(least, 0);
  if (least * ranks > length) { // parts `least` wide do not fit in `length`: equal parts
    return equalBounds(length, ranks);
  }
  MinMaxSearch search(length, ranks, least, cost);
  const double hi = leastLargestCost(search, length, ranks, cost);
  // hi is the least largest cost. Each rank in turn takes the bound nearest
  // an even share of what is left (evenShares); then the bounds even out
  // (evenOut). The largest cost stays hi, and the other parts even out
  // around it.
  const double limit = hi * (1 + 1e-9);
  search.feasible(limit);
  std::vector<int> bounds = evenShares(search, length, ranks, least, limit, cost);
  evenOut(bounds, least, cost, [](int, int, int) { return true; });
  return bounds;
}

std::vector<int> leastFetchBounds(int length, int ranks, int least, double limit,
                                  const std::function<double(int, int, int)>& cost, const std::vector<Overlap>& fetch) {
  length = std::max(length, 0);
  least = std::max(least, 0);
  if (ranks < 1 || fetch.size() != std::size_t(ranks)) {
    return {};
  }
  // best[a]: the least fetch sum of ranks 0 .. k - 1 over units [0, a).
  // Rank k's part [a, b) fetches head(a) + tail(b), so the best start for
  // an end b is the least best[a] + head(a) over the starts within limit
  // (a >= lo(b), which never falls as b grows) and at least `least` before
  // b: a window sliding right, whose least a deque of rising values keeps.
  constexpr double none = std::numeric_limits<double>::infinity();
  const int narrowest = std::max(least, 1); // an empty part (least 0) fetches nothing: taken apart
  std::vector<double> best(std::size_t(length) + 1, none), next(best.size());
  best[0] = 0;
  std::vector<std::vector<int>> start(std::size_t(ranks), std::vector<int>(best.size(), -1));
  std::deque<int> window;
  for (int k = 0; k < ranks; ++k) {
    const Overlap& f = fetch[std::size_t(k)];
    auto value = [&](int a) { return best[std::size_t(a)] + f.head(a); };
    std::fill(next.begin(), next.end(), none);
    window.clear();
    std::vector<int>& from = start[std::size_t(k)];
    for (int b = 0, lo = 0; b <= length; ++b) {
      if (least == 0 && best[std::size_t(b)] < none) {
        next[std::size_t(b)] = best[std::size_t(b)];
        from[std::size_t(b)] = b;
      }
      const int a = b - narrowest;
      if (a >= 0 && best[std::size_t(a)] < none) {
        while (!window.empty() && value(window.back()) >= value(a)) {
          window.pop_back();
        }
        window.push_back(a);
      }
      while (lo <= b - narrowest && cost(k, lo, b) > limit) {
        ++lo;
      }
      while (!window.empty() && window.front() < lo) {
        window.pop_front();
      }
      if (!window.empty() && value(window.front()) + f.tail(b) < next[std::size_t(b)]) {
        next[std::size_t(b)] = value(window.front()) + f.tail(b);
        from[std::size_t(b)] = window.front();
      }
    }
    best.swap(next);
  }
  if (!(best[std::size_t(length)] < none)) {
    return {};
  }
  std::vector<int> bounds(std::size_t(ranks) + 1, length);
  for (int k = ranks - 1; k >= 0; --k) {
    bounds[std::size_t(k)] = start[std::size_t(k)][std::size_t(bounds[std::size_t(k) + 1])];
  }
  // Ties: a bound moves toward even costs where its two parts fetch no more.
  auto pair = [&](int k, int b) {
    return fetch[std::size_t(k) - 1].of(bounds[std::size_t(k) - 1], b) +
           fetch[std::size_t(k)].of(b, bounds[std::size_t(k) + 1]);
  };
  evenOut(bounds, least, cost, [&](int k, int now, int to) {
    const double before = pair(k, now);
    return pair(k, to) <= before + 1e-9 * (1 + std::abs(before));
  });
  return bounds;
}

} // namespace loadbalance
