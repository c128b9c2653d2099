add_library(terrain
  src/Camera.cpp
  src/CameraPath.cpp
  src/LodSelector.cpp
  src/MeshBuilder.cpp
  src/MeshCounts.cpp
  src/Rtin.cpp
  src/Process.cpp
  src/FrameStats.cpp
  src/GeoFrame.cpp
  src/GpuCachePolicy.cpp
  src/Image.cpp
  src/StoreFormat.cpp
  src/StoreValidator.cpp
  src/TileCache.cpp
  src/TileCodec.cpp
  src/TileGrid.cpp
  src/TileStore.cpp
  src/TomlText.cpp)
add_library(parterra::terrain ALIAS terrain)
parterra_target(terrain)
parterra_public_headers(terrain)
target_link_libraries(terrain PUBLIC glm::glm Threads::Threads nlohmann_json::nlohmann_json)
target_compile_definitions(terrain PRIVATE TOML_EXCEPTIONS=1)
target_link_libraries(terrain
  PRIVATE ZLIB::ZLIB zstd::libzstd_shared PkgConfig::LZ4 PkgConfig::GEOLIB)

# The GL part, in its own targets: terrain_gl draws through an entry-point
# table and never links a GL library; terrain_offscreen is the headless
# context: OSMesa, or EGL opened at run time (never libGL beside OSMesa: see
# ENVIRONMENT.md).
# Its shaders, one file each, are embedded at build time as string literals
# of their exact text: generated/terrain/gl/Shaders.h (cmake/EmbedShaders.cmake).
set(shaders terrain.vert terrain.frag full_screen.vert occupancy_cells.frag occupancy_blocks.frag)
list(TRANSFORM shaders PREPEND ${CMAKE_CURRENT_SOURCE_DIR}/src/gl/shaders/)
set(shaders_h ${CMAKE_CURRENT_BINARY_DIR}/generated/terrain/gl/Shaders.h)
add_custom_command(OUTPUT ${shaders_h}
  COMMAND ${CMAKE_COMMAND} -P ${CMAKE_CURRENT_SOURCE_DIR}/cmake/EmbedShaders.cmake -- ${shaders_h} ${shaders}
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cmake/EmbedShaders.cmake ${shaders}
  COMMENT "Embedding the terrain shaders"
  VERBATIM)
add_library(terrain_gl
  src/gl/Flight.cpp
  src/gl/GlFunctions.cpp
  src/gl/GpuResidency.cpp
  src/gl/ImageFile.cpp
  src/gl/ReadBack.cpp
  src/gl/Shading.cpp
  src/gl/TerrainRenderer.cpp
  ${shaders_h})
add_library(parterra::terrain_gl ALIAS terrain_gl)
parterra_target(terrain_gl)
parterra_public_headers(terrain_gl)
target_include_directories(terrain_gl PRIVATE /usr/include/stb ${CMAKE_CURRENT_BINARY_DIR}/generated)
target_link_libraries(terrain_gl PUBLIC terrain)

pkg_check_modules(OSMESA REQUIRED IMPORTED_TARGET osmesa)
add_library(terrain_offscreen src/gl/OffscreenContext.cpp src/gl/OsMesaContext.cpp src/gl/EglContext.cpp)
parterra_target(terrain_offscreen)
target_link_libraries(terrain_offscreen
  PUBLIC terrain_gl PRIVATE PkgConfig::OSMESA nlohmann_json::nlohmann_json ${CMAKE_DL_LIBS})
