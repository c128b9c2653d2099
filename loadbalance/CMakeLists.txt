# loadbalance: the balancing strategies (pure: no MPI, no GL), one per file.
add_library(loadbalance
  src/Balancers.cpp
  src/CacheAwareBalancer.cpp
  src/CostCorrection.cpp
  src/FillFit.cpp
  src/FillShares.cpp
  src/LodAwareBalancer.cpp
  src/MinMaxSplit.cpp
  src/RenderingSet.cpp
  src/Simulator.cpp
  src/Splits.cpp
  src/StaticBalancer.cpp
  src/TimeBasedBalancer.cpp)
add_library(parterra::loadbalance ALIAS loadbalance)
parterra_target(loadbalance)
parterra_public_headers(loadbalance)
target_link_libraries(loadbalance PUBLIC terrain)
