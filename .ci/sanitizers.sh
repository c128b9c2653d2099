#!/usr/bin/env bash
# The sanitizer pass of .ci/run, after ./test.sh:
#  1. ASan + UBSan (the asan preset: Debug, -fsanitize=address,undefined,
#     UB fatal) over the whole ctest suite, leaks checked with the system
#     libraries' own leaks suppressed (.ci/lsan.supp). The viewer's test runs
#     without leak checks: Xvfb's GLX driver is unloaded before LeakSanitizer
#     looks, so its allocations cannot be told from ours by name.
#  2. TSan (the tsan preset) over the tile cache and its loaders, the GPU
#     cache policy and the in-process cluster's threads.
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
# Open MPI and PMIx keep their components loaded, so their leaks have names.
export OMPI_MCA_mca_base_component_disable_dlclose=1 PMIX_MCA_mca_base_component_disable_dlclose=1
ctest --test-dir build-asan -j2 --output-on-failure -E '^ParterraView\.' "$@"
ASAN_OPTIONS=detect_leaks=0 ctest --test-dir build-asan -j2 --output-on-failure -R '^ParterraView\.' "$@"

echo "== TSan: build"
parterra_setup tsan terrain_tests parallel_tests
echo "== TSan: tests"
export TSAN_OPTIONS=halt_on_error=1:second_deadlock_stack=1
build-tsan/tests/terrain_tests --gtest_filter='TileCacheTest.*:GpuCachePolicyTest.*'
build-tsan/tests/parallel_tests --gtest_filter='OddProcessCounts/Ranks.*:InProcessCluster.*:*EveryCompositor*'
