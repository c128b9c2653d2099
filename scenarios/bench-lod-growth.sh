#!/usr/bin/env bash
# Model only what a scene needs: triangles per frame at a pixel threshold on
# the same landscape at two resolutions. synth 4097^2 at 30 m and synth
# 16385^2 --refine 4 at 7.5 m cover the same 123 km with the same relief
# (the finer DEM adds only its finest octaves), so the camera paths, relative
# to bounds and heights, fly the same frames over 16x the data. Reports, per
# path, the median triangles per frame on each store (LOD selection only,
# every tile resident, `parterra-render --select-only`), their ratio, the
# median triangles per level, and the share of triangles in leaf tiles whose
# cells span more than a pixel (where the data is coarser than the screen,
# so more data adds visible detail). Then the Turn growth again with the
# eye raised (h, the fraction of the height range it flies at; 0.9 built in)
# and at coarser thresholds: where the 4097^2 data stops limiting the view.
#
#   scenarios/bench-lod-growth.sh
#   FRAMES=48 THRESHOLD=1 TILE_SIZE=64 ALTITUDES="0.9 1.5 2 3" THRESHOLDS="1 2 4" SEED=1 \
#     WORK=/tmp/parterra-bench scenarios/bench-lod-growth.sh
set -euo pipefail
cd "$(dirname "$0")/.."
tile=${PARTERRA_TILE:-build/tools/parterra-tile}
render=${PARTERRA_RENDER:-build/tools/parterra-render}
work=${WORK:-/tmp/parterra-bench}
frames=${FRAMES:-48}
threshold=${THRESHOLD:-1}
tileSize=${TILE_SIZE:-64}
altitudes=${ALTITUDES:-0.9 1.5 2 3}
thresholds=${THRESHOLDS:-1 2 4}
seed=${SEED:-1} # the landscape: both DEMs share it
for exe in "$tile" "$render"; do
  [ -x "$exe" ] || { echo "bench-lod-growth: $exe not built (run ./run.sh or cmake --build build)" >&2; exit 1; }
done
mkdir -p "$work"

suffix=$([ "$seed" = 1 ] && echo "" || echo "-seed$seed")
coarse="$work/synth-4097$suffix.tif"
fine="$work/synth-16385-refine4$suffix.tif"
[ -f "$coarse" ] || "$tile" --quiet synth --size 4097 --seed "$seed" "$coarse" >/dev/null
[ -f "$fine" ] || "$tile" --quiet synth --size 16385 --refine 4 --spacing 7.5 --seed "$seed" "$fine" >/dev/null
for dem in "$coarse" "$fine"; do
  store="${dem%.tif}-t$tileSize.store"
  [ -d "$store" ] || "$tile" --quiet build "$dem" -o "$store" --tile-size "$tileSize" --memory 512M >/dev/null
done

# "median N triangles" from the summary line of --select-only.
triangles() { sed -n 's/.*: median \([0-9]*\) triangles.*/\1/p'; }

echo "synth 4097^2 (30 m) against 16385^2 --refine 4 (7.5 m), seed $seed, $tileSize-cell tiles, $frames frames, $threshold px, 1280x1024"
printf '%-8s %14s %14s %7s\n' path tris_4097 tris_16385 ratio
for path in turn zoom flyover; do
  a=$("$render" "${coarse%.tif}-t$tileSize.store" --path "$path" --frames "$frames" --threshold "$threshold" --select-only)
  b=$("$render" "${fine%.tif}-t$tileSize.store" --path "$path" --frames "$frames" --threshold "$threshold" --select-only)
  ta=$(echo "$a" | triangles)
  tb=$(echo "$b" | triangles)
  printf '%-8s %14s %14s %7s\n' "$path" "$ta" "$tb" "$(awk -v a="$ta" -v b="$tb" 'BEGIN { printf "%.2fx", b / a }')"
  echo "  4097:  $(echo "$a" | sed -n 's/^median triangles per level (spacing): //p')"
  echo "  16385: $(echo "$b" | sed -n 's/^median triangles per level (spacing): //p')"
  share() { sed -n 's/^median share of triangles where the data is coarser than the screen.*: \([0-9]* %\)$/\1/p'; }
  echo "  triangles where the data is coarser than the screen (leaf cells over 1 px): 4097 $(echo "$a" | share), 16385 $(echo "$b" | share)"
done

echo
echo "Turn, triangle growth (16385^2 over 4097^2) with the eye at h of the height range + 300 m, by threshold"
printf '%-6s' h
for t in $thresholds; do printf ' %8s' "${t}px"; done
echo
for h in $altitudes; do
  keys="$work/turn-h$h.toml"
  "$render" --print-path turn | sed "/^eye = /s/h = 0\.9,/h = $h,/" >"$keys"
  grep -q "^eye = .*h = $h," "$keys" || { echo "bench-lod-growth: no eye at h = $h in $keys" >&2; exit 1; }
  printf '%-6s' "$h"
  for t in $thresholds; do
    ta=$("$render" "${coarse%.tif}-t$tileSize.store" --path "$keys" --frames "$frames" --threshold "$t" --select-only | triangles)
    tb=$("$render" "${fine%.tif}-t$tileSize.store" --path "$keys" --frames "$frames" --threshold "$t" --select-only | triangles)
    [ -n "$ta" ] && [ -n "$tb" ] || { echo "bench-lod-growth: no triangle count for $keys at $t px" >&2; exit 1; }
    printf ' %8s' "$(awk -v a="$ta" -v b="$tb" 'BEGIN { printf "%.2fx", b / a }')"
  done
  echo
done
