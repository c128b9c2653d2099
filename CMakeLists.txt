cmake_minimum_required(VERSION 3.25)
project(parterra VERSION 0.1.0 LANGUAGES CXX)

option(PARTERRA_WERROR "Treat compiler warnings as errors (on in CI)" OFF)
option(PARTERRA_BUILD_TESTS "Build the GoogleTest suites" ON)
# libFuzzer entry points (clang): cmake -DCMAKE_CXX_COMPILER=clang++-14 -DPARTERRA_LIBFUZZER=ON.
# Every target is built with libFuzzer's coverage counters and ASan + UBSan,
# so the fuzzers see the code under test, not only their entry points.
option(PARTERRA_LIBFUZZER "Build the libFuzzer entry points of the codec decoders and the store readers (clang)" OFF)
if(PARTERRA_LIBFUZZER)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "PARTERRA_LIBFUZZER needs clang (CMAKE_CXX_COMPILER=clang++-14)")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "" FORCE)
endif()

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER "${CCACHE_PROGRAM}")
endif()

# One place that sets the language level and warnings for every parterra target.
function(parterra_target target)
  target_compile_features(${target} PUBLIC cxx_std_20)
  set_target_properties(${target} PROPERTIES CXX_EXTENSIONS OFF)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Wshadow -Wconversion
                                           -Wno-sign-conversion)
  if(PARTERRA_WERROR)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
endfunction()

# A target's public headers: its folder's include/ in the build, the
# prefix's include/parterra/ once installed (cmake/Install.cmake).
include(GNUInstallDirs)
function(parterra_public_headers target)
  target_include_directories(${target} PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
                                              $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/parterra>)
endfunction()

find_package(Threads REQUIRED)
find_package(GDAL CONFIG REQUIRED)
find_package(ZLIB REQUIRED)
find_package(zstd REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(glm REQUIRED)
find_package(CLI11 REQUIRED)
find_package(TinyGLTF CONFIG REQUIRED) # export-mesh writes glTF through it
find_package(PkgConfig REQUIRED)
pkg_check_modules(LZ4 REQUIRED IMPORTED_TARGET liblz4)
pkg_check_modules(GEOLIB REQUIRED IMPORTED_TARGET geographiclib)

add_subdirectory(terrain)
add_subdirectory(data-tools)
find_package(MPI COMPONENTS CXX REQUIRED)
add_subdirectory(loadbalance)
add_subdirectory(parallel)
add_subdirectory(app)
add_subdirectory(tools)
add_subdirectory(bench)

include(cmake/Install.cmake)

if(PARTERRA_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()
