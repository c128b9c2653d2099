#!/usr/bin/env bash
# Distributed rendering figures (doc/parallel.md): sort-first and sort-last
# frames per second at 1-6 ranks, wall and virtual cluster, on N49 and Puget
# Sound, Turn and Zoom, 1280x1024, 1 px, tiles resident; the thesis's
# "transmit only" and "no rendering" curves; and the compositors at 2-6 ranks.
#   usage: scenarios/bench-parallel.sh [WORK]   (PARTERRA_DATA, FRAMES=12, RANKS="1 2 3 4 5 6")
set -euo pipefail
cd "$(dirname "$0")/.."
work=${1:-out/bench-parallel}
data=${PARTERRA_DATA:-../shared/data}
frames=${FRAMES:-12}
ranks=${RANKS:-1 2 3 4 5 6}
. scenarios/bench-stores.sh "$work" "$data"

run() { # DIR RANKS ARGS...: one flight, its summary row to stdout
  local dir=$1 n=$2
  shift 2
  mpirun --oversubscribe --bind-to none -n "$n" "$render" --frames "$frames" --size 1280x1024 --threshold 1 \
    --complete --every 0 -o "$dir" "$@" 2>/dev/null | grep '^| [st]' || { echo "failed: $*" >&2; exit 1; }
}
row() { # STATS: median wall and virtual ms of rank 0
  python3 -c '
import json, statistics, sys
rows = [json.loads(l) for l in open(sys.argv[1]) if l.strip()]
head = [r for r in rows if r["rank"] == 0]
w = statistics.median(r["frame_ms"] for r in head); v = statistics.median(r["virtual_frame_ms"] for r in head)
draw = statistics.median(max(r["draw_ms"] for r in rows if r["frame"] == f["frame"]) for f in head)
print(f"{w:.1f} | {1000/w:.2f} | {v:.1f} | {1000/v:.2f} | {draw:.1f}")' "$1"
}

for store in n49 puget; do
  for path in turn zoom; do
    echo "## $store, $path: frames per second against ranks"
    echo "| mode | ranks | wall ms | wall fps | virtual ms | virtual fps | draw ms (slowest rank) |"
    echo "|---|---|---|---|---|---|---|"
    for mode in sort-first sort-last; do
      for n in $ranks; do
        d="$work/$store-$path-$mode-$n"
        run "$d" "$n" "$work/$store.store" --path "$path" --mode "$mode" >/dev/null
        echo "| $mode | $n | $(row "$d/stats.jsonl") |"
      done
    done
    for bench in transmit-only no-render; do
      for mode in sort-first sort-last; do
        for n in $ranks; do
          [ "$n" = 1 ] && continue
          d="$work/$store-$path-$mode-$bench-$n"
          run "$d" "$n" "$work/$store.store" --path "$path" --mode "$mode" --benchmark "$bench" >/dev/null
          echo "| $mode, $bench | $n | $(row "$d/stats.jsonl") |"
        done
      done
    done
  done
done

echo "## Compositors, sort-last, N49 Turn"
echo "| compositor | ranks | wall ms | wall fps | virtual ms | virtual fps | draw ms (slowest rank) |"
echo "|---|---|---|---|---|---|---|"
for c in serial direct-send binary-swap auto; do
  for n in $ranks; do
    [ "$n" = 1 ] && continue
    d="$work/compositor-$c-$n"
    run "$d" "$n" "$work/n49.store" --path turn --mode sort-last --compositor "$c" >/dev/null
    echo "| $c | $n | $(row "$d/stats.jsonl") |"
  done
done

for store in n49 puget; do
  for path in turn zoom; do
    /usr/bin/python3 scenarios/plot-parallel.py "$work" "$store" "$path" "$work/plot-$store-$path"
  done
done

# Out of core: the HDD model (140 MB/s, 8 ms a read), page cache dropped,
# RAM and GPU budgets of 16 MiB per rank, tiles streamed (no --complete).
[ "${OOC:-1}" = 1 ] || exit 0
echo "## Out of core (HDD model, 16 MiB RAM and GPU per rank), N49"
echo "| path | mode | ranks | wall fps | virtual fps | substitutions / frame | MiB read per rank | fetch pending / frame |"
echo "|---|---|---|---|---|---|---|---|"
for path in turn zoom; do
  for mode in sort-first sort-last; do
    for n in $ranks; do
      d="$work/ooc-$path-$mode-$n"
      mpirun --oversubscribe --bind-to none -n "$n" "$render" "$work/n49.store" --path "$path" --mode "$mode" \
        --frames 24 --size 1280x1024 --threshold 1 --storage hdd --drop-page-cache --ram-budget 16M \
        --gpu-budget 16M --every 0 -o "$d" >/dev/null 2>&1 || { echo "failed: ooc $path $mode $n" >&2; exit 1; }
      python3 - "$d/stats.jsonl" "$path" "$mode" "$n" <<'PY'
import json, statistics, sys
rows = [json.loads(l) for l in open(sys.argv[1]) if l.strip()]
head = [r for r in rows if r["rank"] == 0]
n = int(sys.argv[4])
frames = sorted({r["frame"] for r in rows})
subs = statistics.median(sum(r["substitutions"] for r in rows if r["frame"] == f) for f in frames)
pend = statistics.median(sum(r["fetch_pending"] for r in rows if r["frame"] == f) for f in frames)
read = sum(r["bytes_read"] for r in rows) / n / 2**20
w = statistics.median(r["frame_ms"] for r in head); v = statistics.median(r["virtual_frame_ms"] for r in head)
print(f"| {sys.argv[2]} | {sys.argv[3]} | {n} | {1000/w:.2f} | {1000/v:.2f} | {subs:.0f} | {read:.1f} | {pend:.0f} |")
PY
    done
  done
done
