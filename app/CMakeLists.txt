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
parterra_public_headers(app)
target_link_libraries(app PUBLIC parallel_render parallel_model terrain_offscreen loadbalance app_version CLI11::CLI11 PRIVATE nlohmann_json::nlohmann_json)
target_compile_definitions(app PRIVATE TOML_EXCEPTIONS=1)

# --version: the project's version and the commit, regenerated at every
# build (cmake/GitCommit.cmake writes the header only when it changed).
set(git_commit_h ${CMAKE_CURRENT_BINARY_DIR}/generated/parterra/GitCommit.h)
add_custom_target(parterra_git_commit
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DOUT=${git_commit_h}
          -P ${PROJECT_SOURCE_DIR}/cmake/GitCommit.cmake
  BYPRODUCTS ${git_commit_h}
  COMMENT "Reading the git commit" VERBATIM)
add_library(app_version src/Version.cpp ${git_commit_h})
add_library(parterra::app_version ALIAS app_version)
parterra_target(app_version)
add_dependencies(app_version parterra_git_commit)
parterra_public_headers(app_version)
target_include_directories(app_version PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated)
target_compile_definitions(app_version PRIVATE PARTERRA_VERSION="${PROJECT_VERSION}")
target_link_libraries(app_version PUBLIC terrain)

# parterra-tile's subcommands: the tiler and the store tools, no GL.
add_library(app_tile src/TileCommands.cpp)
add_library(parterra::app_tile ALIAS app_tile)
parterra_target(app_tile)
parterra_public_headers(app_tile)
target_link_libraries(app_tile PUBLIC datatools app_version CLI11::CLI11)

# parterra-view's session: its flags, the window (GLFW), the overlay.
find_package(glfw3 REQUIRED)
add_library(app_view src/view/Ground.cpp src/view/Navigator.cpp src/view/Overlay.cpp src/view/OverlayLayout.cpp
                     src/view/ViewFlags.cpp
                     src/view/Viewer.cpp)
add_library(parterra::app_view ALIAS app_view)
parterra_target(app_view)
parterra_public_headers(app_view)
target_include_directories(app_view SYSTEM PRIVATE /usr/include/stb)
# Under mpirun the ranks other than 0 draw offscreen (terrain_offscreen); the
# window's GL still comes through glfwGetProcAddress, never a linked libGL.
target_link_libraries(app_view PUBLIC app PRIVATE glfw)
