#!/usr/bin/env bash
# Tiler benchmark: for synth DEMs of each size, the tiler's wall time,
# samples per second and peak memory next to `cp` of the same file and
# `gdaladdo -r average` building the same number of overview levels, all in
# the same run. Reports medians of REPS runs and the ratio tiler / gdaladdo.
#
#   scenarios/bench-tiler.sh [SIZE ...]        default sizes: 8193 16385
#   REPS=3 MEMORY=512M WORK=/tmp/parterra-bench scenarios/bench-tiler.sh
set -euo pipefail
cd "$(dirname "$0")/.."
tile=${PARTERRA_TILE:-build/tools/parterra-tile}
work=${WORK:-/tmp/parterra-bench}
reps=${REPS:-3}
memory=${MEMORY:-512M}
sizes=("$@")
[ ${#sizes[@]} -gt 0 ] || sizes=(8193 16385)
[ -x "$tile" ] || { echo "bench-tiler: $tile not built (run ./run.sh or cmake --build build)" >&2; exit 1; }
mkdir -p "$work"

median() { sort -g | awk '{ v[NR] = $1 } END { print (NR % 2) ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2 }'; }
# Runs "$@" under GNU time; prints "seconds peak_kib".
measure() { /usr/bin/time -f "%e %M" -o "$work/time.txt" "$@" >/dev/null 2>"$work/stderr.txt" || {
  cat "$work/stderr.txt" >&2; exit 1; }; cat "$work/time.txt"; }

printf '%-7s %12s %7s %8s %10s %9s %12s %13s %10s %8s\n' size samples levels cp_s gdaladdo_s tiler_s tiler_Ms/s tiler_peak_MiB budget ratio
for n in "${sizes[@]}"; do
  dem="$work/synth-$n.tif"
  [ -f "$dem" ] || "$tile" --quiet synth --size "$n" --seed 1 "$dem" >/dev/null
  # As many overview levels as the tiler makes above the leaf.
  levels=$("$tile" --quiet build "$dem" -o "$work/probe.store" --force --memory "$memory" >/dev/null &&
           "$tile" info --json "$work/probe.store" | sed -n 's/^ *"levels": \([0-9]*\),*$/\1/p')
  factors=""; f=2
  for ((i = 1; i < levels; i++)); do factors="$factors $f"; f=$((f * 2)); done
  cp_t=(); addo_t=(); tile_t=(); tile_m=()
  for ((r = 0; r < reps; r++)); do
    rm -f "$work/copy.tif"
    read -r t _ < <(measure cp "$dem" "$work/copy.tif"); cp_t+=("$t")
    # shellcheck disable=SC2086
    read -r t _ < <(measure gdaladdo -q -r average "$work/copy.tif" $factors); addo_t+=("$t")
    rm -f "$work/copy.tif"
    read -r t m < <(measure "$tile" --quiet build "$dem" -o "$work/bench.store" --force --memory "$memory"); tile_t+=("$t"); tile_m+=("$m")
  done
  cp_s=$(printf '%s\n' "${cp_t[@]}" | median)
  addo_s=$(printf '%s\n' "${addo_t[@]}" | median)
  tile_s=$(printf '%s\n' "${tile_t[@]}" | median)
  peak=$(printf '%s\n' "${tile_m[@]}" | sort -g | tail -1)
  awk -v n="$n" -v l="$levels" -v c="$cp_s" -v a="$addo_s" -v t="$tile_s" -v p="$peak" -v b="$memory" 'BEGIN {
    s = n * n; printf "%-7d %12d %7d %8.2f %10.2f %9.2f %12.1f %13.1f %10s %8.2f\n", n, s, l, c, a, t, s / t / 1e6, p / 1024, b, t / a }'
done
echo "(medians of $reps runs; peak = largest of them; ratio = tiler / gdaladdo; gdaladdo builds levels-1 overviews, factors 2..2^(levels-1))"
rm -rf "$work/probe.store" "$work/bench.store" "$work/time.txt" "$work/stderr.txt"
