# parallel: the pure core (no mpi.h, no GL) and parallel_mpi, its MPI adapter.
add_library(parallel
  src/BinarySwapCompositor.cpp
  src/Compositing.cpp
  src/Compositor.cpp
  src/Decomposition.cpp
  src/DirectSendCompositor.cpp
  src/InProcessCluster.cpp
  src/LinkModel.cpp
  src/PixelRegion.cpp
  src/SerialCompositor.cpp
  src/Trace.cpp)
add_library(parterra::parallel ALIAS parallel)
parterra_target(parallel)
target_include_directories(parallel PUBLIC include)
target_link_libraries(parallel PUBLIC terrain PRIVATE Threads::Threads)

add_library(parallel_mpi src/MpiCommunicator.cpp)
add_library(parterra::parallel_mpi ALIAS parallel_mpi)
parterra_target(parallel_mpi)
target_link_libraries(parallel_mpi PUBLIC parallel PRIVATE MPI::MPI_CXX)

# The run configuration (TOML) every tool and the frame loop share.
target_sources(parallel PRIVATE src/RunConfig.cpp)
target_compile_definitions(parallel PRIVATE TOML_EXCEPTIONS=1)

# parallel_render: the distributed frame loop over the GL renderer (GL
# through terrain_gl's entry-point table; no mpi.h: it holds a Communicator).
add_library(parallel_render src/render/ParallelRenderer.cpp src/render/ParallelFlight.cpp)
add_library(parterra::parallel_render ALIAS parallel_render)
parterra_target(parallel_render)
target_link_libraries(parallel_render PUBLIC parallel terrain_gl PRIVATE nlohmann_json::nlohmann_json)
