# bench: the codec and balancer benchmarks and the fuzzers (run by hand, not
# in ctest; ctest runs a short seeded fuzz and the corpus replay, see
# tests/CMakeLists.txt).

# What the seeded fuzzers share, and the harnesses the seeded and the
# libFuzzer entry points share.
add_library(fuzz_support STATIC FuzzSupport.cpp)
parterra_target(fuzz_support)
target_link_libraries(fuzz_support PUBLIC CLI11::CLI11)
add_library(codec_fuzz_harness STATIC CodecFuzz.cpp)
parterra_target(codec_fuzz_harness)
target_link_libraries(codec_fuzz_harness PUBLIC parallel)
add_library(store_fuzz_harness STATIC StoreFuzz.cpp)
parterra_target(store_fuzz_harness)
target_link_libraries(store_fuzz_harness PUBLIC terrain)

add_executable(parterra-codec-fuzz codec_fuzz_main.cpp)
parterra_target(parterra-codec-fuzz)
target_link_libraries(parterra-codec-fuzz PRIVATE codec_fuzz_harness fuzz_support CLI11::CLI11)

add_executable(parterra-store-fuzz store_fuzz_main.cpp)
parterra_target(parterra-store-fuzz)
target_link_libraries(parterra-store-fuzz PRIVATE store_fuzz_harness fuzz_support CLI11::CLI11)

find_package(benchmark REQUIRED)
add_executable(parterra-codec-bench codec_bench.cpp)
parterra_target(parterra-codec-bench)
target_link_libraries(parterra-codec-bench PRIVATE parallel terrain_gl benchmark::benchmark)
add_executable(parterra-balancer-bench balancer_bench.cpp)
parterra_target(parterra-balancer-bench)
target_link_libraries(parterra-balancer-bench PRIVATE loadbalance benchmark::benchmark)

# libFuzzer entry points (PARTERRA_LIBFUZZER, top-level CMakeLists.txt).
if(PARTERRA_LIBFUZZER)
  add_executable(parterra-codec-libfuzzer codec_libfuzzer.cpp)
  parterra_target(parterra-codec-libfuzzer)
  target_compile_options(parterra-codec-libfuzzer PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_options(parterra-codec-libfuzzer PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_libraries(parterra-codec-libfuzzer PRIVATE codec_fuzz_harness)
  add_executable(parterra-store-libfuzzer store_libfuzzer.cpp)
  parterra_target(parterra-store-libfuzzer)
  target_compile_options(parterra-store-libfuzzer PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_options(parterra-store-libfuzzer PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_libraries(parterra-store-libfuzzer PRIVATE store_fuzz_harness)
else()
  # Compiled, not linked, in every other build, so that compile_commands.json
  # holds them with their own include paths: clang-tidy (test.sh) then checks
  # them as they are, not with flags guessed from a neighbouring file's.
  foreach(target codec store)
    add_library(${target}_libfuzzer_entry OBJECT ${target}_libfuzzer.cpp)
    parterra_target(${target}_libfuzzer_entry)
    target_link_libraries(${target}_libfuzzer_entry PRIVATE ${target}_fuzz_harness)
  endforeach()
endif()
