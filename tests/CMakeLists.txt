include(GoogleTest)

add_library(test_support INTERFACE)
target_include_directories(test_support INTERFACE support)
target_compile_definitions(test_support INTERFACE
  PARTERRA_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  PARTERRA_TILE_EXE="$<TARGET_FILE:parterra-tile>"
  PARTERRA_VIEW_EXE="$<TARGET_FILE:parterra-view>")
target_link_libraries(test_support INTERFACE GTest::gtest_main)

function(parterra_test name)
  add_executable(${name} ${ARGN})
  parterra_target(${name})
  target_link_libraries(${name} PRIVATE datatools terrain test_support)
  add_dependencies(${name} parterra-tile)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)
endfunction()

parterra_test(terrain_tests
  terrain/CameraPathTest.cpp
  terrain/CameraTest.cpp
  terrain/GeoFrameTest.cpp
  terrain/GpuCachePolicyTest.cpp
  terrain/LodSelectorTest.cpp
  terrain/MeshBuilderTest.cpp
  terrain/ProcessTest.cpp
  terrain/RtinTest.cpp
  terrain/MeshCountsTest.cpp
  terrain/StoreFormatTest.cpp
  terrain/StoreValidationTest.cpp
  terrain/TileCacheTest.cpp
  terrain/TileCodecTest.cpp
  terrain/TileGridTest.cpp)
target_link_libraries(terrain_tests PRIVATE PkgConfig::GEOLIB nlohmann_json::nlohmann_json)
# StoreValidationTest runs parterra-render --select-only on a damaged store.
target_compile_definitions(terrain_tests PRIVATE PARTERRA_RENDER_EXE="$<TARGET_FILE:parterra-render>")
add_dependencies(terrain_tests parterra-render)

parterra_test(datatools_tests
  data-tools/BadInputTest.cpp
  data-tools/SynthTest.cpp
  data-tools/TilerRealDataTest.cpp
  data-tools/VoidFillTest.cpp)
target_link_libraries(datatools_tests PRIVATE TinyGLTF::TinyGLTF) # reads export-mesh's files back

parterra_test(render_tests terrain/RenderTest.cpp terrain/FirstFrameTest.cpp terrain/ShadingTest.cpp)
target_link_libraries(render_tests PRIVATE terrain_offscreen)

# parterra-view's navigation, ground and overlay on real frames (OSMesa).
parterra_test(navigator_tests app/NavigatorTest.cpp)
target_link_libraries(navigator_tests PRIVATE app_view terrain_offscreen)
target_compile_definitions(navigator_tests PRIVATE PARTERRA_RENDER_EXE="$<TARGET_FILE:parterra-render>")
add_dependencies(navigator_tests parterra-render)

parterra_test(view_tests terrain/ViewTest.cpp)
target_link_libraries(view_tests PRIVATE terrain_gl)
add_dependencies(view_tests parterra-view)

# parallel/: the in-process suite, and the MPI program run under mpirun.
add_executable(parallel_tests
  parallel/CodecChooserTest.cpp
  parallel/CodecTest.cpp
  parallel/CommunicatorTest.cpp
  parallel/CompositorTest.cpp
  parallel/DecompositionTest.cpp
  parallel/LinkModelTest.cpp
  parallel/PixelRegionTest.cpp
  parallel/RankChecksTest.cpp
  parallel/RoiTest.cpp
  parallel/ScalingModelTest.cpp
  parallel/TraceTest.cpp)
parterra_target(parallel_tests)
target_link_libraries(parallel_tests PRIVATE parallel parallel_model GTest::gtest_main)
gtest_discover_tests(parallel_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 120)

# The codecs on real renders (OSMesa) of a real DEM.
parterra_test(codec_render_tests parallel/CodecRenderTest.cpp)
target_link_libraries(codec_render_tests PRIVATE parallel terrain_offscreen)

# The codec decoders' fuzzer (bench/): a short seeded run and the replay of
# the committed corpus; the long runs are by hand (bench/README.md).
add_test(NAME codec_fuzz.short-seeded
         COMMAND parterra-codec-fuzz --codec all --executions 20000 --seed 1)
add_test(NAME codec_fuzz.corpus
         COMMAND parterra-codec-fuzz --replay ${CMAKE_CURRENT_SOURCE_DIR}/parallel/codec-corpus)
set_tests_properties(codec_fuzz.short-seeded codec_fuzz.corpus PROPERTIES TIMEOUT 120)
add_test(NAME store_fuzz.short-seeded
         COMMAND parterra-store-fuzz --target all --executions 20000 --seed 1)
