#!/usr/bin/env bash
# parterra beside ParaView (pvbatch + IceT, the peer in ../shared/peers/paraview)
# on the same machine, in the same run, on the same cameras: the N49 mosaic
# and the Puget Sound heightmap, Turn and Zoom, 1280x1024.
#
#  1. The peer's harness converts the DEMs (convert_dem.py) and ParaView
#     renders them at full resolution on one rank (bench_pv.py), writing the
#     camera of every frame (flat-earth metres from the south-west sample).
#  2. Each camera becomes a parterra keyframe placed by leaf sample and
#     altitude ({ col, row, alt }: doc/camera-paths.md), one per frame, so
#     parterra flies exactly those cameras.
#  3. parterra renders them at 1 px, every tile resident before each frame
#     (--complete), under GNU time for the peak memory; then once more with
#     --thresholds 1 for the PSNR of each frame against its own
#     full-resolution frame (full grids) of the same camera.
#  4. One table per path and dataset: median and p99 frame time, frames per
#     second, the ratio, peak memory of each, parterra's PSNR.
#
#   scenarios/bench-vs-paraview.sh                  # 100 frames a path, as the peer's results
#   FRAMES=20 WORK=/tmp/pv-vs PARTERRA_DATA=../shared/data scenarios/bench-vs-paraview.sh
#
# Needs pvbatch, pvpython and Xvfb (Debian: apt-get install paraview
# python3-paraview xvfb x11-utils time); parterra built (cmake --build build).
set -euo pipefail
cd "$(dirname "$0")/.."
repo=$(pwd)
tile=${PARTERRA_TILE:-build/tools/parterra-tile}
render=${PARTERRA_RENDER:-build/tools/parterra-render}
data=$(realpath "${PARTERRA_DATA:-../shared/data}")
peer=$(realpath "${PEER:-../shared/peers/paraview}")
work=${WORK:-/tmp/parterra-vs-paraview}
frames=${FRAMES:-100}
log() { echo "[bench-vs-paraview $(date +%H:%M:%S)] $*" >&2; }

missing=()
for exe in pvbatch pvpython Xvfb xdpyinfo mpirun; do
  command -v "$exe" >/dev/null || missing+=("$exe")
