#!/usr/bin/env bash
# The balancer comparison (issue 10, doc/balancing.md): balancer x mode x
# ranks x path x case, virtual-cluster timing on the 1 Gbit model, 1 px.
# Cases: in-core (N49, tiles resident: --complete), out-of-core (synth
# 16385^2, RAM pool and GPU cache 64M per rank, under a quarter of the
# store's 270 MiB pack and 1.4 GiB decoded; HDD model, page cache dropped,
# cold start; each frame waits for its share's tiles and the wait counts),
# unequal (N49 in core, rank 1 drawing 2x as slowly), and noise (the
# in-core static run once more: the two runs' per-rank times differ only by
# the machine's noise, which bounds the imbalance any balancer can show
# here; static only). Writes every run's
# stats.jsonl under WORK and the report WORK/report.md with its plots
# (scenarios/balancing-report.py).
#   usage: scenarios/compare-balancers.sh [WORK]
#   env: PARTERRA_DATA, FRAMES=36, SIZE=1280x1024, RANKS="2 4 6",
#        PATHS="turn zoom flyover", MODES="sort-first sort-last",
#        CASES="in-core out-of-core unequal noise",
#        BALANCERS="static time-based lod-aware lod-aware-model cache-aware" (lod-aware-model:
#        lod-aware with --measured-costs false, the model alone), RENDER (the parterra-render binary)
set -euo pipefail
cd "$(dirname "$0")/.."
work=${1:-out/compare-balancers}
data=${PARTERRA_DATA:-../shared/data}
frames=${FRAMES:-36}
size=${SIZE:-1280x1024}
ranks=${RANKS:-2 4 6}
paths=${PATHS:-turn zoom flyover}
modes=${MODES:-sort-first sort-last}
cases=${CASES:-in-core out-of-core unequal noise}
balancers=${BALANCERS:-static time-based lod-aware lod-aware-model cache-aware}
. scenarios/bench-stores.sh "$work" "$data"
render=${RENDER:-$render} # a copy of the binary, so that a rebuild cannot land in the middle of the matrix
synth="$work/synth-16385.store"
if [[ " $cases " == *" out-of-core "* && ! -d "$synth" ]]; then
  [ -f "$work/synth-16385.tif" ] || "$tile" --quiet synth --size 16385 --seed 1 "$work/synth-16385.tif"
  "$tile" --quiet build "$work/synth-16385.tif" -o "$synth" --memory 1G
fi

mkdir -p "$work/runs"
total=0
for c in $cases; do for m in $modes; do for n in $ranks; do for p in $paths; do for b in $balancers; do
  [[ $c == noise && $b != static ]] || total=$((total + 1))
done; done; done; done; done
i=0
for c in $cases; do
  case $c in
  in-core) store=$work/n49.store args=(--complete) ;;
  out-of-core) store=$synth args=(--wait-for-tiles --ram-budget 64M --gpu-budget 64M --storage hdd --drop-page-cache) ;;
  unequal) store=$work/n49.store args=(--complete --slowdown 1:2) ;;
  noise) store=$work/n49.store args=(--complete) ;;
  *) echo "compare-balancers: unknown case '$c' (expected in-core, out-of-core, unequal, noise)" >&2; exit 2 ;;
  esac
  for m in $modes; do for n in $ranks; do for p in $paths; do for b in $balancers; do
    [[ $c == noise && $b != static ]] && continue
    i=$((i + 1))
    dir=$work/runs/$c.$m.$n.$p.$b
    echo "[$i/$total] $c $m $n ranks $p $b" >&2
    [ -f "$dir/stats.jsonl" ] && continue # a finished run is kept: rerun after removing it
    balance=(--balancer "$b")
    [ "$b" = lod-aware-model ] && balance=(--balancer lod-aware --measured-costs false)
    mpirun --oversubscribe --bind-to none -n "$n" "$render" "$store" --mode "$m" "${balance[@]}" --path "$p" \
      --frames "$frames" --size "$size" --threshold 1 --every 0 "${args[@]}" -o "$dir.partial" >"$dir.log" 2>&1 ||
      { echo "failed: $c $m $n $p $b (log: $dir.log)" >&2; tail -5 "$dir.log" >&2; exit 1; }
    rm -rf "$dir" && mv "$dir.partial" "$dir"
  done; done; done; done
done
/usr/bin/python3 scenarios/balancing-report.py "$work/runs" "$work/report.md"
echo "wrote $work/report.md" >&2
