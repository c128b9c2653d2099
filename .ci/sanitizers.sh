#!/usr/bin/env bash
# The sanitizer pass of .ci/run, after ./test.sh:
#  1. ASan + UBSan (the asan preset: Debug, -fsanitize=address,undefined,
#     UB fatal) over the whole ctest suite, leaks checked with the system
#     libraries' own leaks suppressed (.ci/lsan.supp). The runs under mpirun
#     and the viewer's run under Xvfb are checked for everything but leaks:
#     Open MPI's components and Xvfb's GLX driver are unloaded before
#     LeakSanitizer looks, so their one-time allocations have no library
#     name to suppress them by (they show as "<unknown module>").
#  2. TSan (the tsan preset) over the tile cache and its loaders, the GPU
#     cache policy, the in-process cluster's threads and the whole parallel
#     frame run in-process on them (parallel_frame_tests).
# Tests that check the tools' own memory budgets skip themselves under ASan
# (its shadow memory and quarantine are resident memory too).
set -euo pipefail
cd "$(dirname "$0")/.."
. .ci/setup.sh
export PARTERRA_DATA=${PARTERRA_DATA:-$(cd .. && pwd)/shared/data}
supp=$(pwd)/.ci/lsan.supp

echo "== ASan + UBSan: build"
parterra_setup asan
echo "== ASan + UBSan: tests"
export ASAN_OPTIONS=detect_leaks=1:abort_on_error=0:detect_stack_use_after_return=0
export LSAN_OPTIONS=suppressions=$supp:print_suppressions=0
export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
unnamed='Parallel|GlContextTest|^parallel_mpi_tests\.|^parallel_roi_codec_tests\.|^ParterraView\.'
ctest --test-dir build-asan -j2 --output-on-failure -E "$unnamed" "$@"
ASAN_OPTIONS=detect_leaks=0 ctest --test-dir build-asan -j2 --output-on-failure -R "$unnamed" "$@"

echo "== TSan: build"
parterra_setup tsan terrain_tests parallel_tests parallel_frame_tests
echo "== TSan: tests"
export TSAN_OPTIONS=halt_on_error=1:second_deadlock_stack=1:suppressions=$(pwd)/.ci/tsan.supp
build-tsan/tests/terrain_tests --gtest_filter='TileCacheTest.*:GpuCachePolicyTest.*'
build-tsan/tests/parallel_tests --gtest_filter='OddProcessCounts/Ranks.*:InProcessCluster.*:*EveryCompositor*'
build-tsan/tests/parallel_frame_tests