done
[ -x /usr/bin/time ] || missing+=(/usr/bin/time)
if [ ${#missing[@]} -gt 0 ]; then
  echo "bench-vs-paraview: missing ${missing[*]} (Debian: apt-get install paraview python3-paraview xvfb x11-utils time openmpi-bin)" >&2
  exit 2
fi
for exe in "$tile" "$render"; do
  [ -x "$exe" ] || { echo "bench-vs-paraview: $exe not built (cmake --build build)" >&2; exit 2; }
done
for f in convert_dem.py bench_pv.py rss_wrap.sh; do
  [ -f "$peer/$f" ] || { echo "bench-vs-paraview: $peer/$f missing (set PEER to the ParaView harness)" >&2; exit 2; }
done
[ "$(id -u)" = 0 ] && export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
mkdir -p "$work"
work=$(realpath "$work")

# ---- 1. the peer: conversion, then ParaView on one rank
if [ ! -f "$work/data/ps1k.json" ]; then
  log "converting the DEMs (peer's convert_dem.py)"
  PEER_DATA="$data" pvpython "$peer/convert_dem.py" "$work/data" >"$work/convert.log" 2>&1 ||
    { cat "$work/convert.log" >&2; exit 1; }
fi
display=""
for n in $(seq 57 90); do
  if [ ! -e "/tmp/.X$n-lock" ] && [ ! -e "/tmp/.X11-unix/X$n" ]; then display=":$n"; break; fi
done
[ -n "$display" ] || { echo "bench-vs-paraview: no free X display" >&2; exit 1; }
Xvfb "$display" -screen 0 1920x1200x24 -nolisten tcp -ac -noreset >"$work/xvfb.log" 2>&1 &
xvfb=$!
trap 'kill "$xvfb" 2>/dev/null || true' EXIT
for _ in $(seq 1 50); do xdpyinfo -display "$display" >/dev/null 2>&1 && break; sleep 0.2; done
for ds in n49_mosaic ps1k; do
  out="$work/paraview-$ds"
  log "ParaView: $ds, $frames frames a path"
  rm -rf "$out" && mkdir -p "$out"
  DISPLAY="$display" RSS_DIR="$out" mpirun --oversubscribe --bind-to none -np 1 "$peer/rss_wrap.sh" \
    pvbatch --force-offscreen-rendering "$peer/bench_pv.py" --data "$work/data/$ds" --out "$out" \
    --frames "$frames" --save none >"$out/pvbatch.log" 2>&1 || { tail -20 "$out/pvbatch.log" >&2; exit 1; }
done
kill "$xvfb" 2>/dev/null || true

# ---- 2. the stores and the cameras as keyframe files
n49="$work/n49.store"
ps="$work/puget.store"
[ -d "$n49" ] || "$tile" --quiet build "$data/srtm/N49W124.tif" "$data/srtm/N49W123.tif" -o "$n49" >/dev/null
[ -d "$ps" ] || "$tile" --quiet build "$data/puget_sound/ps_height_1k.png" --spacing 160 --height-scale 0.1 -o "$ps" \
  >/dev/null
for ds in n49_mosaic ps1k; do
  for path in turn zoom; do
    /usr/bin/python3 - "$work/data/$ds.json" "$work/paraview-$ds/camera_$path.csv" \
      "$work/$ds-$path.toml" <<'PY'
import csv, json, sys
grid = json.load(open(sys.argv[1]))
dx, dy, ny = grid["dx_m"], grid["dy_m"], grid["ny"]
# The peer's metres run east and north from the south-west sample; a
# parterra store's samples run east and south from the north-west one.
def point(x, y, z):
    return "{ col = %.6f, row = %.6f, alt = %.3f }" % (float(x) / dx, (ny - 1) - float(y) / dy, float(z))
with open(sys.argv[3], "w") as out:
    out.write("# ParaView's cameras (%s), one keyframe per frame\n" % sys.argv[2])
    for r in csv.DictReader(open(sys.argv[2])):
        out.write("\n[[keyframe]]\neye = %s\ntarget = %s\n" % (point(r["px"], r["py"], r["pz"]),
                                                              point(r["fx"], r["fy"], r["fz"])))
PY
  done
done

# ---- 3. parterra: timed at 1 px with every tile resident, then its PSNR
for ds in n49_mosaic ps1k; do
  store=$n49
  [ "$ds" = ps1k ] && store=$ps
  for path in turn zoom; do
    out="$work/parterra-$ds-$path"
    log "parterra: $ds $path"
    rm -rf "$out" "$out-psnr"
    /usr/bin/time -f "%M" -o "$work/parterra-$ds-$path.rss" "$render" "$store" --path "$work/$ds-$path.toml" \
      --frames "$frames" --threshold 1 --complete --every 0 --gpu-budget 4G -o "$out" >"$out.log" 2>&1 ||
      { tail -5 "$out.log" >&2; exit 1; }
    "$render" "$store" --path "$work/$ds-$path.toml" --frames "$frames" --thresholds 1 -o "$out-psnr" \
      >"$out-psnr.log" 2>&1 || { tail -5 "$out-psnr.log" >&2; exit 1; }
  done
done

# ---- 4. the table
/usr/bin/python3 - "$work" <<'PY'
import csv, json, math, os, statistics, sys
work = sys.argv[1]
def p99(v):
    v = sorted(v)
    return v[min(len(v) - 1, int(math.ceil(0.99 * len(v))) - 1)]
print("| dataset | path | frames | ParaView median / p99 (ms) | ParaView fps | parterra median / p99 (ms) | "
      "parterra fps | speed-up (ParaView / parterra, medians) | peak memory ParaView / parterra (MiB) | "
      "parterra triangles (median) | parterra PSNR vs its full resolution (dB) |")
print("|---|---|---|---|---|---|---|---|---|---|---|")
for ds, label in (("n49_mosaic", "N49 mosaic"), ("ps1k", "Puget Sound 1k")):
    pv_dir = os.path.join(work, "paraview-" + ds)
    rows = list(csv.DictReader(open(os.path.join(pv_dir, "frames.csv"))))
    pv_rss = max(int(open(os.path.join(pv_dir, f)).read().split()[0]) for f in os.listdir(pv_dir)
                 if f.startswith("rss_rank")) / 1024.0
    for path in ("turn", "zoom"):
        pv = [1000.0 * float(r["render_s"]) for r in rows if r["path"] == path]
        base = os.path.join(work, "parterra-%s-%s" % (ds, path))
        stats = [json.loads(l) for l in open(os.path.join(base, "stats.jsonl"))]
        ms = [s["select_ms"] + s["upload_ms"] + s["draw_ms"] + s["readback_ms"] for s in stats]
        rss = int(open(base + ".rss").read().split()[0]) / 1024.0
        q = [json.loads(l) for l in open(os.path.join(base + "-psnr", "stats.jsonl"))]
        err = [r["rmse"] for r in q if r["threshold"] == 1]
        mse = sum(e * e for e in err) / len(err)
        psnr = 10 * math.log10(255 * 255 / mse) if mse > 0 else 99.0
        pm, qm = statistics.median(pv), statistics.median(ms)
        print("| %s | %s | %d | %.1f / %.1f | %.2f | %.1f / %.1f | %.1f | %.1fx | %.0f / %.0f (%.2f) | %d | %.1f |" % (
            label, path, len(ms), pm, p99(pv), 1000 / pm, qm, p99(ms), 1000 / qm, pm / qm, pv_rss, rss,
            rss / pv_rss, statistics.median(s["triangles"] for s in stats), psnr))
print("\nParaView: pvbatch, 1 rank, full resolution, Render() wall time per frame (bench_pv.py). parterra: "
      "select + upload + draw + read-back of the final frame with every tile resident (--complete), 1 px, "
      "adaptive meshes; PSNR of the mean squared error over the frames against parterra's full-resolution "
      "frame (full grids) of the same camera. Peak memory: GNU time's maximum resident set.")
PY
