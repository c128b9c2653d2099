add_library(terrain
  src/Camera.cpp
  src/CameraPath.cpp
  src/LodSelector.cpp
  src/GeoFrame.cpp
  src/StoreFormat.cpp
  src/TileCache.cpp
  src/TileCodec.cpp
  src/TileGrid.cpp
  src/TileStore.cpp)
add_library(parterra::terrain ALIAS terrain)
parterra_target(terrain)
target_include_directories(terrain PUBLIC include)
target_link_libraries(terrain PUBLIC glm::glm Threads::Threads)
target_link_libraries(terrain
  PRIVATE nlohmann_json::nlohmann_json ZLIB::ZLIB zstd::libzstd_shared PkgConfig::LZ4 PkgConfig::GEOLIB)

# The GL part, in its own target: OSMesa offscreen (never libGL, see
# ENVIRONMENT.md), entry points loaded through the context.
pkg_check_modules(OSMESA REQUIRED IMPORTED_TARGET osmesa)
add_library(terrain_gl
  src/gl/GlFunctions.cpp
  src/gl/ImageFile.cpp
  src/gl/OffscreenContext.cpp
  src/gl/TerrainRenderer.cpp)
add_library(parterra::terrain_gl ALIAS terrain_gl)
parterra_target(terrain_gl)
target_include_directories(terrain_gl PUBLIC include PRIVATE /usr/include/stb)
target_link_libraries(terrain_gl PUBLIC terrain PRIVATE PkgConfig::OSMESA)

add_executable(parterra-render tools/parterra_render.cpp)
parterra_target(parterra-render)
target_link_libraries(parterra-render PRIVATE terrain_gl CLI11::CLI11)