add_test(NAME store_fuzz.corpus
         COMMAND parterra-store-fuzz --replay ${CMAKE_CURRENT_SOURCE_DIR}/terrain/store-corpus)
set_tests_properties(store_fuzz.short-seeded store_fuzz.corpus PROPERTIES TIMEOUT 120)

add_executable(parallel_mpi_tests parallel/MpiCompositorTest.cpp)
parterra_target(parallel_mpi_tests)
target_link_libraries(parallel_mpi_tests PRIVATE parallel_mpi)
foreach(ranks 1 2 3 5)
  set(cores 2)
  if(ranks EQUAL 1)
    set(cores 1)
  endif()
  add_test(NAME parallel_mpi_tests.${ranks}-ranks
           COMMAND ${MPIEXEC_EXECUTABLE} --oversubscribe ${MPIEXEC_NUMPROC_FLAG} ${ranks} ${MPIEXEC_PREFLAGS}
                   $<TARGET_FILE:parallel_mpi_tests> ${MPIEXEC_POSTFLAGS})
  set_tests_properties(parallel_mpi_tests.${ranks}-ranks PROPERTIES
    ENVIRONMENT "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1"
    TIMEOUT 120 PROCESSORS ${cores})
endforeach()

# parterra-render under mpirun on the real DEMs, and the run configurations.
parterra_test(parallel_render_tests parallel/ParallelRenderTest.cpp
  parallel/FrameHeaderTest.cpp)

# The parallel frame in-process: RankFrame and FrameCoordinator on
# InProcessCluster threads over a CPU rank renderer, and the rank report.
parterra_test(parallel_frame_tests parallel/RankFrameTest.cpp parallel/RankReportTest.cpp)
target_link_libraries(parallel_frame_tests PRIVATE parallel_render)
target_link_libraries(parallel_render_tests
  PRIVATE parallel parallel_render loadbalance terrain_offscreen nlohmann_json::nlohmann_json)
target_compile_definitions(parallel_render_tests PRIVATE
  PARTERRA_RENDER_EXE="$<TARGET_FILE:parterra-render>"
  PARTERRA_PREDICT_EXE="$<TARGET_FILE:parterra-predict>"
  PARTERRA_FIXTURE_DIR="${CMAKE_CURRENT_BINARY_DIR}/parallel-fixtures")
add_dependencies(parallel_render_tests parterra-render parterra-predict)

# Region of interest and codecs under mpirun on N49: every compositor and
# lossless codec, ROI on and off, equal to the plain run bit for bit.
add_executable(parallel_roi_codec_tests parallel/MpiRoiCodecTest.cpp)
parterra_target(parallel_roi_codec_tests)
target_link_libraries(parallel_roi_codec_tests PRIVATE app parallel_mpi terrain_offscreen datatools)
target_compile_definitions(parallel_roi_codec_tests PRIVATE PARTERRA_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
foreach(ranks 2 3 5)
  add_test(NAME parallel_roi_codec_tests.${ranks}-ranks
           COMMAND ${MPIEXEC_EXECUTABLE} --oversubscribe --bind-to none ${MPIEXEC_NUMPROC_FLAG} ${ranks}
                   ${MPIEXEC_PREFLAGS} $<TARGET_FILE:parallel_roi_codec_tests> ${MPIEXEC_POSTFLAGS})
  set_tests_properties(parallel_roi_codec_tests.${ranks}-ranks PROPERTIES
    ENVIRONMENT "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1"
    TIMEOUT 300 PROCESSORS 2 SKIP_RETURN_CODE 77)
endforeach()

# app/: the run configuration, its file and its flags.
parterra_test(app_tests app/RankColoursTest.cpp app/RunConfigTest.cpp)
target_link_libraries(app_tests PRIVATE app terrain_offscreen)

# loadbalance/: the balancers on the simulator.
add_executable(loadbalance_tests loadbalance/BalancerTest.cpp loadbalance/CostCorrectionTest.cpp loadbalance/FillSharesTest.cpp
                                 loadbalance/MinMaxSplitTest.cpp)
parterra_target(loadbalance_tests)
target_include_directories(loadbalance_tests PRIVATE ${PROJECT_SOURCE_DIR}/loadbalance/src) # the splits' internals
target_link_libraries(loadbalance_tests PRIVATE loadbalance GTest::gtest_main)
gtest_discover_tests(loadbalance_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 120)
