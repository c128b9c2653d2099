#!/usr/bin/env bash
# Renderer figures of doc/renderer.md, in one run on one machine:
#  1. frames per second on the N49 mosaic (N49W124 + N49W123 from
#     $PARTERRA_DATA/srtm), Turn, Zoom and Fly Over, 1280x1024, 1 px, every
#     tile resident before each frame (--complete);
#  2. out of core on synth 16385^2: Fly Over with RAM and GPU budgets under a
#     quarter of the store and the HDD model, reads dropped from the page
#     cache, against an all-resident run.
# Each run leaves its stats.jsonl under $WORK/render-*; the summary lines are
# parterra-render's own (median, 99th percentile, memory).
#
#   scenarios/bench-renderer.sh [fps] [ooc]     default: both
#   FRAMES=48 OOC_FRAMES=96 WORK=/tmp/parterra-bench PARTERRA_DATA=../shared/data scenarios/bench-renderer.sh
set -euo pipefail
cd "$(dirname "$0")/.."
tile=${PARTERRA_TILE:-build/data-tools/parterra-tile}
render=${PARTERRA_RENDER:-build/terrain/parterra-render}
work=${WORK:-/tmp/parterra-bench}
data=${PARTERRA_DATA:-../shared/data}
frames=${FRAMES:-48}
oocFrames=${OOC_FRAMES:-96}
parts=("$@")
[ ${#parts[@]} -gt 0 ] || parts=(fps ooc)
for exe in "$tile" "$render"; do
  [ -x "$exe" ] || { echo "bench-renderer: $exe not built (run ./run.sh or cmake --build build)" >&2; exit 1; }
done
mkdir -p "$work"

# Frame-stage figures of one stats.jsonl: frame = select + upload + draw + read-back.
summary() {
  /usr/bin/python3 - "$1" <<'PY'
import json, statistics, sys
rows = [json.loads(line) for line in open(sys.argv[1])]
ms = sorted(r["select_ms"] + r["upload_ms"] + r["draw_ms"] + r["readback_ms"] for r in rows)
p99 = ms[min(len(ms) - 1, int(0.99 * len(ms)))]
print("   stages: median %.1f ms, p99 %.1f ms, max %.1f ms; median %d triangles; RAM pool max %.1f MiB, GPU max %.1f MiB"
      % (statistics.median(ms), p99, ms[-1], statistics.median(r["triangles"] for r in rows),
         max(r["ram_bytes"] for r in rows) / 2**20, max(r["gpu_bytes"] for r in rows) / 2**20))
PY
}

for part in "${parts[@]}"; do
  case "$part" in
  fps)
    n49="$work/n49.store"
    [ -d "$n49" ] || "$tile" --quiet build "$data/srtm/N49W124.tif" "$data/srtm/N49W123.tif" -o "$n49" >/dev/null
    echo "== N49 mosaic, $frames frames, 1280x1024, 1 px, every tile resident (--complete)"
    for path in turn zoom flyover; do
      "$render" "$n49" --path "$path" --frames "$frames" --every 0 --complete -o "$work/render-fps-$path" 2>/dev/null |
        tail -1
      summary "$work/render-fps-$path/stats.jsonl"
    done
    ;;
  ooc)
    dem="$work/synth-16385.tif"
    store="$work/synth-16385.store"
    [ -f "$dem" ] || "$tile" --quiet synth --size 16385 --seed 1 "$dem" >/dev/null
    [ -d "$store" ] || "$tile" --quiet build "$dem" -o "$store" --memory 512M >/dev/null
    echo "== synth 16385^2, Fly Over, $oocFrames frames, HDD model, page cache dropped"
    for gpu in 64M 256M; do
      echo "-- RAM 64M, GPU $gpu"
      "$render" "$store" --path flyover --frames "$oocFrames" --every 0 --ram-budget 64M --gpu-budget "$gpu" \
        --storage hdd --drop-page-cache -o "$work/render-ooc-$gpu" 2>/dev/null | tail -3
      summary "$work/render-ooc-$gpu/stats.jsonl"
    done
    echo "-- all resident (--complete, RAM 4G, GPU 8G)"
    "$render" "$store" --path flyover --frames "$oocFrames" --every 0 --ram-budget 4G --gpu-budget 8G --complete \
      -o "$work/render-ooc-all" 2>/dev/null | tail -2
    summary "$work/render-ooc-all/stats.jsonl"
    ;;
  *)
    echo "bench-renderer: unknown part '$part' (expected fps or ooc)" >&2
    exit 2
    ;;
  esac
done
