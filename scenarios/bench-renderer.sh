#!/usr/bin/env bash
# Renderer figures of doc/renderer.md, in one run on one machine:
#  1. frames per second on the N49 mosaic (N49W124 + N49W123 from
#     $PARTERRA_DATA/srtm), Turn, Zoom and Fly Over, 1280x1024, 1 px, every
#     tile resident before each frame (--complete);
#  2. out of core on synth 16385^2: Fly Over with RAM and GPU budgets under a
#     quarter of the store and the HDD model, reads dropped from the page
#     cache, against an all-resident run;
#  3. (gl) the OpenGL contexts side by side on the N49 mosaic: OSMesa and EGL
#     (Mesa surfaceless here; a GPU's EGL device where there is one), runs
#     alternated REPS times, median frame per run, the EGL/OSMesa ratio of
#     the medians, and whether every 8th frame is the same bit for bit.
# Each run leaves its stats.jsonl under $WORK/render-*; the summary lines are
# parterra-render's own (median, 99th percentile, memory).
#
#   scenarios/bench-renderer.sh [fps] [ooc] [gl]     default: fps and ooc
#   FRAMES=48 OOC_FRAMES=96 WORK=/tmp/parterra-bench PARTERRA_DATA=../shared/data scenarios/bench-renderer.sh
set -euo pipefail
cd "$(dirname "$0")/.."
tile=${PARTERRA_TILE:-build/tools/parterra-tile}
render=${PARTERRA_RENDER:-build/tools/parterra-render}
work=${WORK:-/tmp/parterra-bench}
data=${PARTERRA_DATA:-../shared/data}
frames=${FRAMES:-48}
oocFrames=${OOC_FRAMES:-96}
parts=("$@")
[ ${#parts[@]} -gt 0 ] || parts=(fps ooc)
reps=${REPS:-3}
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
  gl)
    n49="$work/n49.store"
    [ -d "$n49" ] || "$tile" --quiet build "$data/srtm/N49W124.tif" "$data/srtm/N49W123.tif" -o "$n49" >/dev/null
    echo "== OpenGL contexts, N49 mosaic, $frames frames, 1280x1024, 1 px, every tile resident, $reps runs each"
    for path in turn zoom flyover; do
      for rep in $(seq "$reps"); do
        for gl in osmesa egl; do
          "$render" "$n49" --gl "$gl" --path "$path" --frames "$frames" --every 8 --complete \
            -o "$work/render-gl-$path-$gl-$rep" >/dev/null 2>&1
        done
      done
      /usr/bin/python3 - "$work" "$path" "$reps" <<'PY'
import filecmp, glob, json, os, statistics, sys
work, path, reps = sys.argv[1], sys.argv[2], int(sys.argv[3])
def run_median(d):
    rows = [json.loads(line) for line in open(os.path.join(d, "stats.jsonl"))]
    return statistics.median(r["select_ms"] + r["upload_ms"] + r["draw_ms"] + r["readback_ms"] for r in rows)
medians, names = {}, {}
for gl in ("osmesa", "egl"):
    dirs = [f"{work}/render-gl-{path}-{gl}-{rep}" for rep in range(1, reps + 1)]
    medians[gl] = [run_median(d) for d in dirs]
    names[gl] = json.load(open(os.path.join(dirs[0], "run.json")))["contexts"][0]["summary"]
frames = sorted(glob.glob(f"{work}/render-gl-{path}-osmesa-1/frame-*.png"))
same = all(filecmp.cmp(f, f.replace("-osmesa-1/", "-egl-1/"), shallow=False) for f in frames)
m = {gl: statistics.median(v) for gl, v in medians.items()}
print(f"{path}: osmesa {m['osmesa']:.1f} ms ({1000 / m['osmesa']:.1f} fps), egl {m['egl']:.1f} ms "
      f"({1000 / m['egl']:.1f} fps), egl/osmesa {m['egl'] / m['osmesa']:.2f}; runs "
      + " ".join(f"{a:.1f}/{b:.1f}" for a, b in zip(medians['osmesa'], medians['egl']))
      + f"; {len(frames)} frames {'identical' if same else 'DIFFER'}")
if path == "turn":
    print(f"   osmesa: {names['osmesa']}\n   egl: {names['egl']}")
PY
    done
    ;;
  *)
    echo "bench-renderer: unknown part '$part' (expected fps, ooc or gl)" >&2
    exit 2
    ;;
  esac
done
