add_library(datatools
  src/DemSource.cpp
  src/MeshExport.cpp
  src/Relief.cpp
  src/StoreTools.cpp
  src/StoreWriter.cpp
  src/Synth.cpp
  src/Tiler.cpp
  src/VoidFill.cpp)
add_library(parterra::datatools ALIAS datatools)
parterra_target(datatools)
parterra_public_headers(datatools)
target_include_directories(datatools PRIVATE /usr/include/stb)
target_link_libraries(datatools PUBLIC terrain GDAL::GDAL PRIVATE Threads::Threads TinyGLTF::TinyGLTF)
target_compile_definitions(datatools PRIVATE PARTERRA_VERSION="${PROJECT_VERSION}") # the manifest's generator
