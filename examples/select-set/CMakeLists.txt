# An out-of-tree user of an installed parterra: open a store, select the
# rendering set a camera sees, print it.
#   cmake -S examples/select-set -B build-example -DCMAKE_PREFIX_PATH=PREFIX
#   cmake --build build-example && build-example/select-set STORE
cmake_minimum_required(VERSION 3.25)
project(select-set LANGUAGES CXX)
find_package(parterra 0.1 REQUIRED)
add_executable(select-set main.cpp)
target_link_libraries(select-set PRIVATE parterra::terrain)
