#pragma once
// The strategies behind Balancer.h, one class per file.

#include <loadbalance/Balancer.h>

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

class LodAwareBalancer final : public Balancer {
public:
  explicit LodAwareBalancer(BalancerOptions options) : options_(options) {}
  std::string_view name() const override { return "lod-aware"; }
  std::vector<int> split(const Frame& frame, int ranks) override;

private:
  BalancerOptions options_;
};

class CacheAwareBalancer final : public Balancer {
public:
  explicit CacheAwareBalancer(BalancerOptions options) : options_(options) {}
  std::string_view name() const override { return "cache-aware"; }
  std::vector<int> split(const Frame& frame, int ranks) override;

private:
  BalancerOptions options_;
  std::vector<double> msPerTriangle_; // per rank, damped; 0: not measured yet
  std::vector<double> msPerFetch_;    // per rank: fetch wait per tile loaded, damped; 0: not measured yet
};

} // namespace loadbalance
