#!/usr/bin/env bash
# The scaling model against real runs (doc/scaling.md): a one-rank trace
# (sort-last, --record-set) and real runs at 2-6 ranks of every mode and
# compositor (hybrid at the group counts that divide), the same frames
# (--complete), then parterra-predict --validate: each run's median virtual
# frame time beside the prediction from the trace, every cell.
#   usage: scenarios/validate-scaling.sh STORE [WORK]
#          (PATHS="turn", FRAMES=8, SIZE=1280x1024, RANKS="2 3 4 5 6", BUILD=build)
# With CLUSTER=1 the flights, trace included, run on the emulated 1 Gbit
# network (scenarios/cluster-1gbit.sh, root) and the prediction is compared
# with their wall-clock frame times; the doc's runs use LP_NUM_THREADS=0
# (one-core nodes) and RANKS="2 3", where this machine's two cores keep up.
set -euo pipefail
cd "$(dirname "$0")/.."
store=${1:?usage: validate-scaling.sh STORE [WORK]}
work=${2:-out/validate-scaling}
paths=${PATHS:-turn}
frames=${FRAMES:-8}
size=${SIZE:-1280x1024}
ranks=${RANKS:-2 3 4 5 6}
build=${BUILD:-build}
. scenarios/lib-fly.sh
mkdir -p "$work"
for path in $paths; do
  base="$work/$path"
  mkdir -p "$base"
  fly_run "$base/trace" 1 --mode sort-last --record-set
  runs=()
  for n in $ranks; do
    fly_run "$base/sort-first-$n" "$n" --mode sort-first
    runs+=("$base/sort-first-$n")
    for c in serial direct-send binary-swap radix-k; do
      fly_run "$base/sort-last-$c-$n" "$n" --mode sort-last --compositor "$c"
      runs+=("$base/sort-last-$c-$n")
    done
    for g in $(seq 2 $((n - 1))); do
      if [ $((n % g)) -eq 0 ]; then
        fly_run "$base/hybrid-$g-groups-$n" "$n" --mode hybrid --groups "$g" --compositor direct-send
        runs+=("$base/hybrid-$g-groups-$n")
      fi
    done
  done
  echo "== $store, $path, $frames frames at $size"
  measured=virtual
  [ -n "${CLUSTER:-}" ] && measured=wall
  "$build/tools/parterra-predict" "$base/trace" --measured "$measured" --validate "${runs[@]}" |
    tee "$base/validation.md"
done
