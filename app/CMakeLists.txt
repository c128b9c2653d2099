# app: what the tools share, and the only library that knows every other:
# the run configuration and its flags, the frame loop for one rank and N,
# the statistics writer.
add_library(app
  src/Experiments.cpp
  src/FrameLoop.cpp
  src/RankColours.cpp
  src/Run.cpp
  src/RunConfig.cpp
  src/RunFlags.cpp
  src/Tool.cpp)
add_library(parterra::app ALIAS app)
parterra_target(app)
target_include_directories(app PUBLIC include)
target_link_libraries(app PUBLIC parallel_render terrain_offscreen loadbalance CLI11::CLI11 PRIVATE nlohmann_json::nlohmann_json)
target_compile_definitions(app PRIVATE TOML_EXCEPTIONS=1)
