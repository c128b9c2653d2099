# parallel: the pure core (no mpi.h, no GL) and parallel_mpi, its MPI adapter.
add_library(parallel
  src/BinarySwapCompositor.cpp
  src/CodecChooser.cpp
  src/Compositing.cpp
  src/Compositor.cpp
  src/Decomposition.cpp
  src/DirectSendCompositor.cpp
  src/InProcessCluster.cpp
  src/LinkModel.cpp
  src/Mode.cpp
  src/PixelRegion.cpp
  src/RadixKCompositor.cpp
  src/RankChecks.cpp
  src/RankGroup.cpp
  src/Roi.cpp
  src/SerialCompositor.cpp
  src/Trace.cpp)
add_library(parterra::parallel ALIAS parallel)
parterra_target(parallel)
parterra_public_headers(parallel)
target_link_libraries(parallel PUBLIC terrain PRIVATE Threads::Threads)

# The image codecs of the pixel regions (Codec.h), one per file.
target_sources(parallel PRIVATE
  src/codecs/Codecs.cpp
  src/codecs/ColourDepthCodec.cpp
  src/codecs/DepthCoder.cpp
  src/codecs/GeneralCompressor.cpp
  src/codecs/Lz4.cpp
  src/codecs/Raw.cpp
  src/codecs/Rle.cpp
  src/codecs/Rle64.cpp
  src/codecs/RleComponent.cpp
  src/codecs/RleSwizzle.cpp
  src/codecs/Yuv420.cpp
  src/codecs/Yuv420Format.cpp
  src/codecs/Yuv420Rle.cpp
  src/codecs/Zstd.cpp)
target_link_libraries(parallel PRIVATE PkgConfig::LZ4 zstd::libzstd_shared)

# parallel_model: the scaling model (frame times of N nodes from a one-rank trace).
add_library(parallel_model src/ScalingModel.cpp)
add_library(parterra::parallel_model ALIAS parallel_model)
parterra_target(parallel_model)
target_link_libraries(parallel_model PUBLIC parallel loadbalance)

add_library(parallel_mpi src/MpiCommunicator.cpp)
add_library(parterra::parallel_mpi ALIAS parallel_mpi)
parterra_target(parallel_mpi)
target_link_libraries(parallel_mpi PUBLIC parallel PRIVATE MPI::MPI_CXX)


# parallel_render: the distributed frame loop over the GL renderer (GL
# through terrain_gl's entry-point table; no mpi.h: it holds a Communicator).
add_library(parallel_render
  src/render/FrameCoordinator.cpp
  src/render/FrameHeader.cpp
  src/render/FrameOptions.cpp
  src/render/GlRankRenderer.cpp
  src/render/ParallelRenderer.cpp
  src/render/RankFrame.cpp
  src/render/RankReport.cpp
  src/render/RankStats.cpp)
add_library(parterra::parallel_render ALIAS parallel_render)
parterra_target(parallel_render)
target_link_libraries(parallel_render PUBLIC parallel parallel_model terrain_gl loadbalance)
