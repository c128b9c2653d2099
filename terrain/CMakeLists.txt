add_library(terrain
  src/Camera.cpp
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
