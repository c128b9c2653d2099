#include <loadbalance/CostCorrection.h>

#include "MinMaxSplit.h"

#include <terrain/TileGrid.h>

#include <algorithm>
#include <cmath>

namespace loadbalance {

CostCorrection::CostCorrection(double damping)
    : damping_(std::isfinite(damping) ? std::clamp(damping, 0.0, 1.0) : 0.5) {}

double CostCorrection::tileLog(std::uint64_t key) const {
  terrain::TileKey k = terrain::TileKey::fromCode(key); // every code is a key's (the simulator's are level 0)
  for (int up = 0; up <= 4; ++up) {
    if (const auto it = tiles_.find(k.code()); it != tiles_.end()) {
      return it->second;
    }
    if (k.level == 0) {
      break;
    }
    k = terrain::TileKey{k.level - 1, k.x / 2, k.y / 2};
  }
  return 0.0;
}

double CostCorrection::tileFactor(std::uint64_t key) const { return std::exp(tileLog(key)); }

double CostCorrection::columnFactor(int column) const {
  return column >= 0 && std::size_t(column) < columns_.size() ? std::exp(columns_[std::size_t(column)]) : 1.0;
}

Frame CostCorrection::corrected(const Frame& frame) const {
  Frame out; // the axis and the tiles: the reports (and their residency lists) are not copied
  out.length = frame.length;
  out.columns = frame.columns;
  out.tiles = frame.tiles;
  out.bounds = frame.bounds;
  out.fetch = frame.fetch;
  if (frame.columns) {
    if (columns_.size() != std::size_t(std::max(frame.length, 0))) {
      return out; // another viewport: nothing measured for it
    }
    std::vector<double> sum(columns_.size() + 1, 0.0); // running sum of the columns' logs
    for (std::size_t c = 0; c < columns_.size(); ++c) {
      sum[c + 1] = sum[c] + columns_[c];
    }
    for (Tile& t : out.tiles) {
      const int b = std::clamp(t.begin, 0, frame.length), e = std::clamp(t.end, 0, frame.length);
      if (e > b) {
        const double f = std::exp((sum[std::size_t(e)] - sum[std::size_t(b)]) / double(e - b));
        t.triangles *= f;
        t.pixels *= f;
      }
    }
    return out;
  }
  if (!tiles_.empty()) {
    for (Tile& t : out.tiles) {
      const double f = tileFactor(t.key);
      t.triangles *= f;
      t.pixels *= f;
    }
  }
  return out;
}

void CostCorrection::remember(const Frame& frame, const std::vector<int>& bounds, std::vector<Part> parts,
                              std::vector<double> rates) {
  pending_ = Pending{frame.columns, std::max(frame.length, 0), bounds, std::move(parts), std::move(rates)};
}

std::vector<double> CostCorrection::predicted() const {
  std::vector<double> out;
  out.reserve(pending_.parts.size());
  for (const Part& p : pending_.parts) {
    out.push_back(p.predicted);
  }
  return out;
}

void CostCorrection::learn(const std::vector<RankReport>& reports) {
  Pending last = std::move(pending_);
  pending_ = Pending{};
  const std::vector<Part>& parts = last.parts;
  const std::vector<double>& rates = last.rates;
  if (parts.empty() || parts.size() != reports.size() || last.bounds.size() != parts.size() + 1 ||
      (!rates.empty() && rates.size() != parts.size())) {
    return;
  }
  // Each rank's measured over predicted time, in logs (so that no finite
  // figure a rank can send overflows), and the frame's: their mean weighted
  // by the parts' predicted costs, so that what the tiles learn, weighted by
  // their costs, sums to nothing over the frame (before the clamps) and the
  // factors do not drift as a whole.
  std::vector<double> logRatio(parts.size(), 0.0);
  std::vector<char> usable(parts.size(), 0);
  double weighted = 0, weight = 0;
  for (std::size_t k = 0; k < parts.size(); ++k) {
    const double ms = reports[k].drawMs;
    const double rate = rates.empty() ? 1.0 : rates[k];
    const double expected = parts[k].predicted;
    if (std::isfinite(ms) && ms > 0 && std::isfinite(rate) && rate > 0 && std::isfinite(expected) && expected > 0) {
      logRatio[k] = std::log(ms) - std::log(rate) - std::log(expected);
      if (std::isfinite(logRatio[k])) {
        usable[k] = 1;
        weighted += expected * logRatio[k];
        weight += expected;
      }
    }
  }
  if (std::count(usable.begin(), usable.end(), char{1}) < 2 || !(weight > 0) || !std::isfinite(weighted / weight)) {
    return;
  }
  const double frame = weighted / weight;
  const double most = std::log(kMaxRatio);
  std::vector<double> learnt(parts.size(), 0.0); // per rank: the log its part moves by
  for (std::size_t k = 0; k < parts.size(); ++k) {
    if (usable[k] != 0) {
      learnt[k] = (1 - damping_) * std::clamp(logRatio[k] - frame, -most, most);
    }
  }
  const double limit = std::log(kMaxFactor);
  if (last.columns) {
    if (columns_.size() != std::size_t(last.length)) {
      columns_.assign(std::size_t(last.length), 0.0);
    }
    for (std::size_t k = 0; k < parts.size(); ++k) {
      const int b = std::clamp(last.bounds[k], 0, last.length), e = std::clamp(last.bounds[k + 1], 0, last.length);
      for (int c = b; c < e; ++c) {
        double& v = columns_[std::size_t(c)];
        v = std::clamp(v + learnt[k], -limit, limit);
      }
    }
    return;
  }
  // Per tile: the cost-weighted mean over the ranks that drew it (one, in sort-last).
  struct Sum {
    double weighted = 0, weight = 0;
  };
  std::unordered_map<std::uint64_t, Sum> sums;
  for (std::size_t k = 0; k < parts.size(); ++k) {
    const Part& p = parts[k];
    for (std::size_t i = 0; i < p.keys.size() && i < p.costs.size(); ++i) {
      if (usable[k] != 0 && std::isfinite(p.costs[i]) && p.costs[i] > 0) {
        Sum& s = sums[p.keys[i]];
        s.weighted += p.costs[i] * learnt[k];
        s.weight += p.costs[i];
      }
    }
  }
  std::unordered_map<std::uint64_t, double> now; // from the factors before this frame's
  for (const auto& [key, s] : sums) {
    const double moved = s.weighted / s.weight;
    if (std::isfinite(moved)) {
      now[key] = std::clamp(tileLog(key) + moved, -limit, limit);
    }
  }
  if (tiles_.size() + now.size() > kMaxTiles) {
    tiles_.clear();
  }
  for (const auto& [key, v] : now) {
    tiles_[key] = v;
  }
}

std::vector<CostCorrection::Part> partsOf(const Frame& frame, const std::vector<int>& bounds, double wholeShare,
                                          double fillWeight) {
  std::vector<CostCorrection::Part> parts(bounds.empty() ? 0 : bounds.size() - 1);
  const double whole = wholeShareOf(frame, wholeShare); // DrawCost's rule
  const double fill = std::isfinite(fillWeight) ? std::max(fillWeight, 0.0) : 0.0;
  for (const Tile& t : frame.tiles) {
    const int b = std::clamp(t.begin, 0, std::max(frame.length, 0)),
              e = std::clamp(t.end, 0, std::max(frame.length, 0));
    if (e <= b) {
      continue;
    }
    const double triangles = std::max(t.triangles, 0.0), pixels = std::max(t.pixels, 0.0);
    const double spread = ((1 - whole) * triangles + fill * pixels) / double(e - b);
    for (std::size_t k = 0; k < parts.size(); ++k) {
      const int overlap = std::min(e, bounds[k + 1]) - std::max(b, bounds[k]);
      if (overlap <= 0) {
        continue;
      }
      const double cost = whole * triangles + spread * overlap;
      if (cost > 0) {
        parts[k].keys.push_back(t.key);
        parts[k].costs.push_back(cost);
        parts[k].predicted += cost;
      }
    }
  }
  return parts;
}

} // namespace loadbalance
