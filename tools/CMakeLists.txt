# The three mains: flags wired to the libraries, nothing else.
add_executable(parterra-tile parterra_tile.cpp)
parterra_target(parterra-tile)
target_link_libraries(parterra-tile PRIVATE app_tile)

add_executable(parterra-render parterra_render.cpp)
parterra_target(parterra-render)
target_link_libraries(parterra-render PRIVATE app terrain_offscreen parallel_mpi CLI11::CLI11 nlohmann_json::nlohmann_json)

add_executable(parterra-view parterra_view.cpp)
parterra_target(parterra-view)
target_link_libraries(parterra-view PRIVATE app_view parallel_mpi CLI11::CLI11)

add_executable(parterra-predict parterra_predict.cpp)
parterra_target(parterra-predict)
target_link_libraries(parterra-predict PRIVATE app CLI11::CLI11)
