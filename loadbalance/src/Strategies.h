#pragma once
// The strategies behind Balancer.h, one class per file.

#include <loadbalance/Balancer.h>
#include <loadbalance/CostCorrection.h>
#include <loadbalance/FillFit.h>

#include "MinMaxSplit.h"

namespace loadbalance {

class StaticBalancer final : public Balancer {
public:
  explicit StaticBalancer(BalancerOptions options) : options_(options) {}
  std::string_view name() const override { return "static"; }
  std::vector<int> split(const Frame& frame, int ranks) override;

private:
  BalancerOptions options_;
};

class TimeBasedBalancer final : public Balancer {
public:
  explicit TimeBasedBalancer(BalancerOptions options) : options_(options) {}
  std::string_view name() const override { return "time-based"; }
  std::vector<int> split(const Frame& frame, int ranks) override;

private:
  BalancerOptions options_;
};

// The fill weight of lod-aware and cache-aware: the configured one, or,
// with kAutoFill, fitted on every frame's reports.
class FillWeight {
public:
  explicit FillWeight(const BalancerOptions& options) : fixed_(options.fillWeight), fit_(options.fillFallback) {}
  // The weight for `frame` (its reports are added to the fit once: call once per frame).
  double of(const Frame& frame, int ranks);
  double last() const { return last_; }

private:
  double fixed_;
  FillFit fit_;
  double last_ = 0;
};

// What the strategies that price tiles share (lod-aware, cache-aware):
// their options, the fill weight (fixed, or fitted on the run) and the
// correction of each tile's modelled cost by measured draw times.
class TileCostBalancer : public Balancer {
public:
  double fillWeight() const override { return fill_.last(); }

protected:
  explicit TileCostBalancer(BalancerOptions options)
      : options_(options), fill_(options), correction_(options.damping) {}
  BalancerOptions options_;
  FillWeight fill_;
  CostCorrection correction_;
};

class LodAwareBalancer final : public TileCostBalancer {
public:
  explicit LodAwareBalancer(BalancerOptions options) : TileCostBalancer(options) {}
  std::string_view name() const override { return "lod-aware"; }
  std::vector<int> split(const Frame& frame, int ranks) override;
};

class CacheAwareBalancer final : public TileCostBalancer {
public:
  explicit CacheAwareBalancer(BalancerOptions options) : TileCostBalancer(options) {}
  std::string_view name() const override { return "cache-aware"; }
  bool needsResidency() const override { return true; }
  std::vector<int> split(const Frame& frame, int ranks) override;

private:
  std::vector<double> msPerTriangle_; // per rank, damped; 0: not measured yet
  std::vector<double> msPerFetch_;    // per rank: fetch wait per tile loaded, damped; 0: not measured yet
  // Per rank, this frame's sums over its parts' tiles (kept for their
  // storage): the fetch ms of the tiles it does not hold, of all, and the
  // bytes of those it does not hold; and the tile count.
  std::vector<Overlap> missing_, all_, unheld_;
  Overlap count_;
};

} // namespace loadbalance
