# The three mains: flags wired to the libraries, nothing else.
add_executable(parterra-tile parterra_tile.cpp)
parterra_target(parterra-tile)
target_link_libraries(parterra-tile PRIVATE datatools CLI11::CLI11)

add_executable(parterra-render parterra_render.cpp)
parterra_target(parterra-render)
target_link_libraries(parterra-render PRIVATE app terrain_offscreen parallel_mpi CLI11::CLI11 nlohmann_json::nlohmann_json)

find_package(glfw3 REQUIRED)
add_executable(parterra-view parterra_view.cpp)
parterra_target(parterra-view)
target_include_directories(parterra-view SYSTEM PRIVATE /usr/include/stb)
# Under mpirun the ranks other than 0 draw offscreen (terrain_offscreen); the
# window's GL still comes through glfwGetProcAddress, never a linked libGL.
target_link_libraries(parterra-view
  PRIVATE app terrain_offscreen parallel_mpi loadbalance glfw CLI11::CLI11 nlohmann_json::nlohmann_json)
