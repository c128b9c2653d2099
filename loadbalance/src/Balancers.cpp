#include "Strategies.h"

#include <array>

namespace loadbalance {

namespace {

constexpr std::array<std::string_view, 4> kNames{"static", "time-based", "lod-aware", "cache-aware"};
constexpr std::array<std::string_view, 2> kFills{"footprint", "fragments"};

std::string listed(std::span<const std::string_view> names) {
  std::string valid;
  for (const std::string_view n : names) {
    valid += (valid.empty() ? "" : ", ") + std::string(n);
  }
  return valid;
}

} // namespace

std::span<const std::string_view> balancerNames() { return kNames; }

std::string_view balancerName(BalancerId id) { return kNames[std::size_t(id)]; }

terrain::Result<BalancerId> parseBalancer(std::string_view name) {
  for (std::size_t i = 0; i < kNames.size(); ++i) {
    if (kNames[i] == name) {
      return BalancerId(i);
    }
  }
  return terrain::fail("unknown balancer '" + std::string(name) + "' (expected one of: " + listed(kNames) + ")");
}

bool costsTiles(BalancerId id) { return id == BalancerId::lodAware || id == BalancerId::cacheAware; }

std::unique_ptr<Balancer> makeBalancer(BalancerId id, BalancerOptions options) {
  switch (id) {
  case BalancerId::staticSplit: return std::make_unique<StaticBalancer>(options);
  case BalancerId::timeBased: return std::make_unique<TimeBasedBalancer>(options);
  case BalancerId::lodAware: return std::make_unique<LodAwareBalancer>(options);
  case BalancerId::cacheAware: return std::make_unique<CacheAwareBalancer>(options);
  }
  return nullptr; // not reached: every id is above
}

terrain::Result<std::unique_ptr<Balancer>> makeBalancer(std::string_view name, BalancerOptions options) {
  auto id = parseBalancer(name);
  if (!id) {
    return terrain::fail(id.error());
  }
  return makeBalancer(*id, options);
}

std::span<const std::string_view> fillNames() { return kFills; }

terrain::Result<FillMeasure> parseFill(std::string_view name) {
  for (std::size_t i = 0; i < kFills.size(); ++i) {
    if (kFills[i] == name) {
      return FillMeasure(i);
    }
  }
  return terrain::fail("unknown fill '" + std::string(name) + "' (expected one of: " + listed(kFills) + ")");
}

} // namespace loadbalance
