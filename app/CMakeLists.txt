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
  src/Scaling.cpp
  src/Tool.cpp)
add_library(parterra::app ALIAS app)
parterra_target(app)
target_include_directories(app PUBLIC include)
target_link_libraries(app PUBLIC parallel_render parallel_model terrain_offscreen loadbalance CLI11::CLI11 PRIVATE nlohmann_json::nlohmann_json)
target_compile_definitions(app PRIVATE TOML_EXCEPTIONS=1)

# parterra-tile's subcommands: the tiler and the store tools, no GL.
add_library(app_tile src/TileCommands.cpp)
add_library(parterra::app_tile ALIAS app_tile)
parterra_target(app_tile)
target_include_directories(app_tile PUBLIC include)
target_link_libraries(app_tile PUBLIC datatools CLI11::CLI11)

# parterra-view's session: its flags, the window (GLFW), the overlay.
find_package(glfw3 REQUIRED)
add_library(app_view src/view/Overlay.cpp src/view/ViewFlags.cpp src/view/Viewer.cpp)
add_library(parterra::app_view ALIAS app_view)
parterra_target(app_view)
target_include_directories(app_view PUBLIC include)
target_include_directories(app_view SYSTEM PRIVATE /usr/include/stb)
# Under mpirun the ranks other than 0 draw offscreen (terrain_offscreen); the
# window's GL still comes through glfwGetProcAddress, never a linked libGL.
target_link_libraries(app_view PUBLIC app PRIVATE glfw)
