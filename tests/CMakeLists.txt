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
  terrain/StoreFormatTest.cpp
  terrain/TileCacheTest.cpp
  terrain/TileCodecTest.cpp
  terrain/TileGridTest.cpp)
target_link_libraries(terrain_tests PRIVATE PkgConfig::GEOLIB)

parterra_test(datatools_tests
  data-tools/BadInputTest.cpp
  data-tools/SynthTest.cpp
  data-tools/TilerRealDataTest.cpp
  data-tools/VoidFillTest.cpp)

parterra_test(render_tests terrain/RenderTest.cpp)
target_link_libraries(render_tests PRIVATE terrain_osmesa)

parterra_test(view_tests terrain/ViewTest.cpp)
add_dependencies(view_tests parterra-view)
