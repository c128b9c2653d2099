#include "Strategies.h"

#include <array>

namespace loadbalance {

namespace {
constexpr std::array<std::string_view, 4> kNames{"static", "time-based", "lod-aware", "cache-aware"};
} // namespace

std::span<const std::string_view> balancerNames() { return kNames; }

terrain::Result<std::unique_ptr<Balancer>> makeBalancer(std::string_view name, BalancerOptions options) {
  std::unique_ptr<Balancer> b;
  if (name == "static") {
    b = std::make_unique<StaticBalancer>(options);
  } else if (name == "time-based") {
    b = std::make_unique<TimeBasedBalancer>(options);
  } else if (name == "lod-aware") {
    b = std::make_unique<LodAwareBalancer>(options);
  } else if (name == "cache-aware") {
    b = std::make_unique<CacheAwareBalancer>(options);
  } else {
    std::string valid;
    for (const std::string_view n : kNames) {
      valid += (valid.empty() ? "" : ", ") + std::string(n);
    }
    return terrain::fail("unknown balancer '" + std::string(name) + "' (expected one of: " + valid + ")");
  }
  return b;
}

} // namespace loadbalance
